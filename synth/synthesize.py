"""The entry point :func:`synthesize`."""

from __future__ import annotations

from .problem import load_problem
from .result import Design
from .solve import check_solver
from .tasks import get_task
from .tasks.runner import run

__all__ = ["synthesize"]


def synthesize(problem, *, method: str = "cvxpy", solver: str = "CLARABEL",
               solver_options: dict | None = None, evaluate: bool = True,
               max_memory_gb: float | None = None, **options) -> Design:
    """Design, certify and (optionally) evaluate the filters of one problem.

    Parameters
    ----------
    problem : str, pathlib.Path, dict or Problem
        A problem file, its table, or a loaded :class:`~synth.problem.Problem`.
    method : str
        ``"cvxpy"`` (default: the convex program, solved through :mod:`synth.solve`),
        ``"closed_form"`` (the numerically sound baseline), or a task-specific
        extra the task documents (e.g. ``"paper"``).
    solver : str
        cvxpy solver name for ``method="cvxpy"`` (default ``"CLARABEL"``).
    solver_options : dict, optional
        Passed straight to ``cvxpy.Problem.solve``.
    evaluate : bool
        Also compute the evaluation (closed-loop responses, simulation).
    max_memory_gb : float, optional
        Limit of the resource guards (:mod:`synth.problem.guards`): a problem whose estimated
        memory exceeds it is a ``ProblemError`` before any allocation (default
        ``$SYNTH_MAX_MEMORY_GB`` or 4 GB; 0 disables).
    **options
        Task options (each task's ``OPTIONS`` lists and documents them); unknown ones
        raise ``TypeError``.

    Returns
    -------
    Design

    Raises
    ------
    ProblemError
        Invalid problem, or an unstable baseline loop.
    SynthesisError
        The solver crashed.
    ValueError
        Unknown ``method`` or solver not installed.
    """
    p = load_problem(problem, max_memory_gb=max_memory_gb)
    solver = check_solver(solver)
    return run(get_task(p.task), p, method=method, solver=solver,
               solver_options=solver_options, evaluate=evaluate, options=options)
