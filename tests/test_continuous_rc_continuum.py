"""continuous_rc's certificate over the continuum (synth.certify.continuum_s, seed 003 eq. 10,
14, 21).

The frequency checks of the model are proven over every omega >= 0: the verification grid
(8x the design grid, log-spaced), [0, f_lo] and the tail beyond f_hi in 1/omega, with the
rise between points bounded from the coefficients of the rational factors.  A lightly
damped mode placed between two verification grid points: the sampled check passes, the
continuum check finds the true peak (within 1e-6 of a dense reference evaluated from the
factored responses, and of python-control 0.10's ``system_norm(p='inf', method='scipy')``,
an eigenvalue bisection at tol 1e-10) and fails.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from test_continuous_rc import i_design, pi_design

import synth
from synth.certify.continuum_s import cell_upper_bounds, imaginary_axis_check, terms_response
from synth.certify.grid import check_from_values
from synth.lti import ContinuousTF
from synth.problem import load_problem
from synth.tasks.continuous_rc import certify, grids, setup
from synth.tasks.continuous_rc.damping import controller_chain
from synth.tasks.continuous_rc.rational import eq21_terms, loop_polynomials

ROOT = Path(__file__).resolve().parents[1] / "problems"
CONTINUUM = ("damping_robust_stability", "rc_stability", "rc_robust_stability",
             "rich_rc_robust_stability", "rich_wide_q_rc_robust_stability")


def _second_order(wp: float, zeta: float):
    """``|1/((s/wp)^2 + 2 zeta s/wp + 1)|``: peak ``1/(2 zeta sqrt(1 - zeta^2))``."""
    return [[([1.0], [1 / wp ** 2, 2 * zeta / wp, 1.0])]]


@pytest.mark.parametrize("wp", [1e4, 1e-3])     # above the band (tail), below it (low end)
def test_a_peak_outside_the_band_is_found(wp):
    w = np.geomspace(1e-1, 1e2, 801)
    terms = _second_order(wp, 0.1)
    c = imaginary_axis_check("x", terms, bound=2.0, omega_rad_s=w)
    peak = 1 / (2 * 0.1 * np.sqrt(1 - 0.01))
    assert c.grid_value < 1.02                       # the band sees almost nothing
    assert c.value == pytest.approx(peak, rel=1e-9)  # the analytic peak
    assert c.worst_frequency_hz * 2 * np.pi == pytest.approx(wp * np.sqrt(1 - 2 * 0.01),
                                                             rel=1e-6)
    assert c.proven is False and not c.passed
    assert c.value <= c.grid_value + c.bound_between_points


def test_an_improper_function_is_not_proven():
    w = np.geomspace(1e-1, 1e2, 101)
    c = imaginary_axis_check("x", [[([1e-4, 1.0], [1.0])]], bound=2.0, omega_rad_s=w)
    assert c.grid_value < 1.001 and c.proven is False          # |1 + 1e-4 s| -> inf


def test_the_cell_bound_holds_on_a_dense_grid():
    # a well-damped peak at 3 rad/s and a second term: the bound of every cell of a coarse
    # log grid is above the function everywhere in the cell (200 points per cell)
    terms = _second_order(3.0, 0.3) + [[([0.5, 0.0], [1.0, 1.0]), ([1.0], [1.0, 2.0])]]
    t = np.geomspace(0.1, 100.0, 60)
    upper, _, _ = cell_upper_bounds(terms, t[:-1], t[1:])
    x = t[:-1, None] + np.diff(t)[:, None] * np.linspace(0, 1, 200)[None, :]
    f = terms_response(terms, 1j * x)
    assert np.all(f <= upper[:, None] * (1 + 1e-12))
    assert np.all(np.isfinite(upper))


@pytest.mark.parametrize("which", ["continuous_rc", "continuous_rc_analog",
                                   "continuous_rc_measured"])
def test_shipped_problems_checks_are_proven_within_their_bound(which):
    # the designs of tests/test_continuous_rc.py (cached there); continuous_rc_frd has no
    # model: its checks are all on the data, sampled (tests/test_continuous_rc_measured.py)
    d = {"continuous_rc": pi_design, "continuous_rc_analog": i_design,
         "continuous_rc_measured": lambda: synth.synthesize(
             ROOT / "continuous_rc_measured.toml", method="closed_form", evaluate=False)}[
        which]()
    assert_continuum_checks(d)
    for c in d.certificate.checks:       # the data checks stay sampled
        if c.name.endswith("_measured"):
            assert c.proven is None and c.coverage == "sampled"


def assert_continuum_checks(d):
    """Every frequency check of the model: proven, ``grid_value <= value <= grid_value +
    bound_between_points`` and ``grid_value`` the sampled check's value (bit for bit)."""
    st = setup.setup(d.problem.spec)
    grid = grids.rc_grid(st.spec, d.values["k_i"], d.values["omega_c_rad_s"],
                        st.verification_omega_rad_s, d.values["omega_Q_rad_s"])
    sampled = check_from_values("x", np.abs(grid.w_G * grid.T), bound=1.0,
                                frequency_hz=st.verification_omega_rad_s / 2 / np.pi)
    n = 0
    for c in d.certificate.checks:
        if c.name in CONTINUUM:
            n += 1
            assert c.proven is True and c.passed, c.name
            assert c.grid_value <= c.value <= c.grid_value + c.bound_between_points, c.name
            assert c.bound_between_points < 2e-3, c.name     # tolerance 1e-3 of the splitting
    assert n >= 3
    assert d.certificate["damping_robust_stability"].grid_value == sampled.value


def _mode_between_grid_points():
    """Seed 003's plant plus a mode at zeta = 1e-4 halfway (geometric) between two
    verification points near 3 kHz, its residue turned so that ``L`` at the mode is -0.375
    (``|T-bar| = 0.375/0.625`` there): stable, and ``|w_G T-bar|`` peaks at ~1.29."""
    spec = load_problem(ROOT / "continuous_rc_measured.toml").spec
    st = setup.setup(spec)
    w = st.verification_omega_rad_s
    k = int(np.searchsorted(w, 2 * np.pi * 3000.0))
    wm, zeta = float(np.sqrt(w[k] * w[k + 1])), 1e-4
    ki, wc = 8380.0, 2 * np.pi * 744.0                  # seed 003 Table 2 (PI)
    x = -0.375 / controller_chain("PI", 1.0, ki, 2, wc, np.array([wm]))[0] * 2j * zeta * wm**2
    g = spec.plant.model
    dm = [1.0, 2 * zeta * wm, wm ** 2]
    plant = ContinuousTF(np.polyadd(np.polymul(g.num, dm), np.polymul([x.imag / wm, x.real],
                                                                      g.den)),
                         np.polymul(g.den, dm))
    spec2 = dataclasses.replace(spec, plant=plant)
    values = {"k_i": ki, "omega_c_rad_s": wc, "omega_Q_rad_s": 2 * np.pi * 2000.0,
              "k_T": None}
    return (dataclasses.replace(st, spec=spec2, measurement=None, members=()), values, w[k],
            w[k + 1])


def test_mode_between_grid_points_is_found_and_fails():
    st, values, w0, w1 = _mode_between_grid_points()
    spec = st.spec
    cert = certify.certificate(st, values)
    assert cert["damping_stability"].passed                 # the loop is stable
    c = cert["damping_robust_stability"]
    grid = grids.rc_grid(spec, values["k_i"], values["omega_c_rad_s"],
                        st.verification_omega_rad_s, values["omega_Q_rad_s"])
    sampled = check_from_values("s", np.abs(grid.w_G * grid.T), bound=1.0,
                                frequency_hz=st.verification_omega_rad_s / 2 / np.pi)
    assert sampled.passed and sampled.value < 0.81           # where we looked, all is well

    def fun(om):     # the factored responses (not the polynomials of the certificate)
        g = grids.rc_grid(spec, values["k_i"], values["omega_c_rad_s"], om,
                         values["omega_Q_rad_s"])
        return np.abs(g.w_G * g.T)

    dense = np.linspace(w0, w1, 400_001)                      # spacing 1e-4 rad/s
    i = int(np.argmax(fun(dense)))
    ref = float(fun(np.linspace(dense[i - 1], dense[i + 1], 200_001)).max())  # 1e-9 rad/s
    assert ref > 1.28
    assert abs(c.value - ref) < 1e-6, (c.value, ref)
    assert c.proven is False and not c.passed
    assert c.grid_value == sampled.value
    assert c.value <= c.grid_value + c.bound_between_points
    assert w0 < 2 * np.pi * c.worst_frequency_hz < w1

    control = pytest.importorskip("control")
    # the H-inf norm of w_G T-bar in the scaled variable x = s/w_ref (the same norm; the
    # coefficients in s span ~1e60): python-control 0.10's system_norm, 'scipy' method
    terms = eq21_terms(loop_polynomials(spec, values["k_i"], values["omega_c_rad_s"]),
                       spec.uncertainty.transfer_function())
    w_ref = 2 * np.pi * 3000.0
    num, den = [1.0], [1.0]
    for n, d in terms[0]:
        n, d = np.trim_zeros(np.asarray(n, float), "f"), np.trim_zeros(np.asarray(d, float), "f")
        num = np.polymul(num, n * w_ref ** np.arange(n.size - 1, -1, -1))
        den = np.polymul(den, d * w_ref ** np.arange(d.size - 1, -1, -1))
    scale = np.max(np.abs(den))
    hinf = control.system_norm(control.tf(num / scale, den / scale), p="inf", tol=1e-10,
                               method="scipy")
    assert abs(c.value - hinf) < 1e-6, (c.value, hinf)
