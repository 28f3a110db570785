"""mrc_lowpass: the LPs on a subset of their rows decide as the LPs on every row.

Invariants (docs/tasks/mrc_lowpass.md, design): the family LP in ``a`` is one-dimensional, so
its rows of largest lower and smallest upper limit fix its feasible set (``FamilyRowsLP``
has the full LP's status and, to the solver's tolerance, its optimum: the closed-form
interval end); a subset of the FIR feasibility LP's rows found infeasible proves the full LP
infeasible (``fir_refuted``); and a re-used FIR problem returns the taps of a fresh one.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from synth import problem_cache
from synth.tasks.mrc_lowpass.lowpass import (
    FamilyLP,
    FamilyRowsLP,
    design_fir,
    family_closed_form,
    fir_response,
)
from synth.tasks.mrc_lowpass.pruned import fir_refuted

OMEGA = np.linspace(0.0, np.pi, 201)[1:]
BOUND = 0.95 + 0.6 * np.cos(OMEGA) ** 2   # any positive bound shape (as test_problem_cache)


@pytest.mark.parametrize("scale, lam, omega_h", [
    (1.0, 0.7, 1.2),    # the roll-off binds
    (1.0, 0.99, 3.0),   # a weak roll-off: a grid point near pi/2 (B = 0.95) binds
    (1.0, 0.0, np.pi),  # |q(pi)| = 0: a = 1/4 at i = 1
    (0.2, 0.01, 0.3),   # q ~ 1 near DC above B = 0.31 there: infeasible for every i
])
def test_family_rows_lp_equals_full_lp(scale, lam, omega_h):
    full, rows = FamilyLP(OMEGA, omega_h), FamilyRowsLP()
    for i in range(1, 9):
        res_f, a_f = full.solve(scale * BOUND, i, lam, solver="CLARABEL")
        res_r, a_r = rows.solve(scale * BOUND, OMEGA, i, lam, omega_h, solver="CLARABEL")
        cf = family_closed_form(scale * BOUND, OMEGA, i, lam, omega_h)
        assert res_r.status == res_f.status == ("optimal" if cf["feasible"] else "infeasible")
        if cf["feasible"]:
            # Clarabel's gap tolerance 1e-8; both LPs' answers are the interval end
            assert a_r == pytest.approx(cf["a"], rel=1e-7, abs=1e-9), i
            assert a_r == pytest.approx(a_f, rel=1e-7, abs=1e-9), i


def _full_fir_status(bound, lower, lam, omega_h, m_half):
    """The feasibility LP of design_fir written out with cvxpy (every row)."""
    basis = np.eye(m_half + 1)
    lim = np.minimum(bound, 1.0)
    h = cp.Variable(m_half + 1)
    q = fir_response(basis, OMEGA) @ h
    qh = fir_response(basis, [omega_h])[0] @ h
    prob = cp.Problem(cp.Minimize(0), [
        cp.sum(cp.multiply(np.r_[1.0, 2.0 * np.ones(m_half)], h)) == 1.0, q <= lim,
        q >= -lim, q >= lower, qh <= lam, qh >= -lam])
    prob.solve(solver="CLARABEL")
    return prob.status


def test_fir_refuted_only_infeasible_lps_and_the_one_above_the_cutoff():
    m_half, lam, omega_h, gain = 4, 0.5, 2.5, 0.707
    lim = np.minimum(BOUND, 1.0)
    basis = np.eye(m_half + 1)
    wc = design_fir(BOUND, OMEGA, m_half, lam=lam, omega_h=omega_h, gain=gain, max_gain=1.0,
                    start=0.0, tol=1e-4, solver="CLARABEL")["omega_c"]
    k_cut = int(np.searchsorted(OMEGA, wc, side="right"))  # the cutoff's passband size
    refuted = {}
    for k in range(k_cut - 3, k_cut + 6):
        lower = np.where(np.arange(OMEGA.size) < k, gain, -lim)
        refuted[k] = fir_refuted(fir_response(basis, OMEGA), lim, lower, k,
                                 np.r_[1.0, 2.0 * np.ones(m_half)],
                                 fir_response(basis, [omega_h])[0], lam, solver="CLARABEL")
        if refuted[k]:  # soundness: a refuted k is infeasible on every row
            assert _full_fir_status(BOUND, lower, lam, omega_h, m_half) == "infeasible", k
    assert not any(refuted[k] for k in range(k_cut - 3, k_cut + 1))  # feasible ones
    assert refuted[k_cut + 1]   # the decision the bisection needs above the cutoff


def test_fir_reused_returns_the_taps_of_a_fresh_problem():
    kw = dict(m_half=4, lam=0.7, gain=0.707, max_gain=1.0, start=0.0, tol=1e-4,
              solver="CLARABEL")
    design_fir(BOUND, OMEGA, omega_h=1.2, **kw)   # another plant first: builds / re-uses
    re = design_fir(0.9 * BOUND, OMEGA, omega_h=1.3, **kw)
    with problem_cache.disabled():
        fr = design_fir(0.9 * BOUND, OMEGA, omega_h=1.3, **kw)
    assert re["omega_c"] == fr["omega_c"] and re["solves"] == fr["solves"]
    np.testing.assert_array_equal(re["half_taps"], fr["half_taps"])   # the same point
