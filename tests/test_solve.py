"""The solver policy of synth.solve (the one module that calls Problem.solve)."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from synth.errors import SynthesisError
from synth.solve import SolverInaccurateWarning, check_solver, solve


def test_infeasible_is_a_status():
    x = cp.Variable(2)
    r = solve(cp.Problem(cp.Minimize(cp.sum(x)), [x >= 1, cp.sum(x) <= 1]), context="toy")
    assert r.status == "infeasible" and r.objective is None and not r.success


def test_unbounded_is_a_status():
    x = cp.Variable()
    assert solve(cp.Problem(cp.Minimize(x), [x <= 1])).status == "unbounded"


def test_optimal_records_time_and_value():
    x = cp.Variable(3)
    r = solve(cp.Problem(cp.Minimize(cp.sum_squares(x - np.arange(3.0))), [x[0] >= 1]))
    assert r.status == "optimal" and r.solver == "CLARABEL"
    assert r.objective == pytest.approx(1.0, abs=1e-7)  # (1 - 0)^2, the rest exact
    assert r.seconds > 0 and r.solver_seconds is not None


def test_solver_failure_is_a_synthesis_error_naming_the_solver():
    # OSQP cannot take a second-order cone: cvxpy raises SolverError, we name solver + alternative.
    x = cp.Variable(2)
    prob = cp.Problem(cp.Minimize(cp.norm(x - 1, 2)))
    with pytest.raises(SynthesisError, match=r"solver OSQP failed \(socp\).*Try solver='CLARABEL'"):
        solve(prob, solver="OSQP", context="socp")


@pytest.mark.parametrize("reuse", ["rhs", "cvxpy"])
def test_a_limit_given_once_does_not_stay_with_the_problem(reuse):
    """cvxpy's kept solver keeps ``max_iter = 1`` into a later solve without options (both
    the right-hand-side re-solve of synth.solve.resolve and cvxpy's own, a parameter in ``A``)."""
    x, p = cp.Variable(3), cp.Parameter(3)
    a = cp.Parameter(nonneg=True, value=1.0)
    scale = 1.0 if reuse == "rhs" else a
    prob = cp.Problem(cp.Minimize(cp.sum_squares(x - p) + cp.norm1(x)),
                      [x >= -1, scale * cp.sum(x) <= p[0]])
    p.value = np.array([1.0, 2.0, 3.0])
    with pytest.raises(SynthesisError, match=r"'user_limit' \(limited\)"):
        solve(prob, solver_options={"max_iter": 1}, context="limited")
    p.value = np.array([1.0, 2.0, 3.5])
    assert solve(prob).status == "optimal"
    assert solve(prob).status == "optimal"      # and re-used from then on


def test_unknown_solver():
    with pytest.raises(ValueError, match="not installed"):
        check_solver("NO_SUCH_SOLVER")
    with pytest.raises(TypeError, match="expected a string"):
        check_solver(3)


def test_inaccurate_warns_naming_another_solver():
    # max_iter=3 cannot converge: Clarabel stops early; the policy turns that into
    # optimal_inaccurate plus a warning that names an alternative (never a silent "optimal").
    x = cp.Variable(20)
    a = np.random.default_rng(0).normal(size=(30, 20))
    prob = cp.Problem(cp.Minimize(cp.norm(a @ x - 1, 1)), [cp.norm(x, "inf") <= 0.1])
    loose = {"max_iter": 6, "reduced_tol_gap_abs": 1, "reduced_tol_gap_rel": 1,
             "reduced_tol_feas": 1, "reduced_tol_ktratio": 1}
    with pytest.warns(SolverInaccurateWarning, match="try solver='SCS'"):
        r = solve(prob, solver_options=loose)
    assert r.status == "optimal_inaccurate" and r.success
    # an iteration limit with no acceptable point is a failure naming the solver
    with pytest.raises(SynthesisError, match="CLARABEL returned status 'user_limit'"):
        solve(prob, solver_options={"max_iter": 1})
