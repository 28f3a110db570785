"""The exact periodic steady state: ``sample_period`` and ``periodic_steady_state``.

The prediction is checked against the time simulation of seed 000's RC / FDFRC loops (plant of
eq. 26, PI of Table I, FIR-VFDF of eq. 16 by the closed-form WLS) at fractional ``N = fs/f``:
1100 Hz (``N = 45.45 = 500/11``) and 1587.3 Hz (``N = 500000/15873``).  The simulation runs over
whole sample periods until the slowest closed-loop mode has decayed below 1e-12 of its start,
so the last period is the steady state to far better than the 1e-6 asked of ``e_rms``.
"""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from synth import load_problem
from synth.filters import farrow
from synth.harness import (
    PluginLoop,
    periodic_steady_state,
    sample_period,
    simulate,
    triangle,
)
from synth.harness.metrics import predicted_steady_state_error
from synth.tasks.vfd.schemes import scheme_filter
from synth.tasks.vfd.setup import Setup

ROOT = Path(__file__).resolve().parents[1]
FS = 50e3
RANGE = 2.5  # um, seed 000 Sec. IV


@pytest.fixture(scope="module")
def vfd():
    spec = load_problem(ROOT / "problems" / "fractional_rc.toml").spec
    return Setup(spec), farrow.g_closed_form(spec.filter)


def _loop(vfd, scheme, scan_hz) -> PluginLoop:
    st, G = vfd
    sp = st.spec
    filt = scheme_filter(scheme, FS / scan_hz, q_taps=sp.q_taps, G=G, n1_vfd=sp.filter.n1,
                         lagrange_order=sp.lagrange_order)
    return st.plugin_loop(filt)


# -- sample_period ----------------------------------------------------------------------------


@pytest.mark.parametrize("fs, f, expected", [
    (50e3, 1100.0, (500, 11)),             # seed 000 Table II: N = 45.45
    (50e3, 1587.3, (500000, 15873)),       # the decimal as written, not 50e3/31.5
    (50e3, Fraction(100000, 63), (63, 2)),  # 50e3/31.5 exactly
    (50e3, 1562.5, (32, 1)),
    (50000, 1000, (50, 1)),
    (8000.0, 1000.0, (8, 1)),
])
def test_sample_period_exact(fs, f, expected):
    p, q = sample_period(fs, f)
    assert (p, q) == expected
    assert isinstance(p, int) and isinstance(q, int)


def test_sample_period_guard_and_bad_arguments():
    # the float of 50e3/31.5 is 1587.3015873015872...: taken as written its period would be
    # astronomically long; within rtol it is 63/2, and with rtol = 0 the guard stops it
    assert sample_period(50e3, 50e3 / 31.5) == (63, 2)
    with pytest.raises(ValueError, match=r"fs_hz, scan_hz: .* more than max_samples = 4194304"):
        sample_period(50e3, 50e3 / 31.5, rtol=0.0)
    with pytest.raises(ValueError, match=r"rtol: expected a number in \[0, 1e-6\)"):
        sample_period(50e3, 1100.0, rtol=0.1)
    with pytest.raises(ValueError, match="more than max_samples = 1000"):
        sample_period(50e3, 1587.3, max_samples=1000)
    with pytest.raises(ValueError, match="scan_hz: expected below the Nyquist rate 25000 Hz"):
        sample_period(50e3, 30e3)
    with pytest.raises(ValueError, match="fs_hz: expected a positive rate"):
        sample_period(-1.0, 10.0)
    with pytest.raises(ValueError, match="scan_hz: expected a positive finite rate"):
        sample_period(50e3, float("nan"))
    with pytest.raises(ValueError, match="max_samples: expected an integer >= 2"):
        sample_period(50e3, 1100.0, max_samples=1.5)


@pytest.mark.parametrize("scan", [1100.0, 1587.3])
def test_triangle_of_q_periods_is_one_sample_period(scan):
    # signals.triangle with n_periods = q gives exactly p samples, and a longer record repeats
    # it every p samples (to the rounding of the float phase i * f/fs, ~1e-11 at i = 1e6)
    p, q = sample_period(FS, scan)
    one = triangle(RANGE, scan, FS, q)
    assert one.size == p
    three = triangle(RANGE, scan, FS, 3 * q).reshape(3, p)
    assert np.max(np.abs(three - one)) < 1e-10


# -- periodic_steady_state ---------------------------------------------------------------------


def test_unit_sensitivity_gives_the_reference():
    # S = 1: e = r exactly (rfft/irfft round trip), for a callable and for bin values
    p, q = sample_period(FS, 1100.0)
    r = triangle(RANGE, 1100.0, FS, q)
    for s in (np.ones_like, np.ones(p // 2 + 1)):
        ss = periodic_steady_state(s, r, fs_hz=FS, scan_hz=1100.0)
        np.testing.assert_allclose(ss.e, r, rtol=0, atol=1e-14)
        # sampled triangle peaks: the samples nearest +-A at N = 45.45 reach A (i = 125 hits
        # the quarter period of the 11th period exactly: 125 * 11/500 = 2.75)
        assert ss.e_max_pct == pytest.approx(50.0, abs=1e-12)
        assert ss.range_ == pytest.approx(RANGE, abs=1e-12)


@pytest.mark.parametrize("scheme, scan", [("RC", 1100.0), ("FDFRC", 1100.0),
                                          ("FDFRC", 1587.3)])
def test_prediction_matches_simulation(vfd, scheme, scan):
    loop = _loop(vfd, scheme, scan)
    p, q = sample_period(FS, scan)
    pred = periodic_steady_state(loop.sensitivity, triangle(RANGE, scan, FS, q), fs_hz=FS,
                                 scan_hz=scan, range_=RANGE)
    # decay: the slowest closed-loop mode (|pole| 0.981 RC, 0.994 FDFRC) must fall below 1e-12
    rho = float(np.max(np.abs(loop.poles())))
    assert rho < 1.0
    periods = 1 + int(np.ceil(np.log(1e-12) / np.log(rho) / p))
    r = triangle(RANGE, scan, FS, periods * q)
    e = simulate(loop, r).e.reshape(periods, p)
    e_rms = float(np.sqrt(np.mean(e[-1] ** 2)))
    # observed ~1e-13 (RC) .. 4e-13 (FDFRC); 1e-6 is the bar of the issue
    assert abs(e_rms / pred.e_rms - 1.0) < 1e-6
    # the waveform itself, phases included
    assert np.max(np.abs(e[-1] - pred.e)) < 1e-6 * pred.e_max
    assert pred.e_rms_pct == pytest.approx(100 * pred.e_rms / RANGE, rel=1e-15)


def _old_vfd_series_rms(sensitivity, range_, n_period):
    """The prediction vfd used before the exact steady state (its former ``predicted_rms``):
    the continuous triangle's first 2000 N + 200 odd harmonics folded into [0, pi], lines on
    the same frequency added, sqrt(sum |S c|^2 / 2) (DC and Nyquist: Re(S c)^2)."""
    k = 2 * np.arange(int(np.ceil(2000 * n_period)) + 200) + 1
    c = -1j * 8 * (range_ / 2) * np.where(((k - 1) // 2) % 2 == 0, 1.0, -1.0) / (np.pi * k) ** 2
    th = np.mod(k * 2 * np.pi / n_period, 2 * np.pi)
    flip = th > np.pi
    th, c = np.where(flip, 2 * np.pi - th, th), np.where(flip, np.conj(c), c)
    uk, inv = np.unique(np.round(th * 1e7).astype(np.int64), return_inverse=True)
    amp, om = np.zeros(uk.size, complex), np.zeros(uk.size)
    np.add.at(amp, inv, c)
    om[inv] = th
    e = np.asarray(sensitivity(om)) * amp
    edge = np.isclose(om, 0.0, atol=1e-12) | np.isclose(om, np.pi, atol=1e-12)
    return float(np.sqrt(np.sum(np.where(edge, e.real ** 2, np.abs(e) ** 2 / 2))))


@pytest.mark.parametrize("scan, tol", [(1100.0, 2e-5), (1587.3, 1e-8)])
def test_old_vfd_prediction_is_truncated_alias_series(vfd, scan, tol):
    # vfd's former predicted_rms (above) sums the continuous triangle's first 2000 N + 200 odd
    # harmonics folded into [0, pi].  At N = 500/11 the aliases of each of the 125 bins are
    # coherent and their truncated tail is O(1/K) of a high bin's amplitude: the old value is
    # 1.2e-5 (FDFRC) / 3e-7 (RC) low, shrinking 10x for 10x more harmonics.  At N = 500000/15873
    # the lines barely alias within K and the tail is incoherent, O(1/K^3): 3e-9.
    loop = _loop(vfd, "FDFRC", scan)
    p, q = sample_period(FS, scan)
    new = periodic_steady_state(loop.sensitivity, triangle(RANGE, scan, FS, q), fs_hz=FS,
                                scan_hz=scan, range_=RANGE)
    old = 100 * _old_vfd_series_rms(loop.sensitivity, RANGE, FS / scan) / RANGE
    assert abs(old / new.e_rms_pct - 1.0) < tol
    assert old <= new.e_rms_pct  # truncation only removes alias content here


def test_is_predicted_steady_state_error():
    # one computation: the metrics function is the period error of predicted_steady_state_error
    p, q = sample_period(FS, 1100.0)
    r = triangle(RANGE, 1100.0, FS, q)

    def s(w):
        return 1 - 0.5 * np.exp(-1j * w)

    ss = periodic_steady_state(s, r, fs_hz=FS, scan_hz=1100.0)
    np.testing.assert_array_equal(ss.e, predicted_steady_state_error(s, r))
    # and S = 1 - z^-1/2 in time: e(n) = r(n) - r(n-1)/2, periodically
    np.testing.assert_allclose(ss.e, r - 0.5 * np.roll(r, 1), rtol=0, atol=1e-13)
    assert set(ss.to_dict()) == {"e_max", "e_rms", "e_max_pct", "e_rms_pct", "range",
                                 "samples", "periods"}


def test_bad_arguments():
    p, q = sample_period(FS, 1100.0)
    r = triangle(RANGE, 1100.0, FS, q)
    with pytest.raises(ValueError, match=r"reference: expected one sample period of p = 500 "):
        periodic_steady_state(np.ones_like, r[:-1], fs_hz=FS, scan_hz=1100.0)
    with pytest.raises(ValueError, match="reference: expected finite"):
        periodic_steady_state(np.ones_like, np.full(p, np.nan), fs_hz=FS, scan_hz=1100.0)
    with pytest.raises(ValueError, match=r"sensitivity: expected 251 values"):
        periodic_steady_state(np.ones(250), r, fs_hz=FS, scan_hz=1100.0)
    with pytest.raises(ValueError, match="range_: expected a positive"):
        periodic_steady_state(np.ones_like, r, fs_hz=FS, scan_hz=1100.0, range_=0.0)
