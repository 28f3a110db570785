"""Coleman-Hodgdon hysteresis (seed 001 eq. 2-3): width, exactness, closed-loop use."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from synth.harness import ColemanHodgdon, PluginLoop, simulate, triangle
from synth.harness.hysteresis import apply_hysteresis

FS_HZ = 50e3


def eq3_reference(h: ColemanHodgdon, v: np.ndarray) -> np.ndarray:
    """Pure-python seed 001 eq. (3), integrated by quadrature on each monotone segment.

    ``d(v) = (w_0 - K v_0) e^{-alpha (v - v_0) s} + e^{-alpha v s} int_{v_0}^{v} (b - K)
    e^{alpha tau s} dtau`` with ``(v_0, w_0)`` the last reversal and ``s = sgn(vdot)``;
    ``w = K v + d``.  Independent of the kernel's closed-form step.
    """
    out = np.empty(v.size)
    v0, w0 = h.v0, h.w0
    prev, s_prev = h.v0, 0.0
    for i, vi in enumerate(v):
        s = math.copysign(1.0, vi - prev)
        if s != s_prev and i > 0:  # reversal at the previous sample: new segment
            v0, w0 = prev, out[i - 1]
        s_prev = s
        integral = integrate.quad(lambda tau, s=s: (h.b - h.k) * math.exp(h.alpha * tau * s),
                                  v0, vi, epsabs=1e-14, epsrel=1e-13)[0]
        d = (w0 - h.k * v0) * math.exp(-h.alpha * (vi - v0) * s) + math.exp(
            -h.alpha * vi * s) * integral
        out[i] = h.k * vi + d
        prev = vi
    return out


def test_kernel_matches_eq3_reference():
    # piecewise-linear input with reversals (no zero increments: sgn(vdot) must be defined)
    v = np.array([0.1, 0.35, 0.7, 1.0, 0.62, 0.2, 0.5, -0.4, -0.9, -0.2, 0.8, 0.75, 0.1, 0.3])
    for h in (ColemanHodgdon(alpha=2.0, b=0.7), ColemanHodgdon(alpha=0.8, b=1.3, k=2.0, v0=0.05,
                                                               w0=0.2)):
        assert np.allclose(h.apply(v), eq3_reference(h, v), rtol=1e-10, atol=1e-12)


def _loop_width(v, w):
    """Max vertical distance between the branches of one steady period, and the range of w."""
    dv = np.diff(v)
    up = dv > 0
    vu, wu, vd, wd = v[1:][up], w[1:][up], v[1:][~up], w[1:][~up]
    grid = np.linspace(v.min(), v.max(), 801)
    ou, od = np.argsort(vu), np.argsort(vd)
    width = np.max(np.abs(np.interp(grid, vd[od], wd[od]) - np.interp(grid, vu[ou], wu[ou])))
    return width, w.max() - w.min()


@pytest.mark.parametrize("shape", ["triangle", "sine"])
@pytest.mark.parametrize("amplitude", [1.0, 40.0])
def test_default_width_is_10_to_15_percent(shape, amplitude):
    # Seed 001 Fig. 8: open-loop hysteresis h/H of the stage at 1 kHz is 10-15 % of the range.
    # The default parameters are scaled by the input amplitude, so the ratio holds for any.
    n = int(FS_HZ / 1000.0)
    h = ColemanHodgdon.default(amplitude)
    if shape == "triangle":
        v = triangle(2 * amplitude, 1000.0, FS_HZ, 3)
    else:
        v = amplitude * np.sin(2 * np.pi * 1000.0 * np.arange(3 * n) / FS_HZ)
    w = h.apply(v)
    width, rng = _loop_width(v[-n - 1:], w[-n - 1:])
    assert 0.10 <= width / rng <= 0.15
    # rate independence: the same loop at 50 Hz (1000 samples per period) -- only the
    # sampling of the branches differs, so the ratio agrees to the interpolation error (1 %)
    n_slow = int(FS_HZ / 50.0)
    v_slow = (triangle(2 * amplitude, 50.0, FS_HZ, 3) if shape == "triangle" else
              amplitude * np.sin(2 * np.pi * 50.0 * np.arange(3 * n_slow) / FS_HZ))
    ws, rs = _loop_width(v_slow[-n_slow - 1:], h.apply(v_slow)[-n_slow - 1:])
    assert ws / rs == pytest.approx(width / rng, rel=0.03)


def test_width_ratio_closed_form_is_exact():
    # With the triangle's vertices on samples (48 samples per period) the discrete operator is
    # exact, so the centre width and the range match the closed form of width_ratio to 1e-12.
    h = ColemanHodgdon.default(2.0)
    v = triangle(4.0, 1000.0, 48e3, 12)  # the start-up decays by e^-4 per half period
    w = h.apply(v)
    last = w[-48:]
    centre = abs(last[24] - last[0])  # v = 0 on the descending (24) and ascending (0) branch
    ratio = centre / (last.max() - last.min())
    assert ratio == pytest.approx(h.width_ratio(2.0), rel=1e-12)
    assert h.width_ratio(2.0) == pytest.approx(0.125, abs=5e-4)  # the documented default


def test_counter_clockwise_like_a_piezo():
    # b < K: the ascending branch lies below the descending one
    h = ColemanHodgdon.default(1.0)
    v = triangle(2.0, 1000.0, 48e3, 2)
    w = h.apply(v)
    assert w[-48] < w[-24]  # v = 0 ascending vs descending


def test_closed_loop_hysteresis_is_the_operator_on_the_plant_input(plant000, pi_seed):
    # invariant: inside simulate, v = H[u_t + d_in] exactly as apply_hysteresis computes it
    loop = PluginLoop(plant000, pi_seed)
    r = triangle(2.5, 500.0, FS_HZ, 4)
    d_in = 0.01 * np.sin(np.arange(r.size) / 7.0)
    h = ColemanHodgdon.default(2.5 / 2 / 0.247)  # half-range / DC gain of seed 000 eq. (26)
    res = simulate(loop, r, d_in=d_in, hysteresis=h)
    assert np.allclose(res.v, apply_hysteresis(h, res.u + d_in), rtol=0, atol=1e-12)
    # and it matters: the linear loop gives a different error
    assert np.max(np.abs(res.e - simulate(loop, r, d_in=d_in).e)) > 1e-3


BAD = [
    (dict(alpha=0.0, b=0.5), r"alpha: expected alpha > 0, got 0.0"),
    (dict(alpha=-1.0, b=0.5), r"alpha: expected alpha > 0"),
    (dict(alpha=1.0, b=float("nan")), r"b: expected a finite number"),
    (dict(alpha=1.0, b=0.5, k=0.0), r"k: expected K > 0"),
]


@pytest.mark.parametrize(("kw", "match"), BAD)
def test_bad_parameters(kw, match):
    with pytest.raises(ValueError, match=match):
        ColemanHodgdon(**kw)


def test_bad_amplitude_and_input():
    with pytest.raises(ValueError, match=r"input_amplitude: expected a positive number, got -1"):
        ColemanHodgdon.default(-1.0)
    with pytest.raises(ValueError, match=r"v: expected a 1-D input sequence, got shape \(2, 2\)"):
        ColemanHodgdon.default().apply(np.zeros((2, 2)))
