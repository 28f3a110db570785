"""Every CVXPY solve of synth, one policy.

Modules
-------
:mod:`synth.solve.solver`
    :func:`solve`, the one call of ``cvxpy.Problem.solve``: statuses, timing, inaccurate
    solutions held as warnings naming another solver, crashes as
    :class:`~synth.errors.SynthesisError`.
:mod:`synth.solve.resolve`
    Re-solving a compiled problem when only its right-hand side ``b`` changes.
:mod:`synth.solve.cache`
    Compiled problems kept per process and re-solved with new parameters.
"""

from .solver import (
    ALTERNATIVES,
    HeldWarnings,
    SolveResult,
    SolverInaccurateWarning,
    check_solver,
    hold_inaccuracy,
    solve,
)

__all__ = ["ALTERNATIVES", "HeldWarnings", "SolveResult", "SolverInaccurateWarning",
           "check_solver", "hold_inaccuracy", "solve"]
