"""The task contract: what a design task provides.

A task is a package ``synth.tasks.<name>`` -- or one found on ``SYNTH_TASK_PATH``
(:mod:`synth.tasks`) -- whose ``__init__`` defines one subclass of :class:`Task`: its
capabilities as class attributes, its steps as methods (``parse_spec``, ``setup``,
``design``, ``certificate``, ``evaluate``; ``validate``, ``sizes``, ``plot``,
``export_tables``, ``rc_chains`` with defaults).  ``design`` returns a :class:`Solution`.
:mod:`synth.tasks.runner` runs the steps, the same sequence for every task, and is the only
module that calls them.  What tasks share besides: :func:`baseline_loop` (the PI loop the
RC plugs into and its stability check), :func:`check_method` and :func:`check_options`.

Adding a task is described in docs/tasks/adding-a-task.md.
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, ClassVar

from ..errors import ProblemError
from ..harness import PluginLoop
from ..lti import require_stable_loop
from ..plant import require_model
from ..result import Certificate, Check, Design, Status

__all__ = ["Task", "Solution", "Designed", "baseline_loop", "check_method", "check_options",
           "METADATA_KEYS"]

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
    (:func:`~synth.tasks.runner.design_digest`); :func:`~synth.tasks.runner.finish_step`
    turns it into a :class:`~synth.result.Design`.
    """

    solution: Solution
    seconds: float
    certificate: Certificate


class Task:
    """The base class of every design task: each hook declared once, with its default.

    A task package defines one subclass (in its ``__init__``) and
    :func:`synth.tasks.get_task` returns its instance; :mod:`synth.tasks.runner` is the only
    module that calls the hooks (``run``, ``recertify``, ``export_tables``, ``rc_chains``,
    ``validate``), in the flow of its module docstring.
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
        (:func:`~synth.tasks.runner.design_digest`).  Empty: never shared.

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

    #: The hooks a task must provide (the others have defaults).
    REQUIRED: ClassVar[tuple[str, ...]] = ("parse_spec", "setup", "design", "certificate",
                                           "plot", "export_tables")
    #: Where each hook lives in the one layout of a task package (docs/tasks/adding-a-task.md):
    #: ``hook -> (module, function)``; the base class's hook calls that function, so a task
    #: class declares its capabilities only and overrides a hook only to do otherwise.
    LAYOUT: ClassVar[Mapping[str, tuple[str, str]]] = MappingProxyType({
        "parse_spec": ("spec", "parse_spec"), "validate": ("inputs", "validate"),
        "sizes": ("inputs", "sizes"), "setup": ("setup", "setup"),
        "design": ("design", "design"), "certificate": ("certify", "certificate"),
        "evaluate": ("evaluate", "evaluate"), "plot": ("plot", "plot"),
        "export_tables": ("export", "export_tables"), "rc_chains": ("export", "rc_chains")})

    def __repr__(self) -> str:
        return f"<task {self.NAME!r} ({type(self).__module__}.{type(self).__qualname__})>"

    @classmethod
    def provides(cls, hook: str) -> bool:
        """Whether the task provides ``hook`` -- a method of its own, or the function of its
        package's layout module (:attr:`LAYOUT`) -- rather than the default.

        Parameters
        ----------
        hook : str
            A hook's name (``"rc_chains"``, ``"validate"``, ...).
        """
        return getattr(cls, hook) is not getattr(Task, hook) or cls._layout(hook) is not None

    @classmethod
    def _layout(cls, hook: str):
        """The function ``hook`` names in the task package's layout, or None."""
        module, function = cls.LAYOUT[hook]
        return _layout_function(cls.__module__, module, function)

    def _call(self, hook: str, *args, **kwargs):
        """``hook`` of the layout, or the error of a required hook the task does not have."""
        fn = self._layout(hook)
        if fn is None:
            module, function = self.LAYOUT[hook]
            raise NotImplementedError(f"task {self.NAME!r} has no {hook} hook: define "
                                      f"{type(self).__module__}.{module}.{function} (the one "
                                      "layout, docs/tasks/adding-a-task.md) or override "
                                      f"Task.{hook}")
        return fn(*args, **kwargs)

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
        return self._call("parse_spec", reader)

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
        if self._layout("validate") is not None:
            self._call("validate", spec)

    def sizes(self, spec) -> Iterable:
        """Resource estimates (:class:`synth.problem.guards.Size`) checked before a run
        (default none).

        Parameters
        ----------
        spec
            What :meth:`parse_spec` returned.
        """
        return self._call("sizes", spec) if self._layout("sizes") is not None else ()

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
        return self._call("setup", spec, **check_options(self, options))

    def design(self, setup, *, method: str = "cvxpy", solver: str = "CLARABEL",
               solver_options: dict | None = None) -> Solution:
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
        return self._call("design", setup, method=method, solver=solver,
                          solver_options=solver_options)

    def certificate(self, setup, values: dict) -> Certificate:
        """The paper's conditions on the verification grids, for ``values``.

        Parameters
        ----------
        setup
            What :meth:`setup` returned.
        values : dict
            The designed values (plain JSON types when read back by ``synth check``).
        """
        return self._call("certificate", setup, values)

    def evaluate(self, setup, values: dict) -> tuple[dict, dict]:
        """The simulations of a successful design: ``(evaluation, artifacts)`` (default none).

        Parameters
        ----------
        setup
            What :meth:`setup` returned.
        values : dict
            The designed values.
        """
        return self._call("evaluate", setup, values) if self._layout("evaluate") else ({}, {})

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
        return self._call("plot", design, **kwargs)

    def export_tables(self, setup, values: dict) -> tuple[dict, dict]:
        """Coefficient tables ``{name: array}`` and metadata (``table_notes`` among them).

        Parameters
        ----------
        setup
            What :meth:`setup` returned.
        values : dict
            The designed values (plain JSON types).
        """
        return self._call("export_tables", setup, values)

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
        if self._layout("rc_chains") is None:
            raise ValueError(f"task {self.NAME!r} has no RC loop to export as C (no "
                             "rc_chains); its coefficient tables are in --format c")
        return self._call("rc_chains", setup, values, scan_hz=scan_hz, n=n)


@functools.cache
def _layout_function(package: str, module: str, function: str):
    """``package.module.function`` if that module exists (None otherwise: the hook's default).

    An error raised while importing a module that exists is not hidden."""
    name = f"{package}.{module}"
    try:
        spec = importlib.util.find_spec(name)
    except ModuleNotFoundError:  # package itself not importable as such (a plain module)
        return None
    if spec is None:
        return None
    return getattr(importlib.import_module(name), function, None)


def check_method(task: Task, method: str) -> str:
    """``method`` if ``task`` accepts it, else ``ValueError`` listing the accepted ones.

    Parameters
    ----------
    task : Task
    method : str
        The requested method.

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

    Parameters
    ----------
    task : Task
    options : mapping of str to object
        The requested keyword options.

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

    Theorem 1 of Li et al. [1]_ and of C.-X. Li et al. (2015) [2]_ (and the compose task's
    loops) assume the baseline feedback loop stable before any RC is plugged in; this is
    checked before every design, and the largest closed-loop pole modulus enters the
    certificate.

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

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
       nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
       delay filter", IEEE/ASME Transactions on Mechatronics.
    .. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
       stage using modified repetitive control", IEEE Transactions on Automation Science and
       Engineering, 2015.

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
