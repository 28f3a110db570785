"""compose's small-gain checks over the continuum (synth.tasks.compose.certify).

``rho = |h - N_f Gamma|`` of the combined loop is bounded between grid points from per-stage
and baseline-loop slope bounds (synth.certify.slope_bounds); a resonance placed between two
points of the verification grid (8x the design grid, synth.certify.grid.DENSITY) passes
the sampled check and fails the continuum one, which reports the true peak.
"""

from __future__ import annotations

import numpy as np
import pytest

from synth.certify.enclosure import Enclosure
from synth.certify.grid import check_from_values, verification_grid
from synth.certify.slope_bounds import small_gain_enclosure, state_space_slopes
from synth.harness import PluginLoop, Stage, pi_state_space, small_gain
from synth.tasks.compose.certify import continuum_small_gain

FS = 50e3


def _resonant_loop(theta: float, r: float, peak: float) -> PluginLoop:
    """A CRC loop (plant-input injection, ``h = 0``) on a first-order plant whose RC filter
    ``g z^-N b/a`` has a pole pair at ``r e^{+-j theta}``, scaled so that ``rho`` peaks at
    about ``peak``: ``rho = |N_f P_d|``."""
    a = np.real(np.poly([r * np.exp(1j * theta), r * np.exp(-1j * theta)]))
    base = PluginLoop(([0.5], [1.0, -0.5]), pi_state_space(0.1, 6000.0, FS), fs_hz=FS)
    z1 = np.exp(-1j * theta)
    res = 1.0 / np.polyval(a[::-1], z1)
    pd = base.baseline_responses([theta])["Pd"][0]
    g = peak / abs(res * pd)
    return base.with_rc([Stage.filter([1.0], a, delay=40, gain=g)], inject="plant_input")


def test_resonance_between_grid_points_is_found_and_fails():
    w = verification_grid(257)                       # 2049 points, spacing pi/2048
    theta = 0.5 * (w[700] + w[701])                  # halfway between two grid points
    loop = _resonant_loop(theta, 1 - 1e-4, 1.5)      # half-power width ~2e-4 << 1.5e-3
    sampled = check_from_values("sg", small_gain(loop, w), bound=1.0,
                                frequency_hz=w * FS / (2 * np.pi))
    assert sampled.passed and sampled.value < 0.3    # where we looked, all is well
    c = continuum_small_gain("sg", loop, w, FS, "toy")
    dense = np.linspace(w[700], w[701], 400_001)     # spacing 3.8e-9 rad around the peak
    ref = float(small_gain(loop, dense).max())
    assert abs(c.value - ref) < 1e-6, (c.value, ref)
    assert ref > 1.4 and c.proven is False and not c.passed
    assert c.grid_value == sampled.value
    assert c.value <= c.grid_value + c.bound_between_points     # the bound holds
    assert c.worst_frequency_hz == pytest.approx(theta * FS / (2 * np.pi), abs=1e-3)


def test_enclosure_bounds_hold_on_a_dense_grid():
    # the same loop, well damped: proven, and between every pair of grid points the dense
    # values stay under the interval bound (the invariant the proof rests on)
    w = verification_grid(129)
    loop = _resonant_loop(1.0, 0.9, 0.8)
    c = continuum_small_gain("sg", loop, w, FS, "toy")
    assert c.proven and c.passed
    dense = np.linspace(0.0, np.pi, 400_001)
    v = small_gain(loop, dense)
    assert c.grid_value <= c.value <= v.max() + 1e-9
    up = small_gain_enclosure(loop, w).sup()
    idx = np.searchsorted(w, dense, side="right").clip(1, w.size - 1) - 1
    assert np.all(v <= up[idx] + 1e-12)


def test_slope_bounds_hold():
    # |f(w') - f(w)| <= slope |w' - w| inside each interval, for a rational stage with poles
    # near the circle (a 6th-order Butterworth at 0.02 fs: its expanded coefficients cancel
    # to 1e-6 at DC, the root factors do not) and for a baseline loop's state space
    from scipy import signal

    w = np.linspace(0.0, np.pi, 2049)
    b, a = signal.butter(6, 0.04)
    e = Enclosure.rational(b, a, w)
    assert np.all(np.isfinite(e.slope))
    dense = np.linspace(0.0, np.pi, 2048 * 16 + 1)
    fd = np.polyval(b[::-1], np.exp(-1j * dense)) / np.polyval(a[::-1], np.exp(-1j * dense))
    num = np.abs(np.diff(fd)) / np.diff(dense)
    idx = np.searchsorted(w, dense[:-1], side="right").clip(1, w.size - 1) - 1
    assert np.all(num <= e.slope[idx] * (1 + 1e-9) + 1e-12)   # 1e-12: rounding near z = -1
    assert e.slope.max() < 5 * num.max()            # and not far above the true slope
    loop = PluginLoop(([0.5], [1.0, -0.5]), pi_state_space(0.1, 6000.0, FS), fs_hz=FS)
    ss = loop.baseline_state_space()
    s = state_space_slopes(ss.A, ss.B, ss.C, w)
    t0 = loop.baseline_responses(dense)["T0"]
    assert np.all(np.abs(np.diff(t0)) / np.diff(dense) <= s[0, 0][idx] * (1 + 1e-9) + 1e-12)
