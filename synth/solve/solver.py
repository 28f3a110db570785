"""The one place that calls ``cvxpy.Problem.solve``.

Failure policy (as cvxpy's ``Problem.unpack_results``):

* infeasible / unbounded -> a status, not an exception;
* ``optimal_inaccurate`` -> a :class:`SolverInaccurateWarning` naming another solver to try;
* a solver crash -> :class:`~synth.errors.SynthesisError` naming the solver and suggesting another.

Every solve is timed: wall time around ``solve`` and the solver's own time.

A solver cvxpy keeps for a re-solve keeps the settings it was built with (cvxpy updates
them with the new options only, so a ``max_iter`` once given stays): when a problem's
settings (``solver_options`` but ``warm_start`` and ``verbose``) differ from those of its
previous solve, the solve gets a fresh solver (``warm_start=False``) built with them.
"""

from __future__ import annotations

import contextlib
import functools
import time
import warnings
import weakref
from dataclasses import dataclass

import cvxpy as cp

from ..errors import SynthesisError
from .resolve import resolve

__all__ = ["SolveResult", "SolverInaccurateWarning", "solve", "check_solver", "ALTERNATIVES",
           "HeldWarnings", "hold_inaccuracy"]

#: Solver to suggest when one fails.
ALTERNATIVES = {"CLARABEL": "SCS", "SCS": "CLARABEL", "OSQP": "CLARABEL", "ECOS": "CLARABEL",
                "HIGHS": "CLARABEL"}

_STATUS_MAP = {
    cp.OPTIMAL: "optimal",
    cp.OPTIMAL_INACCURATE: "optimal_inaccurate",
    cp.INFEASIBLE: "infeasible",
    cp.INFEASIBLE_INACCURATE: "infeasible",
    cp.UNBOUNDED: "unbounded",
    cp.UNBOUNDED_INACCURATE: "unbounded",
}


#: ``problem -> (solver, settings)`` of its last solve (:func:`_fresh_if_resettled`).
_SETTINGS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _fresh_if_resettled(problem: cp.Problem, name: str, opts: dict) -> dict:
    """``opts``, with ``warm_start=False`` when the solver cvxpy keeps for ``problem`` was
    built with other settings than ``opts`` asks for (a fresh one is then built with them)."""
    settings = (name, {k: v for k, v in opts.items() if k not in ("warm_start", "verbose")})
    last = _SETTINGS.get(problem)
    _SETTINGS[problem] = settings
    if last is not None and last != settings:
        return {**opts, "warm_start": False}
    return opts


class SolverInaccurateWarning(UserWarning):
    """The solver returned ``optimal_inaccurate``."""


@dataclass(frozen=True)
class SolveResult:
    """Outcome of one solve.

    Attributes
    ----------
    status : str
        ``optimal``, ``optimal_inaccurate``, ``infeasible``, ``unbounded`` or ``solver_error``.
    objective : float or None
    seconds : float
        Wall time of ``Problem.solve`` (compilation included).
    solver_seconds : float or None
        The solver's own reported solve time.
    solver : str
    """

    status: str
    objective: float | None
    seconds: float
    solver_seconds: float | None
    solver: str

    @property
    def success(self) -> bool:
        return self.status in ("optimal", "optimal_inaccurate")


class HeldWarnings(list):
    """The :class:`SolverInaccurateWarning` of the solves inside :func:`hold_inaccuracy`.

    An iterative design (an active-set refinement, a scan) solves many problems and uses one
    result: it warns with :meth:`emit` for that one only.
    """

    def emit(self) -> None:
        """Issue the held warnings now, as they were issued."""
        for c in self:
            warnings.warn_explicit(c.message, c.category, c.filename, c.lineno)


@contextlib.contextmanager
def hold_inaccuracy():
    """Hold back the :class:`SolverInaccurateWarning` of the solves inside; every other
    warning goes through (on leaving the block).

    Yields
    ------
    HeldWarnings
        Filled on leaving the block.

    Examples
    --------
    >>> import warnings
    >>> with hold_inaccuracy() as held:
    ...     warnings.warn("a step of the refinement", SolverInaccurateWarning)
    >>> len(held)
    1
    >>> with warnings.catch_warnings(record=True) as seen:
    ...     warnings.simplefilter("always")
    ...     held.emit()
    >>> [str(w.message) for w in seen]
    ['a step of the refinement']
    """
    held = HeldWarnings()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SolverInaccurateWarning)
        yield held
    for c in caught:
        if issubclass(c.category, SolverInaccurateWarning):
            held.append(c)
        else:
            warnings.warn_explicit(c.message, c.category, c.filename, c.lineno)


@functools.cache
def _installed() -> tuple:
    """``cvxpy.installed_solvers()`` once per process (it tries an import per solver: 0.9 ms
    a call, more than Clarabel's own solve of a small problem)."""
    return tuple(cp.installed_solvers())


def check_solver(solver: str) -> str:
    """Normalise and validate a solver name against the installed solvers.

    Parameters
    ----------
    solver : str
        A cvxpy solver name, any case.
    """
    if not isinstance(solver, str):
        raise TypeError("solver: expected a string such as 'CLARABEL', "
                        f"got {type(solver).__name__}")
    name = solver.upper()
    installed = _installed()
    if name not in installed:
        raise ValueError(f"solver: {solver!r} is not installed; installed: {', '.join(installed)}")
    return name


def solve(problem: cp.Problem, *, solver: str = "CLARABEL", solver_options: dict | None = None,
          context: str = "") -> SolveResult:
    """Solve ``problem`` under the project's status policy.

    Parameters
    ----------
    problem : cvxpy.Problem
    solver : str
        A cvxpy solver name (default ``"CLARABEL"``).
    solver_options : dict, optional
        Passed straight to ``Problem.solve`` as keyword arguments.
    context : str
        What is being solved, for messages.

    Returns
    -------
    SolveResult

    Raises
    ------
    SynthesisError
        When the solver fails (``SolverError`` or a status with no solution).

    Examples
    --------
    >>> import cvxpy as cp
    >>> x = cp.Variable()
    >>> solve(cp.Problem(cp.Minimize(x), [x >= 1, x <= 0])).status
    'infeasible'
    >>> r = solve(cp.Problem(cp.Minimize(cp.square(x - 2))))
    >>> r.status, round(r.objective, 6)
    ('optimal', 0.0)
    """
    name = check_solver(solver)
    opts = _fresh_if_resettled(problem, name, dict(solver_options or {}))
    what = f" ({context})" if context else ""
    alt = ALTERNATIVES.get(name, "CLARABEL")
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            # cvxpy's own generic message is replaced by ours below, which names a solver.
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            if not resolve(problem, name, opts):  # a right-hand-side re-solve, else cvxpy's
                problem.solve(solver=name, **opts)
    except cp.error.SolverError as exc:
        raise SynthesisError(
            f"solver {name} failed{what}: {exc}. Try solver='{alt}' or check the problem scaling."
        ) from exc
    seconds = time.perf_counter() - t0
    status = _STATUS_MAP.get(problem.status)
    if status is None:
        raise SynthesisError(
            f"solver {name} returned status {problem.status!r}{what}. Try solver='{alt}'."
        )
    if status == "optimal_inaccurate":
        warnings.warn(
            f"solver {name} returned optimal_inaccurate{what}; try solver='{alt}' or tighter "
            "tolerances in solver_options",
            SolverInaccurateWarning,
            stacklevel=2,
        )
    stats = problem.solver_stats
    solver_seconds = getattr(stats, "solve_time", None) if stats is not None else None
    objective = float(problem.value) if status in ("optimal", "optimal_inaccurate") else None
    return SolveResult(status=status, objective=objective, seconds=seconds,
                       solver_seconds=solver_seconds, solver=name)
