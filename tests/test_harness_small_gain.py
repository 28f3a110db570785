"""``synth.harness.small_gain``: rho = |h - N_f Gamma| of a PluginLoop reduces to the seeds'
special cases, each built with the tasks' own public pieces.

* seed 000 (Li, Chen, Aphale, Zhu, fractional RC with LP FIR-VFDF) eq. (21):
  ``rho = |F| |1 - kc z^m C_i T|`` (``Setup.small_gain``);
* seed 001 (Li, Gu, Yang, Zhu, MRC, IEEE T-ASE 2015) eq. (12): CRC
  ``rho = |q| |P P_ZPET - z^-m| / |1 + P C|`` (``LoopResponses.stability_ratio``) and MRC
  ``rho = |beta - (1 - beta) z^m q Gamma|`` with ``z^m Gamma = (G - 1)/(1 + P C)``.

Tolerances: both sides are O(1) products of the same rational responses evaluated along
different paths (state-space resolvents of the harness vs. polynomial ratios of the tasks);
the baseline loops have condition numbers up to ~1e4 near their resonances, so agreement is
asked to 1e-9 absolute, well above the observed ~1e-14.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from synth import load_problem
from synth.filters import farrow
from synth.filters.lowpass import family_taps
from synth.harness import PluginLoop, Stage, small_gain
from synth.lti import fir_response, zero_phase_taps
from synth.tasks.mrc_lowpass.bounds import LoopResponses
from synth.tasks.mrc_lowpass.evaluate import mrc_loop
from synth.tasks.mrc_lowpass.setup import setup as mrc_task_setup
from synth.tasks.vfd.schemes import scheme_filter
from synth.tasks.vfd.setup import Setup

ROOT = Path(__file__).resolve().parents[1]
W = np.linspace(0.0, np.pi, 4001)[1:]  # DC excluded: the PI integrator makes 1 + PC infinite


@pytest.fixture(scope="module")
def vfd_setup():
    spec = load_problem(ROOT / "problems" / "fractional_rc.toml").spec
    return Setup(spec), farrow.g_closed_form(spec.filter)


@pytest.fixture(scope="module")
def mrc_setup():
    return mrc_task_setup(load_problem(ROOT / "problems" / "mrc_lowpass.toml").spec)


@pytest.mark.parametrize("scheme", ["RC", "LIFRC", "FDFRC"])
@pytest.mark.parametrize("scan_hz", [1100.0, 50e3 / 31.5])
def test_seed000_eq21(vfd_setup, scheme, scan_hz):
    st, G = vfd_setup
    spec = st.spec
    filt = scheme_filter(scheme, st.fs_hz / scan_hz, q_taps=spec.q_taps, G=G,
                         n1_vfd=spec.filter.n1, lagrange_order=spec.lagrange_order)
    rho = small_gain(st.plugin_loop(filt), W)
    expected = st.small_gain(filt, W)
    np.testing.assert_allclose(rho, expected, rtol=0, atol=1e-9)
    # the paper design is stable: a real certificate, not 0 = 0
    assert 0.1 < np.max(rho) < 1.0


def _q_family(a, i):
    """Seed 001 eq. (10) ``q = (a z^-1 + (1 - 2a) + a z)^i`` as causal taps and its response."""
    taps = family_taps(a, i)
    return taps, fir_response(taps, W, first_index=-i).real


@pytest.mark.parametrize("period", [100, 50])  # 500 Hz and 1000 Hz at 50 kHz (Table I)
@pytest.mark.parametrize("a, i", [(0.25, 1), (0.1, 3)])
def test_seed001_crc_eq12(mrc_setup, period, a, i):
    st = mrc_setup
    taps, q = _q_family(a, i)
    loop = mrc_loop(st.loop, st.inverse, taps, i, period, "CRC")
    resp = LoopResponses(st.spec.plant, st.controller, st.inverse, W)
    np.testing.assert_allclose(small_gain(loop, W), resp.stability_ratio(q), rtol=0, atol=1e-9)


@pytest.mark.parametrize("beta", [0.0, 0.5, 0.9])
def test_seed001_mrc(mrc_setup, beta):
    st = mrc_setup
    taps, q = _q_family(0.25, 1)
    loop = mrc_loop(st.loop, st.inverse, taps, 1, 100, "MRC", beta)
    resp = LoopResponses(st.spec.plant, st.controller, st.inverse, W)
    # z^m Gamma = z^m (P P_ZPET - z^-m)/(1 + PC) = (G - 1)/(1 + PC), G = e^{jwm} P P_ZPET real
    expected = np.abs(beta - (1.0 - beta) * q * (resp.g - 1.0) / (1.0 + resp.pc))
    rho = small_gain(loop, W)
    np.testing.assert_allclose(rho, expected, rtol=0, atol=1e-9)
    if beta == 0.0:  # MRC at beta = 0 is CRC (seed 001 eq. 7)
        np.testing.assert_allclose(rho, resp.stability_ratio(q), rtol=0, atol=1e-9)
    # beta < 1 contracts rho towards beta: rho <= beta + (1 - beta) rho_CRC (triangle ineq.)
    assert np.all(rho <= beta + (1 - beta) * resp.stability_ratio(q) + 1e-12)


def test_zero_phase_general_fir_crc(mrc_setup):
    # the general FIR of mrc_lowpass (half taps, M = 8) through the same path
    st = mrc_setup
    half = np.array([0.3, 0.22, 0.1, 0.03, -0.01, -0.02, -0.005, 0.002, 0.001])
    half[0] = 1.0 - 2.0 * half[1:].sum()  # unity DC gain, q(0) = 1
    taps = zero_phase_taps(half)
    loop = mrc_loop(st.loop, st.inverse, taps, 8, 100, "CRC")
    resp = LoopResponses(st.spec.plant, st.controller, st.inverse, W)
    q = fir_response(taps, W, first_index=-8).real
    np.testing.assert_allclose(small_gain(loop, W), resp.stability_ratio(q), rtol=0, atol=1e-9)


def test_no_rc_and_bad_arguments():
    loop = PluginLoop(([0.5], [1.0, -0.5]), ([0.1], [1.0]), fs_hz=1e3)
    # no RC path: h = 0, N_f = 1 (empty product), Gamma = T, so rho = |T|
    np.testing.assert_allclose(small_gain(loop, W), np.abs(loop.baseline_complementary(W)),
                               rtol=0, atol=1e-14)
    two = PluginLoop(([0.5], [1.0, -0.5]), ([0.1], [1.0]),
                     rc=[Stage.loop(delay=3), Stage.loop(delay=4)], fs_hz=1e3)
    with pytest.raises(ValueError, match="at most one loop stage"):
        small_gain(two, W)
    with pytest.raises(ValueError, match="loop: expected a PluginLoop"):
        small_gain("loop", W)
