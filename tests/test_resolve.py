"""synth.solve.resolve: a re-solve that updates only ``b`` hands the solver cvxpy's own data."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from synth.solve import resolve as rs
from synth.solve import solve


def _box_ls(n=4):
    # min ||M x - p||^2 s.t. x <= u: the parameters p, u enter only b
    rng = np.random.default_rng(3)
    m = np.triu(rng.standard_normal((n, n))) + 3 * np.eye(n)
    x, p, u = cp.Variable(n), cp.Parameter(n), cp.Parameter(n)
    return m, x, p, u, cp.Problem(cp.Minimize(cp.sum_squares(m @ x - p)), [x <= u])


def test_rhs_resolve_gives_cvxpy_data_and_the_fresh_optimum():
    m, x, p, u, prob = _box_ls()
    rng = np.random.default_rng(4)
    p.value, u.value = rng.standard_normal(4), np.ones(4)
    solve(prob)
    for _ in range(3):
        p.value, u.value = 3 * rng.standard_normal(4), rng.uniform(-0.5, 0.5, 4)
        assert rs.resolve(prob, "CLARABEL", {})   # the fast path was taken
        plan = rs._PLANS[prob]
        data, _, _ = prob.get_problem_data("CLARABEL", solver_opts={})
        assert np.array_equal(plan.b(), data["b"])          # the very b cvxpy would pass
        xr = x.value.copy()
        xf = cp.Variable(4)
        fresh = cp.Problem(cp.Minimize(cp.sum_squares(m @ xf - p.value)), [xf <= u.value])
        assert solve(fresh).status == "optimal"
        # same problem, same solver: agreement to the solver tolerance (Clarabel 1e-8)
        np.testing.assert_allclose(xr, xf.value, rtol=0, atol=1e-7)
        assert prob.value == pytest.approx(fresh.value, rel=1e-7, abs=1e-10)


def test_rhs_resolve_keeps_the_status_policy():
    x, lo = cp.Variable(), cp.Parameter()
    prob = cp.Problem(cp.Minimize(x), [x >= lo, x <= 1])
    lo.value = 0.0
    assert solve(prob).objective == pytest.approx(0.0, abs=1e-8)
    lo.value = 2.0                                   # x >= 2 and x <= 1: infeasible
    r = solve(prob)
    assert rs._PLANS[prob].ok and r.status == "infeasible" and r.objective is None
    lo.value = 0.5
    assert solve(prob).objective == pytest.approx(0.5, abs=1e-7)


def test_parameter_in_a_or_other_solver_is_left_to_cvxpy():
    x, a = cp.Variable(2), cp.Parameter(nonneg=True)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(a * x - 1)))
    a.value = 1.0
    solve(prob)
    a.value = 2.0
    assert not rs.resolve(prob, "CLARABEL", {}) and not rs._PLANS[prob].ok
    r = solve(prob)                               # Problem.solve: a x = 1, x = 0.5
    np.testing.assert_allclose(x.value, [0.5, 0.5], atol=1e-7)
    assert r.status == "optimal"
    _, _, p, u, box = _box_ls()
    p.value, u.value = np.zeros(4), np.ones(4)
    solve(box)
    assert not rs.resolve(box, "SCS", {})
    assert not rs.resolve(box, "CLARABEL", {"max_iter": 50})


def test_a_cvxpy_with_other_internals_falls_back_to_problem_solve(monkeypatch):
    # the plan reads cvxpy's private compiled-problem cache (written against cvxpy 1.9; the
    # pins allow >= 1.5): where it is shaped otherwise, every solve is Problem.solve's
    def other_internals(problem):
        raise AttributeError("'ParamConeProg' object has no attribute 'reduced_A'")

    monkeypatch.setattr(rs, "_Plan", other_internals)
    monkeypatch.setattr(rs, "_UNSUPPORTED", [])
    monkeypatch.setattr(rs, "_PLANS", type(rs._PLANS)())
    m, x, p, u, prob = _box_ls()
    p.value, u.value = np.ones(4), np.ones(4)
    solve(prob)
    p.value, u.value = -np.ones(4), 0.5 * np.ones(4)
    assert not rs.resolve(prob, "CLARABEL", {})
    assert rs._UNSUPPORTED and "reduced_A" in rs._UNSUPPORTED[0]
    r = solve(prob)                                 # cvxpy's own re-solve, same optimum
    xf = cp.Variable(4)
    fresh = cp.Problem(cp.Minimize(cp.sum_squares(m @ xf + 1)), [xf <= 0.5])
    assert r.status == "optimal" and solve(fresh).status == "optimal"
    np.testing.assert_allclose(x.value, xf.value, rtol=0, atol=1e-7)
