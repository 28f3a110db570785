"""The run sequence of every design task: problem -> design -> certificate -> evaluation.

:func:`run` is the flow for every task alike (this module is the only one that calls the
hooks of a :class:`~synth.tasks.contract.Task`):

1. :func:`~synth.tasks.contract.check_method` and :func:`~synth.tasks.contract.check_options`
   validate the call (one message each);
2. ``task.setup(problem.spec, **options)`` derives what the design needs from the
   specification (plant, baseline loop and its stability :class:`~synth.result.Check`
   from :func:`~synth.tasks.contract.baseline_loop`, inverses, grids) -- bad input fails
   here, before a solve;
3. ``task.design(setup, method=, solver=, solver_options=)`` returns a
   :class:`~synth.tasks.contract.Solution`: the designed values, a status of
   :data:`~synth.result.STATUSES`, the objective;
4. ``task.certificate(setup, values)`` evaluates the paper's conditions on the
   verification grids (also from stored JSON values: ``synth check``);
5. ``task.evaluate(setup, values)`` (when asked, and only for a successful design)
   returns ``(evaluation, artifacts)``;
6. :func:`assemble` builds the :class:`~synth.result.Design`.

Steps 3-4 are :func:`design_step` and steps 5-6 :func:`finish_step`; ``run(..., reuse=)``
skips steps 3-4, so that a batch runs the design and the certificate once for several
problem files that differ only in what the evaluation reads (:func:`design_digest`,
:attr:`~synth.tasks.contract.Task.EVALUATION_KEYS`).  On stored values (``synth check``,
``synth export``): :func:`recertify`, :func:`export_tables`, :func:`rc_chains`, each on the
one ``setup`` of the stored problem (:func:`stored_setup`); while loading a problem:
:func:`validate`.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Callable, Mapping
from typing import Any

from ..errors import ProblemError
from ..result import Certificate, Design
from .contract import METADATA_KEYS, Designed, Solution, Task, check_method, check_options

__all__ = ["assemble", "design_digest", "design_step", "export_tables", "failed_design",
           "finish_step", "rc_chains", "recertify", "run", "stored_problem", "stored_setup",
           "validate"]


def assemble(task: Task, problem, *, method: str, solver: str | None, solution: Solution,
             seconds: float, certificate: Certificate, evaluation: dict | None = None,
             artifacts: dict | None = None, evaluated: bool = False) -> Design:
    """The :class:`~synth.result.Design` of one run (the only place a Design is built).

    Parameters
    ----------
    task : synth.tasks.contract.Task
    problem : synth.problem.Problem
        The loaded problem.
    method : str
        The design method.
    solver : str or None
        Recorded for the methods of ``task.SOLVER_METHODS`` only.
    solution : synth.tasks.contract.Solution
        What ``task.design`` returned.
    seconds : float
        Design time (s).
    certificate : synth.result.Certificate
        The certificate of ``solution.values``.
    evaluation : dict, optional
        The evaluation step's results.
    artifacts : dict, optional
        Added to the solution's artifacts.
    evaluated : bool
        Whether the evaluation was asked for.
    """
    return Design(task=task.NAME, method=method,
                  solver=solver if method in task.SOLVER_METHODS else None,
                  status=solution.status, objective=solution.objective, solve_seconds=seconds,
                  values=solution.values, certificate=certificate, problem=problem,
                  evaluation=evaluation or {}, evaluated=bool(evaluated),
                  message=solution.message,
                  artifacts={**solution.artifacts, **(artifacts or {})}, plotter=task.plot)


def failed_design(task: Task, problem, error: Exception, *, method: str, solver: str,
                  seconds: float, status: str = "solver_error") -> Design:
    """The :class:`~synth.result.Design` of a run whose solver stopped without an answer.

    ``error`` is the :class:`~synth.errors.SynthesisError` of :func:`synth.solve.solve`,
    whose message names the solve, the solver and its status (``user_limit``, a crash) and
    suggests another solver: the record's ``status`` is ``solver_error``, its ``message``
    that text, with no designed values and an empty certificate (not passed).  What
    ``synth batch`` stores for such an item, so that every item has its JSON.

    Parameters
    ----------
    task : synth.tasks.contract.Task
    problem : synth.problem.Problem
    error : Exception
        The solver's error.
    method : str
        The design method.
    solver : str
        The solver that stopped.
    seconds : float
        Time until the failure (s).
    status : str
        ``"solver_error"``, or ``"error"`` for an internal error (the message then names the
        exception's class).
    """
    message = str(error) if status == "solver_error" else \
        f"internal error: {type(error).__name__}: {error}"
    solution = Solution(values={}, status=status, message=message)
    return assemble(task, problem, method=method, solver=solver, solution=solution,
                    seconds=seconds, certificate=Certificate())


def design_step(task: Task, setup, *, method: str, solver: str,
                solver_options: dict | None,
                clock: Callable[[], float] = time.perf_counter) -> Designed:
    """Steps 3-4: ``task.design`` (timed) and ``task.certificate`` of its values.

    Parameters
    ----------
    task : synth.tasks.contract.Task
    setup
        What ``task.setup`` returned.
    method : str
        The design method.
    solver : str
        The CVXPY solver.
    solver_options : dict or None
        See :meth:`~synth.tasks.contract.Task.design`.
    clock : callable
        The timer.
    """
    t0 = clock()
    solution = task.design(setup, method=method, solver=solver, solver_options=solver_options)
    seconds = clock() - t0
    if not isinstance(solution, Solution):  # a developer error, not a user one
        raise TypeError(f"{task.NAME}.design must return a Solution, got "
                        f"{type(solution).__name__}")
    return Designed(solution, seconds, task.certificate(setup, solution.values))


def finish_step(task: Task, problem, setup, designed: Designed, *, method: str,
                solver: str, evaluate: bool) -> Design:
    """Steps 5-6: ``task.evaluate`` (when asked and the design succeeded) and :func:`assemble`.

    ``designed`` may come from another problem file of the same :func:`design_digest`.

    Parameters
    ----------
    task : synth.tasks.contract.Task
    problem : synth.problem.Problem
    setup
        What ``task.setup`` returned.
    designed : synth.tasks.contract.Designed
        Steps 3-4.
    method : str
        The design method.
    solver : str
        The CVXPY solver.
    evaluate : bool
        Run the evaluation (for a successful design).
    """
    solution = designed.solution
    evaluation, artifacts = {}, {}
    if evaluate and solution.success:
        evaluation, artifacts = task.evaluate(setup, solution.values)
    artifacts.setdefault("setup", setup)
    return assemble(task, problem, method=method, solver=solver, solution=solution,
                    seconds=designed.seconds, certificate=designed.certificate,
                    evaluation=evaluation, artifacts=artifacts, evaluated=evaluate)


def run(task: Task, problem, *, method: str = "cvxpy", solver: str = "CLARABEL",
        solver_options: dict | None = None, evaluate: bool = True,
        options: Mapping[str, Any] = (), reuse: Designed | None = None,
        clock: Callable[[], float] = time.perf_counter) -> Design:
    """Run one task on one loaded problem: the flow of the module docstring, the only one.

    Parameters
    ----------
    task : synth.tasks.contract.Task
        :func:`synth.tasks.get_task` of ``problem.task``.
    problem : synth.problem.Problem
        The loaded problem.
    method, solver, solver_options
        See :meth:`~synth.tasks.contract.Task.design`.
    evaluate : bool
        Run :meth:`~synth.tasks.contract.Task.evaluate` for a successful design.
    options : mapping
        The task's keyword options (:attr:`Task.OPTIONS`).
    reuse : synth.tasks.contract.Designed, optional
        Steps 3-4 already made for a problem file of the same :func:`design_digest` (a
        batch's shared design): only setup, evaluation and assembly run.
    clock : callable
        The design step's timer.

    Returns
    -------
    synth.result.Design
        Its ``artifacts`` hold ``setup`` and ``designed`` (the
        :class:`~synth.tasks.contract.Designed` a batch hands to the items that share it).

    Raises
    ------
    TypeError
        Unknown options.
    ValueError
        Unknown method.
    synth.ProblemError
        Bad input found while setting up (e.g. an unstable baseline loop).
    """
    check_method(task, method)
    try:
        st = task.setup(problem.spec, **check_options(task, options))
        designed = reuse if reuse is not None else design_step(
            task, st, method=method, solver=solver, solver_options=solver_options, clock=clock)
        design = finish_step(task, problem, st, designed, method=method, solver=solver,
                             evaluate=evaluate)
    except ProblemError as exc:  # found after loading: name the file too
        raise exc.at(problem.source) from None
    design.artifacts.setdefault("designed", designed)
    return design


def _without(raw: Mapping, dotted: str) -> dict:
    """``raw`` (a nested table) without the section or key ``dotted`` (``"a"``, ``"a.b"``)."""
    head, _, rest = dotted.partition(".")
    out = dict(raw)
    if head in out:
        if rest and isinstance(out[head], Mapping):
            out[head] = _without(out[head], rest)
        elif not rest:
            del out[head]
    return out


def design_digest(task: Task, raw: Mapping, *, method: str, solver: str | None,
                  solver_options: dict | None = None, options: Mapping[str, Any] = ()
                  ) -> str | None:
    """The content key of what ``setup``, ``design`` and ``certificate`` read, or ``None``.

    The rule: the raw problem table without :data:`METADATA_KEYS` and without the task's
    ``EVALUATION_KEYS``, with the method, solver, solver options, task options and the synth
    version, hashed (SHA-256 of canonical JSON).  Two problem files with the same digest get
    the same design and certificate, so a batch designs once and shares
    (``"shared_design"`` in the JSON of the others).  ``None`` -- never shared -- when the
    task declares no ``EVALUATION_KEYS``.

    Parameters
    ----------
    task : synth.tasks.contract.Task
    raw : mapping
        The raw problem table.
    method : str
        The design method.
    solver : str or None
        The CVXPY solver.
    solver_options : dict, optional
        The solver's options.
    options : mapping
        The task's keyword options.

    Examples
    --------
    >>> class T(Task):
    ...     NAME, EVALUATION_KEYS = "t", ("evaluation.scan_hz",)
    >>> t = T()
    >>> a = {"task": "t", "name": "a", "p": {"k": 1}, "evaluation": {"scan_hz": [1.0]}}
    >>> b = {"task": "t", "name": "b", "p": {"k": 1}, "evaluation": {"scan_hz": [2.0]}}
    >>> design_digest(t, a, method="cvxpy", solver="X") == design_digest(t, b, method="cvxpy",
    ...                                                                  solver="X")
    True
    >>> class U(Task):
    ...     NAME = "t"
    >>> design_digest(U(), a, method="cvxpy", solver="X") is None
    True
    """
    from .._version import __version__

    keys = tuple(task.EVALUATION_KEYS)
    if not keys:
        return None
    table = {k: v for k, v in raw.items() if k not in METADATA_KEYS}
    for k in keys:
        table = _without(table, k)
    key = {"task": task.NAME, "table": table, "method": method, "solver": solver,
           "solver_options": solver_options or {}, "options": dict(options),
           "synth_version": __version__}
    text = json.dumps(key, sort_keys=True, separators=(",", ":"), default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def stored_setup(task: Task, problem, *, options: Mapping[str, Any] = ()):
    """``task.setup`` of a loaded problem, for hooks on stored values (file named on error).

    Parameters
    ----------
    task : synth.tasks.contract.Task
    problem : synth.problem.Problem
    options : mapping
        The task's keyword options.
    """
    try:
        return task.setup(problem.spec, **check_options(task, dict(options)))
    except ProblemError as exc:
        raise exc.at(problem.source) from None


def _stored(task: Task, hook: Callable, *args, **kwargs):
    """``hook(*args)`` on stored values: a missing value is a ProblemError, not a KeyError."""
    try:
        return hook(*args, **kwargs)
    except KeyError as exc:
        raise ProblemError(f"stored design lacks the value {exc.args[0]!r}: it was not made "
                           f"by task {task.NAME!r} of this version", key="design") from None


def recertify(task: Task, problem, values: dict, *, options: Mapping[str, Any] = ()
              ) -> Certificate:
    """The certificate of stored design ``values`` (plain JSON types), as ``synth check`` needs.

    Parameters
    ----------
    task : synth.tasks.contract.Task
    problem : synth.problem.Problem
        The stored problem.
    values : dict
        The stored design values.
    options : mapping
        The task's keyword options.

    Raises
    ------
    synth.ProblemError
        ``values`` do not belong to this problem (missing keys).
    """
    st = stored_setup(task, problem, options=options)
    return _stored(task, task.certificate, st, values)


def stored_problem(stored: Mapping):
    """The :class:`~synth.problem.Problem` a stored design (``Design.to_dict()``) was made of.

    Parameters
    ----------
    stored : mapping
        A stored design (``Design.to_dict()``).
    """
    from ..problem import load_problem

    return load_problem(stored["problem"]["raw"], source=stored["problem"].get("source"))


def export_tables(task: Task, stored: Mapping) -> tuple[dict, dict]:
    """``task.export_tables`` of a stored design (``Design.to_dict()``: ``synth export``).

    Parameters
    ----------
    task : synth.tasks.contract.Task
    stored : mapping
        A stored design (``Design.to_dict()``).

    Raises
    ------
    synth.ProblemError
        The stored values do not belong to its problem (missing keys).
    """
    st = stored_setup(task, stored_problem(stored))
    return _stored(task, task.export_tables, st, stored["design"])


def rc_chains(task: Task, stored: Mapping, *, scan_hz: float | None = None,
              n: int | None = None) -> dict:
    """``task.rc_chains`` of a stored design, or a ValueError naming what is missing.

    Parameters
    ----------
    task : synth.tasks.contract.Task
    stored : mapping
        A stored design (``Design.to_dict()``).
    scan_hz : float, optional
        The scan frequency (Hz); default the task's first.
    n : int, optional
        Build time-varying parts for a run of ``n`` samples.

    Raises
    ------
    ValueError
        The task designs no plug-in RC loop, the design has no complete scheme, or
        ``scan_hz`` is not a positive finite frequency.
    """
    if scan_hz is not None and not (isinstance(scan_hz, int | float)
                                    and math.isfinite(scan_hz) and scan_hz > 0):
        raise ValueError(f"scan_hz: expected a positive finite scan frequency in Hz, got "
                         f"{scan_hz!r}")
    if not task.provides("rc_chains"):
        task.rc_chains(None, {})  # the default's message
    st = stored_setup(task, stored_problem(stored))
    chains = _stored(task, task.rc_chains, st, stored["design"], scan_hz=scan_hz, n=n)
    if not chains:
        raise ValueError(f"task {task.NAME!r}: the design has no complete scheme to export "
                         "(every scheme's solve failed)")
    return chains


def validate(task: Task, spec, *, source: str, max_memory_gb: float | None = None) -> None:
    """``task.validate`` and ``task.sizes`` of a parsed ``spec`` (the load's guards).

    Both see the whole specification, every section parsed, whatever a run will use
    (``--no-evaluate`` included); a :class:`~synth.errors.ProblemError` they raise gets the
    file name ``source``; an estimate above the memory limit is one
    (:func:`synth.problem.guards.check_sizes`).

    Parameters
    ----------
    task : synth.tasks.contract.Task
    spec
        What ``task.parse_spec`` returned.
    source : str
        The problem file's name (for the error messages).
    max_memory_gb : float, optional
        The limit of the size estimates (GB; default :func:`synth.problem.guards.max_memory_gb`).
    """
    from ..problem.guards import check_sizes

    try:
        task.validate(spec)
    except ProblemError as exc:
        raise exc.at(source) from None
    check_sizes(task.sizes(spec), source=source, limit_gb=max_memory_gb)
