"""The task contract: what a design task provides, and the steps every task shares.

A task is a package ``synth.tasks.<name>`` -- or one found on ``SYNTH_TASK_PATH``
(:mod:`synth.tasks`) -- whose ``__init__`` defines one subclass of :class:`Task`.  The flow
problem -> design -> certificate -> evaluation is run by :func:`run` for every task alike
(this module is the only one that calls a task's hooks):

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

Steps 3-4 are :func:`design_step` and steps 5-6 :func:`finish_step`; ``run(..., reuse=)``
skips steps 3-4, so that a batch runs the design and the certificate once for several
problem files that differ only in what the evaluation reads (:func:`design_digest`,
:attr:`Task.EVALUATION_KEYS`).  On stored values (``synth check``, ``synth export``):
:func:`recertify`, :func:`export_tables`, :func:`rc_chains`; while loading a problem:
:func:`validate`.

Adding a task is described in docs/tasks/adding-a-task.md.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, ClassVar

from ..errors import ProblemError
from ..harness import PluginLoop
from ..lti import require_stable_loop
from ..plant import require_model
from ..result import Certificate, Check, Design, Status

__all__ = ["Task", "Solution", "Designed", "assemble", "baseline_loop", "check_method",
           "check_options", "design_digest", "design_step", "failed_design", "finish_step",
           "recertify", "run", "export_tables", "rc_chains", "validate",
           "stored_problem", "stored_setup", "METADATA_KEYS"]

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


class Task:
    """The base class of every design task: each hook declared once, with its default.

    A task package defines one subclass (in its ``__init__``) and
    :func:`synth.tasks.get_task` returns its instance; :mod:`synth.tasks.contract` is the only
    module that calls the hooks (:func:`run`, :func:`recertify`, :func:`export_tables`,
    :func:`rc_chains`, :func:`validate`, :func:`sizes`), in the flow of the module docstring.
    In the spirit of cvxpy's ``Solver``: capabilities are class attributes, hooks methods.

    Attributes
    ----------
    NAME : str
        The task's name, the ``task`` key of its problem files (the package's name).
    METHODS : tuple of str
        The accepted ``method`` strings, ``"cvxpy"`` first (the default).
    SOLVER_METHODS : tuple of str
        The methods that call a solver: the :class:`~synth.result.Design` records ``solver``
        only for them.
    OPTIONS : mapping of str to str
        Every accepted keyword option of :meth:`setup`, with a one-line description.
    EVALUATION_KEYS : tuple of str
        The parts of a problem file only :meth:`evaluate` reads -- a section
        (``"evaluation"``) or one key (``"evaluation.scan_hz"``) --, never :meth:`setup`,
        :meth:`design` or :meth:`certificate`: problem files equal once these (and
        :data:`METADATA_KEYS`) are removed share one design and certificate in a batch
        (:func:`design_digest`).  Empty: never shared.

    Examples
    --------
    >>> from synth.tasks import get_task
    >>> task = get_task("mrc_lowpass")
    >>> isinstance(task, Task), task.NAME, task.METHODS
    (True, 'mrc_lowpass', ('cvxpy', 'closed_form'))
    >>> task.provides("rc_chains"), Task.SOLVER_METHODS
    (True, ('cvxpy',))
    """

    NAME: ClassVar[str] = ""
    METHODS: ClassVar[tuple[str, ...]] = ("cvxpy",)
    SOLVER_METHODS: ClassVar[tuple[str, ...]] = ("cvxpy",)
    OPTIONS: ClassVar[Mapping[str, str]] = MappingProxyType({})
    EVALUATION_KEYS: ClassVar[tuple[str, ...]] = ()

    #: The hooks a task must define (the others have defaults).
    REQUIRED: ClassVar[tuple[str, ...]] = ("parse_spec", "setup", "design", "certificate",
                                           "plot", "export_tables")

    def __repr__(self) -> str:
        return f"<task {self.NAME!r} ({type(self).__module__}.{type(self).__qualname__})>"

    @classmethod
    def provides(cls, hook: str) -> bool:
        """Whether the task defines ``hook`` itself rather than inheriting the default."""
        return getattr(cls, hook) is not getattr(Task, hook)

    # -- reading the problem file -----------------------------------------------------------
    def parse_spec(self, reader) -> Any:
        """The task's specification, parsed from the problem file's
        :class:`synth.problem.reader.Reader`.

        Parameters
        ----------
        reader : synth.problem.reader.Reader
            The problem table (``task``, ``name`` and ``description`` already read); every
            section the task reads must be read through it, so unknown keys are reported.
        """
        raise NotImplementedError(f"task {self.NAME!r} defines no parse_spec")

    def validate(self, spec) -> None:
        """Whole-file cross-checks once every section is parsed (default: none).

        Parameters
        ----------
        spec
            What :meth:`parse_spec` returned.

        Raises
        ------
        synth.ProblemError
            Naming the key at fault.
        """

    def sizes(self, spec) -> Iterable:
        """Resource estimates (:class:`synth.problem.guards.Size`) checked before a run
        (default none).

        Parameters
        ----------
        spec
            What :meth:`parse_spec` returned.
        """
        return ()

    # -- the flow ---------------------------------------------------------------------------
    def setup(self, spec, **options) -> Any:
        """What every later step shares (the task's ``Setup``): plant, baseline loop, grids.

        Parameters
        ----------
        spec
            What :meth:`parse_spec` returned.
        **options
            Keyword options, each one of :attr:`OPTIONS`.
        """
        raise NotImplementedError(f"task {self.NAME!r} defines no setup")

    def design(self, setup, *, method: str, solver: str, solver_options: dict | None
               ) -> Solution:
        """The designed values, their status and objective (a :class:`Solution`).

        Parameters
        ----------
        setup
            What :meth:`setup` returned.
        method : str
            One of :attr:`METHODS`.
        solver : str
            The CVXPY solver (read by the methods of :attr:`SOLVER_METHODS`).
        solver_options : dict or None
            Passed to :func:`synth.solve.solve`.
        """
        raise NotImplementedError(f"task {self.NAME!r} defines no design")

    def certificate(self, setup, values: dict) -> Certificate:
        """The paper's conditions on the verification grids, for ``values``.

        Parameters
        ----------
        setup
            What :meth:`setup` returned.
        values : dict
            The designed values (plain JSON types when read back by ``synth check``).
        """
        raise NotImplementedError(f"task {self.NAME!r} defines no certificate")

    def evaluate(self, setup, values: dict) -> tuple[dict, dict]:
        """The simulations of a successful design: ``(evaluation, artifacts)`` (default none).

        Parameters
        ----------
        setup
            What :meth:`setup` returned.
        values : dict
            The designed values.
        """
        return {}, {}

    # -- what a design offers afterwards ----------------------------------------------------
    def plot(self, design: Design, **kwargs):
        """A matplotlib figure of ``design`` (what :meth:`synth.result.Design.plot` draws).

        Parameters
        ----------
        design : synth.result.Design
            A design of this task (``design.artifacts["setup"]`` holds its setup).
        **kwargs
            Task-specific plot options.
        """
        raise NotImplementedError(f"task {self.NAME!r} defines no plot")

    def export_tables(self, setup, values: dict) -> tuple[dict, dict]:
        """Coefficient tables ``{name: array}`` and metadata (``table_notes`` among them).

        Parameters
        ----------
        setup
            What :meth:`setup` returned.
        values : dict
            The designed values (plain JSON types).
        """
        raise NotImplementedError(f"task {self.NAME!r} defines no export_tables")

    def rc_chains(self, setup, values: dict, *, scan_hz: float | None = None,
                  n: int | None = None) -> dict:
        """Every complete RC path of the design (``{scheme: synth.export.rc_chain.RCChain}``).

        Only tasks that design a plug-in RC loop define it (:meth:`provides`); the default
        says there is none.

        Parameters
        ----------
        setup
            What :meth:`setup` returned.
        values : dict
            The designed values (plain JSON types).
        scan_hz : float, optional
            The scan frequency of the loops (default: the task's first).
        n : int, optional
            Build time-varying parts (MRC's ``beta`` ramp) for a run of ``n`` samples.
        """
        raise ValueError(f"task {self.NAME!r} has no RC loop to export as C (no rc_chains); "
                         "its coefficient tables are in --format c")


def check_method(task: Task, method: str) -> str:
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
                         f"{task.NAME!r}, got {method!r}")
    return method


def check_options(task: Task, options: Mapping[str, Any]) -> dict:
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
        raise TypeError(f"{task.NAME}: unexpected option(s) {', '.join(unknown)}; "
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


def assemble(task: Task, problem, *, method: str, solver: str | None, solution: Solution,
             seconds: float, certificate: Certificate, evaluation: dict | None = None,
             artifacts: dict | None = None, evaluated: bool = False) -> Design:
    """The :class:`~synth.result.Design` of one run (the only place a Design is built)."""
    return Design(task=task.NAME, method=method,
                  solver=solver if method in task.SOLVER_METHODS else None,
                  status=solution.status, objective=solution.objective, solve_seconds=seconds,
                  values=solution.values, certificate=certificate, problem=problem,
                  evaluation=evaluation or {}, evaluated=bool(evaluated),
                  message=solution.message,
                  artifacts={**solution.artifacts, **(artifacts or {})}, plotter=task.plot)


def failed_design(task: Task, problem, error: Exception, *, method: str, solver: str,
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


def design_step(task: Task, setup, *, method: str, solver: str,
                solver_options: dict | None,
                clock: Callable[[], float] = time.perf_counter) -> Designed:
    """Steps 3-4: ``task.design`` (timed) and ``task.certificate`` of its values."""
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
    task : Task
        :func:`synth.tasks.get_task` of ``problem.task``.
    problem : synth.problem.Problem
        The loaded problem.
    method, solver, solver_options
        See :meth:`Task.design`.
    evaluate : bool
        Run :meth:`Task.evaluate` for a successful design.
    options : mapping
        The task's keyword options (:attr:`Task.OPTIONS`).
    reuse : Designed, optional
        Steps 3-4 already made for a problem file of the same :func:`design_digest` (a
        batch's shared design): only setup, evaluation and assembly run.
    clock : callable
        The design step's timer.

    Returns
    -------
    synth.result.Design
        Its ``artifacts`` hold ``setup`` and ``designed`` (the :class:`Designed` a batch hands
        to the items that share it).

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
    """``task.setup`` of a loaded problem, for hooks on stored values (file named on error)."""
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

    Raises
    ------
    synth.ProblemError
        ``values`` do not belong to this problem (missing keys).
    """
    st = stored_setup(task, problem, options=options)
    return _stored(task, task.certificate, st, values)


def stored_problem(stored: Mapping):
    """The :class:`~synth.problem.Problem` a stored design (``Design.to_dict()``) was made of."""
    from ..problem import load_problem

    return load_problem(stored["problem"]["raw"], source=stored["problem"].get("source"))


def export_tables(task: Task, stored: Mapping) -> tuple[dict, dict]:
    """:meth:`Task.export_tables` of a stored design (``Design.to_dict()``: ``synth export``).

    Raises
    ------
    synth.ProblemError
        The stored values do not belong to its problem (missing keys).
    """
    if getattr(task, "LEGACY", None) is not None:  # TRANSITIONAL
        return task.LEGACY.export_tables(dict(stored))
    st = stored_setup(task, stored_problem(stored))
    return _stored(task, task.export_tables, st, stored["design"])


def rc_chains(task: Task, stored: Mapping, *, scan_hz: float | None = None,
              n: int | None = None) -> dict:
    """:meth:`Task.rc_chains` of a stored design, or a ValueError naming what is missing.

    Raises
    ------
    ValueError
        The task designs no plug-in RC loop, or the design has no complete scheme.
    """
    if not task.provides("rc_chains"):
        task.rc_chains(None, {})  # the default's message
    if getattr(task, "LEGACY", None) is not None:  # TRANSITIONAL
        chains = task.LEGACY.rc_chains(dict(stored), scan_hz=scan_hz, n=n)
    else:
        st = stored_setup(task, stored_problem(stored))
        chains = _stored(task, task.rc_chains, st, stored["design"], scan_hz=scan_hz, n=n)
    if not chains:
        raise ValueError(f"task {task.NAME!r}: the design has no complete scheme to export "
                         "(every scheme's solve failed)")
    return chains


def validate(task: Task, spec, *, source: str, max_memory_gb: float | None = None) -> None:
    """:meth:`Task.validate` and :meth:`Task.sizes` of a parsed ``spec`` (the load's guards).

    Both see the whole specification, every section parsed, whatever a run will use
    (``--no-evaluate`` included); a :class:`~synth.errors.ProblemError` they raise gets the
    file name ``source``; an estimate above the memory limit is one
    (:func:`synth.problem.guards.check_sizes`).
    """
    from ..problem.guards import check_sizes

    try:
        task.validate(spec)
    except ProblemError as exc:
        raise exc.at(source) from None
    check_sizes(task.sizes(spec), source=source, limit_gb=max_memory_gb)
