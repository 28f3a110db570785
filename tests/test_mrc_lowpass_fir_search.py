"""mrc_lowpass: the FIR cutoff search of ``design_fir`` equals a bisection solving an LP per step.

Invariant (docs/tasks/mrc_lowpass.md, general FIR): ``omega_c`` enters each probe only through
the number of grid points in the passband, and the probe's largest slack ``t*``
(synth/tasks/mrc_lowpass/slack.py) is monotone in it, so reading the bisection's decisions
off the LPs already solved must give the *same* cutoff (exactly) as the plain bisection, from
fewer LPs.  The reference here is the plain bisection, one probe per step, each probe the
largest-slack LP written independently and solved by HiGHS (tests/slack_reference.py), decided
by the same rule ``t* > SLACK_TOL``; the taps are the final LP's answer, checked against the
constraints at the cutoff.
"""

from __future__ import annotations

import numpy as np
import pytest
from slack_reference import reference_slack

from synth.filters.lowpass import fir_response
from synth.tasks.mrc_lowpass import slack
from synth.tasks.mrc_lowpass.fir_search import design_fir
from synth.tasks.mrc_lowpass.slack import SLACK_TOL

M, GAIN, TOL = 4, 0.707, 1e-4
OMEGA = np.linspace(0.0, np.pi, 201)[1:]


def _reference(bound, omega_h, lam, start):
    """Plain bisection, one HiGHS largest-slack LP per step: ``(omega_c, t* there, steps)``."""
    lim = np.minimum(bound, 1.0)
    steps = 0

    def probe(wc):
        nonlocal steps
        steps += 1
        lower = np.where(OMEGA <= wc, GAIN, -lim)
        return reference_slack(OMEGA, lim, lower, M, omega_h=omega_h, lam=lam)[0]

    short = np.flatnonzero(lim < GAIN)
    lo, hi = start, float(OMEGA[short[0]]) if short.size else np.pi
    t_lo = probe(lo)
    if not t_lo > SLACK_TOL:
        lo = 0.0
        t_lo = probe(lo)
    while hi - lo > TOL:
        mid = 0.5 * (lo + hi)
        t = probe(mid)
        lo, hi, t_lo = (mid, hi, t) if t > SLACK_TOL else (lo, mid, t_lo)
    return lo, t_lo, steps


@pytest.mark.parametrize("scale, omega_h, start", [
    (1.0, 2.5, 0.0),    # cutoff far below the top: the first probe is infeasible
    (0.8, 2.8, 0.6),    # a start known feasible (the family optimum's role)
    (1.3, 3.0, 0.3),
])
def test_search_equals_plain_bisection(scale, omega_h, start):
    bound = scale * (0.95 + 0.6 * np.cos(OMEGA) ** 2)
    ref_wc, ref_t, steps = _reference(bound, omega_h, 0.5, start)
    got = design_fir(bound, OMEGA, M, lam=0.5, omega_h=omega_h, gain=GAIN, max_gain=1.0,
                     start=start, tol=TOL, solver="CLARABEL")
    assert got["status"] == "optimal" and got["notes"] == []
    assert got["omega_c"] == ref_wc
    assert got["solves"] < steps   # the point of the per-k reading
    # the same LP optimum as HiGHS's vertex: Clarabel's gap tolerance 1e-8, 10x room
    assert got["slack"] == pytest.approx(ref_t, abs=1e-7)
    # the taps: strictly inside the constraints at the cutoff (margin > 0 reported, checked)
    q = fir_response(got["half_taps"], OMEGA)
    lim = np.minimum(bound, 1.0)
    assert got["margin"] > 0
    assert np.all(np.abs(q) <= lim)
    assert np.all(q[OMEGA <= got["omega_c"]] >= GAIN)
    assert abs(fir_response(got["half_taps"], [omega_h])[0]) <= 0.5
    assert fir_response(got["half_taps"], [0.0])[0] == pytest.approx(1.0, abs=1e-14)


def test_repeated_frequencies_are_one_row():
    """A family's grid repeats each frequency per member: the search on the repeated grid
    (the tightest bound of each frequency decides) equals the one on the merged grid."""
    bound = 0.95 + 0.6 * np.cos(OMEGA) ** 2
    kw = dict(lam=0.5, omega_h=2.5, gain=GAIN, max_gain=1.0, start=0.0, tol=TOL,
              solver="CLARABEL")
    merged = design_fir(bound, OMEGA, M, **kw)
    rep = design_fir(np.r_[bound, 1.1 * bound, bound], np.r_[OMEGA, OMEGA, OMEGA], M, **kw)
    assert rep["omega_c"] == merged["omega_c"] and rep["solves"] == merged["solves"]
    np.testing.assert_allclose(rep["half_taps"], merged["half_taps"], rtol=0, atol=1e-9)


def test_a_solver_not_monotone_in_k_makes_every_step_an_lp(monkeypatch):
    """If the final cutoff's LP contradicts the implied decisions, the search falls back to
    solving each bisection step (its own answers), never returning taps of another LP."""
    bound = 0.95 + 0.6 * np.cos(OMEGA) ** 2
    kw = dict(lam=0.5, omega_h=2.5, gain=GAIN, max_gain=1.0, start=0.0, tol=TOL,
              solver="CLARABEL")
    plain = design_fir(bound, OMEGA, M, **kw)
    k_final = int(np.searchsorted(OMEGA, plain["omega_c"], side="right"))
    real = slack.SlackLP.solve

    def flaky(self, upper, lower, lam, **opts):  # the final cell's t* < 0: not monotone in k
        res, t, h = real(self, upper, lower, lam, **opts)
        if opts["context"].endswith(f"{OMEGA[k_final - 1]:.6f}"):
            return res, -1.0, h
        return res, t, h

    monkeypatch.setattr(slack.SlackLP, "solve", flaky)
    got = design_fir(bound, OMEGA, M, **kw)
    assert got["status"] == "optimal"
    assert int(np.searchsorted(OMEGA, got["omega_c"], side="right")) < k_final
    q = fir_response(got["half_taps"], OMEGA)
    assert np.all(np.abs(q) <= np.minimum(bound, 1.0))   # a feasible filter
