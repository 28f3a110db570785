"""mrc_lowpass: the FIR cutoff search of ``design_fir`` equals a bisection solving an LP per step.

Invariant (docs/tasks/mrc_lowpass.md, general FIR): ``omega_c`` enters the feasibility LP only
through the number of grid points in the passband, and feasibility is monotone in it, so
reading the bisection's decisions off the LPs already solved must give the *same* cutoff
(exactly) and the same taps as the plain bisection, from fewer LPs.  The reference here is
the bisection as it stood before (one LP per step, written out with cvxpy); the taps are the
final LP's answer (a feasibility LP: not unique, and the reference compiles it differently),
so for them the test checks the LP's constraints at the cutoff; that the shipped problems'
taps are unchanged is the regression record's job (docs/tasks/mrc_lowpass.md).
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from synth.solve import SolveResult
from synth.tasks.mrc_lowpass import lowpass
from synth.tasks.mrc_lowpass.lowpass import design_fir, fir_response

M, GAIN, TOL = 4, 0.707, 1e-4
OMEGA = np.linspace(0.0, np.pi, 201)[1:]


def _reference(bound, omega_h, lam, start):
    """One feasibility LP per bisection step (the search before the per-k reading)."""
    lim = np.minimum(bound, 1.0)
    basis = np.eye(M + 1)
    h = cp.Variable(M + 1)
    lower = cp.Parameter(OMEGA.size)
    q = fir_response(basis, OMEGA) @ h
    qh = fir_response(basis, [omega_h])[0] @ h
    prob = cp.Problem(cp.Minimize(0), [
        cp.sum(cp.multiply(np.r_[1.0, 2.0 * np.ones(M)], h)) == 1.0, q <= lim, q >= -lim,
        qh <= lam, qh >= -lam, q >= lower])
    steps = 0

    def feasible(wc):
        nonlocal steps
        lower.value = np.where(OMEGA <= wc, GAIN, -lim)
        prob.solve(solver="CLARABEL")
        steps += 1
        return prob.status == "optimal", None if h.value is None else np.array(h.value)

    short = np.flatnonzero(lim < GAIN)
    lo, hi = start, float(OMEGA[short[0]]) if short.size else np.pi
    ok, best = feasible(lo)
    if not ok:
        lo = 0.0
        ok, best = feasible(lo)
    while hi - lo > TOL:
        mid = 0.5 * (lo + hi)
        ok, val = feasible(mid)
        lo, hi, best = (mid, hi, val) if ok else (lo, mid, best)
    return lo, best, steps


@pytest.mark.parametrize("scale, omega_h, start", [
    (1.0, 2.5, 0.0),    # cutoff far below the top: the first probe is infeasible
    (0.8, 2.8, 0.6),    # a start known feasible (the family optimum's role)
    (1.3, 3.0, 0.3),
])
def test_search_equals_plain_bisection(scale, omega_h, start):
    bound = scale * (0.95 + 0.6 * np.cos(OMEGA) ** 2)
    ref_wc, ref_h, steps = _reference(bound, omega_h, 0.5, start)
    got = design_fir(bound, OMEGA, M, lam=0.5, omega_h=omega_h, gain=GAIN, max_gain=1.0,
                     start=start, tol=TOL, solver="CLARABEL")
    assert got["status"] == "optimal"
    assert got["omega_c"] == ref_wc
    assert got["solves"] < steps   # the point of the per-k reading
    # the taps: a point of the final cutoff's LP (Clarabel's 1e-8 feasibility tolerance)
    q = fir_response(got["half_taps"], OMEGA)
    lim = np.minimum(bound, 1.0)
    assert np.all(np.abs(q) <= lim + 1e-7)
    assert np.all(q[OMEGA <= got["omega_c"]] >= GAIN - 1e-7)
    assert abs(fir_response(got["half_taps"], [omega_h])[0]) <= 0.5 + 1e-7
    assert fir_response(got["half_taps"], [0.0])[0] == pytest.approx(1.0, abs=1e-9)
    assert ref_h is not None


def test_a_solver_not_monotone_in_k_makes_every_step_an_lp(monkeypatch):
    """If the final cutoff's LP contradicts the implied decisions, the search falls back to
    solving each bisection step (its own answers), never returning taps of another LP."""
    bound = 0.95 + 0.6 * np.cos(OMEGA) ** 2
    kw = dict(lam=0.5, omega_h=2.5, gain=GAIN, max_gain=1.0, start=0.0, tol=TOL,
              solver="CLARABEL")
    plain = design_fir(bound, OMEGA, M, **kw)
    k_final = int(np.searchsorted(OMEGA, plain["omega_c"], side="right"))
    real = lowpass.solve

    def flaky(prob, **opts):  # the final cell's LP "infeasible": not monotone in k
        if opts["context"].endswith(f"{OMEGA[k_final - 1]:.6f}"):
            return SolveResult("infeasible", None, 0.0, None, "CLARABEL")
        return real(prob, **opts)

    monkeypatch.setattr(lowpass, "solve", flaky)
    got = design_fir(bound, OMEGA, M, **kw)
    assert got["status"] == "optimal"
    assert int(np.searchsorted(OMEGA, got["omega_c"], side="right")) < k_final
    q = fir_response(got["half_taps"], OMEGA)
    assert np.all(np.abs(q) <= np.minimum(bound, 1.0) + 1e-7)   # a feasible filter
