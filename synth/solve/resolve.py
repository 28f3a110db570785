"""Re-solving a compiled parametrised (DPP) problem whose parameters enter only ``b``.

cvxpy's re-solve of a problem it has compiled (``Problem.solve`` again, new parameter values)
re-evaluates every block of its cached parameter map -- the objective's ``P`` and ``q``, the
constraint matrix ``A`` and the right-hand side ``b`` -- and hands all four to the solver of
the previous solve (``DefaultSolver.update``).  For a small problem that fixed work is
several times the solver's own: for the 66-unknown WLS of the vfd task, about 0.3 ms to
evaluate an objective vector ``q`` that depends on no parameter, 0.1 ms for ``A``, 0.1 ms
for a triangular copy of the constant ``P``, against ~0.1 ms of Clarabel.

When no parameter enters ``P``, ``q`` or ``A`` (a bound or a right-hand side as the
parameter: the problems of :mod:`synth.solve.cache`), :func:`resolve` evaluates ``b``
alone from cvxpy's own cached map, updates the same Clarabel solver with it and lets cvxpy
unpack the result (its status policy, variable values and solver statistics).  The solver
receives the same numbers as on cvxpy's path: the plan checks, when it is made, that its
``b`` equals the one :meth:`cvxpy.Problem.get_problem_data` produces, and is remade whenever
cvxpy recompiles.  Anything else (another solver, solver options, a parameter in ``A``,
``P`` or ``q``, a problem never solved) is left to ``Problem.solve``.

The plan reads cvxpy's compiled-problem cache (``Problem._cache``, the parameter map of
``cvxpy.cvxcore.python.canonInterface``, the solver kept by ``Problem._solver_cache``), which
is not public API and differs between cvxpy versions (the pins say ``cvxpy >= 1.5``; written
against 1.9): where any of it is missing or shaped otherwise, :func:`resolve` declines and
the solve is cvxpy's own, once detected for the process (:data:`_UNSUPPORTED`).

Only :func:`synth.solve.solve` calls this module.
"""

from __future__ import annotations

import weakref

import cvxpy as cp
import numpy as np

try:
    from cvxpy.cvxcore.python import canonInterface
except ImportError:  # pragma: no cover - another cvxpy layout: every solve is cvxpy's own
    canonInterface = None

__all__ = ["resolve"]

_SOLVER = "CLARABEL"
_PLANS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
#: What a cvxpy whose internals differ from those the plan reads raised while making one;
#: from then on :func:`resolve` declines (``Problem.solve`` does everything).
_UNSUPPORTED: list[str] = [] if canonInterface is not None else ["canonInterface"]
# what a cvxpy with other internals raises while a plan reads them
_INTERNALS = (AttributeError, KeyError, TypeError, IndexError, ValueError)


class _Plan:
    """What a right-hand-side re-solve of one compiled problem needs."""

    def __init__(self, problem: cp.Problem):
        cache = problem._cache
        pp = cache.param_prog
        self.pp, self.key, self.chain = pp, cache.key, cache.solving_chain
        const = pp.param_id_to_col[canonInterface.lo.CONSTANT_ID]
        w = np.ones(pp.total_param_size + 1)
        w[const] = 0.0

        def moves(tensor):  # rows of a parameter map that depend on a parameter
            if tensor is None:
                return np.zeros(0, bool)
            return np.asarray(abs(tensor) @ w).ravel() != 0

        indices, indptr, shape = pp.reduced_A.problem_data_index
        n = shape[1] - 1
        self.ok = (pp.lb_tensor is None and pp.ub_tensor is None
                   and not moves(pp.q).any()
                   and not moves(getattr(pp.reduced_P, "reduced_mat", None)).any()
                   and not moves(pp.reduced_A.reduced_mat)[:indptr[n]].any())
        if not self.ok:
            return
        self.m = shape[0]
        self.rows = np.asarray(indices[indptr[n]:indptr[n + 1]])
        self.tb = pp.reduced_A.reduced_mat[indptr[n]:indptr[n + 1]].toarray()
        data, _, self.inverse_data = problem.get_problem_data(_SOLVER, solver_opts={})
        self.ok = np.array_equal(self.b(), data[cp.settings.B])

    def valid(self, problem: cp.Problem) -> bool:
        cache = problem._cache
        return cache.param_prog is self.pp and cache.key == self.key

    def b(self) -> np.ndarray:
        pp = self.pp
        pvec = canonInterface.get_parameter_vector(
            pp.total_param_size, pp.param_id_to_col, pp.param_id_to_size,
            lambda i: np.array(pp.id_to_param[i].value))
        b = np.zeros(self.m)
        np.add.at(b, self.rows, self.tb @ pvec)
        return b


def resolve(problem: cp.Problem, solver: str, solver_options: dict) -> bool:
    """Re-solve ``problem`` by updating ``b`` alone, when that is what cvxpy would do.

    Returns False (having done nothing) when the problem is not such a re-solve: the caller
    then calls ``problem.solve``.  Errors are cvxpy's own (``unpack_results``).

    Parameters
    ----------
    problem : cvxpy.Problem
        A problem solved before, its parameters since changed.
    solver : str
        The cvxpy solver name (only ``"CLARABEL"`` is re-solved here).
    solver_options : dict
        Keyword options of the solve (any given: no re-solve).

    Examples
    --------
    >>> x, p = cp.Variable(2), cp.Parameter(2)
    >>> prob = cp.Problem(cp.Minimize(cp.sum_squares(x - p)), [x[0] <= 1])
    >>> p.value = np.array([0.0, 2.0])
    >>> resolve(prob, "CLARABEL", {})          # never solved: nothing compiled yet
    False
    >>> _ = prob.solve(solver="CLARABEL")
    >>> p.value = np.array([3.0, -1.0])
    >>> resolve(prob, "CLARABEL", {}), np.round(x.value, 6).tolist()
    (True, [1.0, -1.0])
    """
    if _UNSUPPORTED or solver != _SOLVER or solver_options:
        return False
    try:
        cache = problem._cache
        if (cache.param_prog is None
                or cache.key != cache.make_key(_SOLVER, False, False, None)
                or any(p.value is None for p in problem.parameters())):
            return False
        plan = _PLANS.get(problem)
        if plan is None or not plan.valid(problem):
            plan = _PLANS[problem] = _Plan(problem)
        engine = problem._solver_cache.get(_SOLVER)
        if not plan.ok or engine is None or not engine.is_data_update_allowed():
            return False
    except _INTERNALS as exc:  # not the cvxpy the plan was written for
        _UNSUPPORTED.append(f"{type(exc).__name__}: {exc}")
        return False
    for reduction in plan.chain.reductions:
        reduction.update_parameters(problem)
    engine.update(b=plan.b())
    problem.unpack_results(engine.solve(), plan.chain, plan.inverse_data)
    return True
