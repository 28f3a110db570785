"""The task contract: what a design task provides, and the steps every task shares.

A task is a module (or package) ``synth.tasks.<name>`` -- or one found on
``SYNTH_TASK_PATH`` (:mod:`synth.tasks`) -- that satisfies :class:`Task`.  The flow
problem -> design -> certificate -> evaluation is run by :func:`run` for every task alike:

1. :func:`check_method` and :func:`check_options` validate the call (one message each);
2. ``task.setup(problem.spec, **options)`` derives what the design needs from the
   specification (plant, baseline loop and its stability :class:`~synth.result.Check`
   from :func:`baseline_loop`, inverses, grids) -- bad input fails here, before a solve;
3. ``task.design(setup, method=, solver=, solver_options=)`` returns a :class:`Solution`:
   the designed values, a status of :data:`~synth.result.STATUSES`, the objective;
4. ``task.certificate(setup, values)`` evaluates the paper's conditions on the
   verification grids (also from stored JSON values: ``synth check``);
5. ``task.evaluate(setup, values)`` (when asked, and only for a successful design)
   returns ``(evaluation, artifacts)``;
6. :func:`assemble` builds the :class:`~synth.result.Design`.

Steps 3-4 are :func:`design_step` and steps 5-6 :func:`finish_step`, so that a batch can run
the design and the certificate once for several problem files that differ only in what the
evaluation reads (:func:`design_digest`, the optional task attribute ``EVALUATION_KEYS``).

Adding a task is described in docs/tasks/adding-a-task.md.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any, Protocol, runtime_checkable

from ..errors import ProblemError
from ..harness import PluginLoop
from ..lti import require_stable_loop
from ..plant import require_model
from ..result import Certificate, Check, Design, Status

__all__ = ["Task", "Solution", "Designed", "assemble", "baseline_loop", "check_method",
           "check_options", "design_digest", "design_step", "failed_design", "finish_step",
           "recertify", "run",
           "METADATA_KEYS", "REQUIRED"]

#: The attributes :func:`synth.tasks.get_task` requires of a task module.
REQUIRED = ("TASK", "METHODS", "OPTIONS", "parse_spec", "setup", "design", "certificate",
            "evaluate", "plot", "export_tables")


@dataclass
class Solution(Status):
    """What a task's ``design`` step returns.

    Attributes
    ----------
    values : dict
        The designed values (the ``design`` section of the JSON); what ``certificate``
        and ``evaluate`` read.
    status : str
        One of :data:`~synth.result.STATUSES`.
    objective : float or None
        The task's objective at the optimum (``None`` when there is none).
    message : str
        Explanation of a non-optimal status, or notes.
    artifacts : dict
        Non-JSON objects for plots and further analysis.
    """

    values: dict
    status: str
    objective: float | None = None
    message: str = ""
    artifacts: dict = field(default_factory=dict)


#: Top-level keys of a problem file no task step reads (``Problem.name``, the description).
METADATA_KEYS = ("name", "description")


@dataclass
class Designed:
    """Steps 3-4 of one run: the :class:`Solution`, its design time and its certificate.

    What a batch hands from the item that designed to the items that share its design
    (:func:`design_digest`); ``finish_step`` turns it into a :class:`~synth.result.Design`.
    """

    solution: Solution
    seconds: float
    certificate: Certificate


@runtime_checkable
class Task(Protocol):
    """The attributes of a task module (see the module docstring for the flow).

    ``METHODS`` lists the accepted ``method`` strings, ``"cvxpy"`` first (the default);
    ``OPTIONS`` maps every accepted keyword option to a one-line description;
    ``SOLVER_METHODS`` (optional, default ``("cvxpy",)``) names the methods that call a
    solver, so the :class:`~synth.result.Design` records ``solver`` only for them.
    ``EVALUATION_KEYS`` (optional, default none) names the parts of a problem file that only
    ``evaluate`` reads -- a section (``"evaluation"``) or one key (``"evaluation.scan_hz"``) --
    never ``setup``, ``design`` or ``certificate``: problem files equal once these (and
    :data:`METADATA_KEYS`) are removed share one design and certificate in a batch
    (:func:`design_digest`).  A task without it never shares.
    """

    TASK: str
    METHODS: tuple[str, ...]
    OPTIONS: Mapping[str, str]

    def parse_spec(self, reader) -> Any: ...

    def setup(self, spec, **options) -> Any: ...

    def design(self, setup, *, method: str, solver: str, solver_options: dict | None
               ) -> Solution: ...

    def certificate(self, setup, values: dict) -> Certificate: ...

    def evaluate(self, setup, values: dict) -> tuple[dict, dict]: ...

    def plot(self, design: Design, **kwargs): ...

    def export_tables(self, design_dict: dict) -> tuple[dict, dict]: ...


def check_method(task: ModuleType, method: str) -> str:
    """``method`` if ``task`` accepts it, else ``ValueError`` listing the accepted ones.

    Examples
    --------
    >>> from synth.tasks import get_task
    >>> check_method(get_task("vfd"), "simplex")
    Traceback (most recent call last):
    ...
    ValueError: method: expected one of cvxpy, closed_form, paper for task 'vfd', got 'simplex'
    """
    if method not in task.METHODS:
        raise ValueError(f"method: expected one of {', '.join(task.METHODS)} for task "
                         f"{task.TASK!r}, got {method!r}")
    return method


def check_options(task: ModuleType, options: Mapping[str, Any]) -> dict:
    """``options`` as a dict if every name is one of ``task.OPTIONS``, else ``TypeError``.

    Examples
    --------
    >>> from synth.tasks import get_task
    >>> check_options(get_task("mrc_lowpass"), {"speed": 2})
    Traceback (most recent call last):
    ...
    TypeError: mrc_lowpass: unexpected option(s) speed; accepted: fir
    """
    unknown = sorted(set(options) - set(task.OPTIONS))
    if unknown:
        accepted = ", ".join(task.OPTIONS) or "none"
        raise TypeError(f"{task.TASK}: unexpected option(s) {', '.join(unknown)}; "
                        f"accepted: {accepted}")
    return dict(options)


def baseline_loop(plant, controller, *, what: str = "PI baseline loop", key: str = "controller"):
    """The loop RC plugs into, and the :class:`~synth.result.Check` that it is stable.

    Theorem 1 of seeds 000 and 001 (and the compose task's loops) assume the baseline
    feedback loop stable before any RC is plugged in; this is checked before every
    design, and the largest closed-loop pole modulus enters the certificate.

    Parameters
    ----------
    plant : synth.plant.Plant
        A discrete plant with a model (the pole check needs one).
    controller : synth.lti.DiscreteTF
        The unity-feedback controller ``C(z)``.
    what : str
        Name of the loop in the error message.
    key : str
        The problem key an unstable loop is reported under (the controller's table).

    Returns
    -------
    loop : synth.harness.PluginLoop
        The baseline loop (no RC path); RC loops are built from it with
        :meth:`~synth.harness.PluginLoop.with_rc`.
    check : synth.result.Check
        ``baseline_stability``: the largest pole modulus against the bound 1.

    Raises
    ------
    synth.ProblemError
        The plant is not strictly proper (key ``plant``), the baseline loop is unstable.

    Examples
    --------
    >>> from synth.lti import DiscreteTF, pi_controller
    >>> loop, check = baseline_loop(DiscreteTF([0.5], [1.0, -0.5], 50e3),
    ...                             pi_controller(0.1, 6000.0, 50e3))
    >>> check.name, check.passed, check.grid_points
    ('baseline_stability', True, 0)
    """
    model = require_model(plant, needed_for=f"the pole check of the {what}")
    if model.relative_degree < 1:
        raise ProblemError(f"expected a strictly proper plant (relative degree >= 1, e.g. "
                           f"delay >= 1), got relative degree {model.relative_degree}: a "
                           "direct feedthrough would make the loop algebraic", key="plant")
    rho = require_stable_loop(model, controller, what=what, key=key)
    check = Check(name="baseline_stability", value=rho, bound=1.0, worst_frequency_hz=None,
                  grid_points=0, description=f"largest closed-loop pole modulus of the {what} "
                                             "(RC plugs into a stable loop: seeds 000/001 "
                                             "Theorem 1)")
    return PluginLoop(model, controller, fs_hz=model.fs_hz), check


def assemble(task: ModuleType, problem, *, method: str, solver: str | None, solution: Solution,
             seconds: float, certificate: Certificate, evaluation: dict | None = None,
             artifacts: dict | None = None, evaluated: bool = False) -> Design:
    """The :class:`~synth.result.Design` of one run (the only place a Design is built)."""
    solver_methods = getattr(task, "SOLVER_METHODS", ("cvxpy",))
    return Design(task=task.TASK, method=method,
                  solver=solver if method in solver_methods else None,
                  status=solution.status, objective=solution.objective, solve_seconds=seconds,
                  values=solution.values, certificate=certificate, problem=problem,
                  evaluation=evaluation or {}, evaluated=bool(evaluated),
                  message=solution.message,
                  artifacts={**solution.artifacts, **(artifacts or {})}, plotter=task.plot)


def failed_design(task: ModuleType, problem, error: Exception, *, method: str, solver: str,
                  seconds: float) -> Design:
    """The :class:`~synth.result.Design` of a run whose solver stopped without an answer.

    ``error`` is the :class:`~synth.errors.SynthesisError` of :func:`synth.solve.solve`,
    whose message names the solve, the solver and its status (``user_limit``, a crash) and
    suggests another solver: the record's ``status`` is ``solver_error``, its ``message``
    that text, with no designed values and an empty certificate (not passed).  What
    ``synth batch`` stores for such an item, so that every item has its JSON.
    """
    solution = Solution(values={}, status="solver_error", message=str(error))
    return assemble(task, problem, method=method, solver=solver, solution=solution,
                    seconds=seconds, certificate=Certificate())


def design_step(task: ModuleType, setup, *, method: str, solver: str,
                solver_options: dict | None,
                clock: Callable[[], float] = time.perf_counter) -> Designed:
    """Steps 3-4: ``task.design`` (timed) and ``task.certificate`` of its values."""
    t0 = clock()
    solution = task.design(setup, method=method, solver=solver, solver_options=solver_options)
    seconds = clock() - t0
    if not isinstance(solution, Solution):  # a developer error, not a user one
        raise TypeError(f"{task.TASK}.design must return a Solution, got "
                        f"{type(solution).__name__}")
    return Designed(solution, seconds, task.certificate(setup, solution.values))


def finish_step(task: ModuleType, problem, setup, designed: Designed, *, method: str,
                solver: str, evaluate: bool) -> Design:
    """Steps 5-6: ``task.evaluate`` (when asked and the design succeeded) and :func:`assemble`.

    ``designed`` may come from another problem file of the same :func:`design_digest`.
    """
    solution = designed.solution
    evaluation, artifacts = {}, {}
    if evaluate and solution.success:
        evaluation, artifacts = task.evaluate(setup, solution.values)
    artifacts.setdefault("setup", setup)
    return assemble(task, problem, method=method, solver=solver, solution=solution,
                    seconds=designed.seconds, certificate=designed.certificate,
                    evaluation=evaluation, artifacts=artifacts, evaluated=evaluate)


def run(task: ModuleType, problem, *, method: str, solver: str, solver_options: dict | None,
        evaluate: bool, options: Mapping[str, Any],
        clock: Callable[[], float] = time.perf_counter) -> Design:
    """Run one task on one loaded problem: the flow of the module docstring.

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
        designed = design_step(task, st, method=method, solver=solver,
                               solver_options=solver_options, clock=clock)
        return finish_step(task, problem, st, designed, method=method, solver=solver,
                           evaluate=evaluate)
    except ProblemError as exc:  # found after loading: name the file too
        raise exc.at(problem.source) from None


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


def design_digest(task: ModuleType, raw: Mapping, *, method: str, solver: str | None,
                  solver_options: dict | None = None, options: Mapping[str, Any] = ()
                  ) -> str | None:
    """The content key of what ``setup``, ``design`` and ``certificate`` read, or ``None``.

    The rule: the raw problem table without :data:`METADATA_KEYS` and without the task's
    ``EVALUATION_KEYS``, with the method, solver, solver options, task options and the synth
    version, hashed (SHA-256 of canonical JSON).  Two problem files with the same digest get
    the same design and certificate, so a batch designs once and shares
    (``"shared_design"`` in the JSON of the others).  ``None`` -- never shared -- when the
    task declares no ``EVALUATION_KEYS``.

    Examples
    --------
    >>> from types import SimpleNamespace as NS
    >>> t = NS(TASK="t", EVALUATION_KEYS=("evaluation.scan_hz",))
    >>> a = {"task": "t", "name": "a", "p": {"k": 1}, "evaluation": {"scan_hz": [1.0]}}
    >>> b = {"task": "t", "name": "b", "p": {"k": 1}, "evaluation": {"scan_hz": [2.0]}}
    >>> design_digest(t, a, method="cvxpy", solver="X") == design_digest(t, b, method="cvxpy",
    ...                                                                  solver="X")
    True
    >>> design_digest(NS(TASK="t"), a, method="cvxpy", solver="X") is None
    True
    """
    from .._version import __version__

    keys = tuple(getattr(task, "EVALUATION_KEYS", ()) or ())
    if not keys:
        return None
    table = {k: v for k, v in raw.items() if k not in METADATA_KEYS}
    for k in keys:
        table = _without(table, k)
    key = {"task": task.TASK, "table": table, "method": method, "solver": solver,
           "solver_options": solver_options or {}, "options": dict(options),
           "synth_version": __version__}
    text = json.dumps(key, sort_keys=True, separators=(",", ":"), default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def recertify(task: ModuleType, problem, values: dict, *, options: Mapping[str, Any] = ()
              ) -> Certificate:
    """The certificate of stored design ``values`` (plain JSON types), as ``synth check`` needs.

    Raises
    ------
    synth.ProblemError
        ``values`` do not belong to this problem (missing keys).
    """
    try:
        st = task.setup(problem.spec, **check_options(task, dict(options)))
    except ProblemError as exc:
        raise exc.at(problem.source) from None
    try:
        return task.certificate(st, values)
    except KeyError as exc:
        raise ProblemError(f"stored design lacks the value {exc.args[0]!r}: it was not made "
                           f"by task {task.TASK!r} of this version", key="design") from None
