"""mrc_lowpass: the LPs on a subset of their rows decide as the LPs on every row.

Invariants (docs/tasks/mrc_lowpass.md, design): the family LP in ``a`` is one-dimensional, so
its rows of largest lower and smallest upper limit fix its feasible set (``FamilyRowsLP``
has the full LP's status and, to the solver's tolerance, its optimum: the closed-form
interval end); a subset of the FIR probe's rows whose largest slack is at most SLACK_TOL
proves the full probe refused (``subset_slack``: its largest slack bounds the full probe's
from above); and a re-used FIR problem returns the taps of a fresh one.
"""

from __future__ import annotations

import numpy as np
import pytest
from slack_reference import reference_slack

from synth.solve import cache as problem_cache
from synth.tasks.mrc_lowpass.family import FamilyLP, FamilyRowsLP, family_closed_form
from synth.tasks.mrc_lowpass.fir_search import design_fir
from synth.tasks.mrc_lowpass.pruned import subset_slack
from synth.tasks.mrc_lowpass.slack import SlackLP, decided_feasible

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


def test_subset_slack_bounds_the_full_slack_and_refutes_the_one_above_the_cutoff():
    m_half, lam, omega_h, gain = 4, 0.5, 2.5, 0.707
    lim = np.minimum(BOUND, 1.0)
    wc = design_fir(BOUND, OMEGA, m_half, lam=lam, omega_h=omega_h, gain=gain, max_gain=1.0,
                    start=0.0, tol=1e-4, solver="CLARABEL")["omega_c"]
    k_cut = int(np.searchsorted(OMEGA, wc, side="right"))  # the cutoff's passband size
    lp = SlackLP(OMEGA, m_half, omega_h)
    refuted = {}
    for k in range(k_cut - 3, k_cut + 6):
        lower = np.where(np.arange(OMEGA.size) < k, gain, -lim)
        res, t_sub = subset_slack(lp, lim, lower, k, lam, solver="CLARABEL")
        t_full = reference_slack(OMEGA, lim, lower, m_half, omega_h=omega_h, lam=lam)[0]
        assert res.status == "optimal"
        # fewer rows, no smaller optimum (Clarabel's gap tolerance 1e-8, 10x room)
        assert t_sub >= t_full - 1e-7, k
        refuted[k] = not decided_feasible(t_sub)
        if refuted[k]:  # soundness: a refuted k is refused on every row too
            assert not decided_feasible(t_full), k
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
