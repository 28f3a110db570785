"""synth.harness.almost_periodic: the steady-state rms of a sampled triangle from its harmonic
series, for scan rates with no short sample period.

Independent checks: the exact periodic steady state over a long but computable sample period
(the DFT of the sampled reference, synth.harness.steady_state.periodic_rms), a direct time
average of the filtered triangle, and the series' own bound on what it leaves out.
"""

from __future__ import annotations

import numpy as np
import pytest

from synth.harness.almost_periodic import (
    folded_omega,
    triangle_series_rms,
    triangle_tail_rms,
)
from synth.harness.signals import triangle
from synth.harness.steady_state import periodic_rms, sample_period

FS = 50e3


def _fir(taps):
    """``S(e^{jw}) = sum_n taps[n] e^{-jwn}`` and its time-domain filter."""
    taps = np.asarray(taps, dtype=float)

    def s(w):
        return np.exp(-1j * np.outer(np.asarray(w), np.arange(taps.size))) @ taps

    return s


#: A high-pass, RC-like sensitivity: small at DC, |S| up to 1.9 near Nyquist.
S_HP = _fir([1.0, -0.9])


def test_series_equals_the_exact_periodic_steady_state():
    """fs/f = 100003/2000 has a sample period of p = 100003 samples: the exact DFT method
    applies, and the series (whose harmonics never alias below p/2) agrees with it within
    the stated tail bound plus the harmonics' coincidences beyond p/2 (1e-9 relative)."""
    from fractions import Fraction

    scan = Fraction(2000 * 50000, 100003)
    p, q = sample_period(FS, scan)
    assert p == 100003
    r = triangle(2.0, float(scan), FS, q)
    omega = 2 * np.pi * np.arange(p // 2 + 1) / p
    exact = periodic_rms(S_HP(omega), r, fs_hz=FS, scan_hz=scan, range_=2.0)[0][0]
    res = triangle_series_rms(S_HP, 2.0, scan_hz=float(scan), fs_hz=FS, rtol=1e-6)
    assert res.converged
    assert abs(res.e_rms[0] - exact) <= res.tail_bound[0] + 1e-9 * exact


def test_series_agrees_with_a_time_average():
    """At a rate with no short period (fs/f = 40.5000...01: 1234.5678901 Hz as written) the
    filtered sampled triangle's mean square over 4e6 samples, 10^5 periods, is the series'
    to 1e-3 (the aliases beat slowly against each other near N = 81/2)."""
    scan = 1234.5678901
    with pytest.raises(ValueError, match="max_samples"):
        sample_period(FS, scan)
    res = triangle_series_rms(S_HP, 2.0, scan_hz=scan, fs_hz=FS)
    n = np.arange(4_000_000)
    ph = np.mod(n * (scan / FS), 1.0)
    tri = np.where(ph < 0.25, 4 * ph, np.where(ph < 0.75, 2 - 4 * ph, 4 * ph - 4))
    e = tri[1:] - 0.9 * tri[:-1]
    assert np.sqrt(np.mean(e ** 2)) == pytest.approx(res.e_rms[0], rel=1e-3)


def test_tail_bound_holds():
    """A series cut at 64 harmonics lies below the converged one by less than its bound
    (the tail's power adds: e_K <= e_rms <= sqrt(e_K^2 + (sup|S| rms(r_tail))^2)), and the
    bound is within 20x of the true gap."""
    scan = 987.654321
    full = triangle_series_rms(S_HP, 2.0, scan_hz=scan, fs_hz=FS, rtol=1e-9)
    short = triangle_series_rms(S_HP, 2.0, scan_hz=scan, fs_hz=FS, rtol=1e-9,
                                max_harmonics=64)
    assert not short.converged and short.harmonics == 64
    gap = full.e_rms[0] - short.e_rms[0]
    assert 0 < gap <= short.tail_bound[0] < 20 * gap


def test_tail_rms_bound_against_the_sum():
    """``triangle_tail_rms`` bounds the exact tail sum from above, within 2 % for K >= 99."""
    for last in (99, 999):
        k = np.arange(last + 2, 2_000_001, 2)
        exact = np.sqrt(np.sum((8 / np.pi ** 2 / k ** 2) ** 2 / 2))
        assert exact <= triangle_tail_rms(2.0, last) <= 1.02 * exact


def test_several_loops_at_once_and_pct():
    """Rows of ``sensitivity`` are loops; ``e_rms_pct`` is 100 e_rms / range."""
    two = lambda w: np.stack([S_HP(w), 0.5 * S_HP(w)])  # noqa: E731
    res = triangle_series_rms(two, 2.5, scan_hz=777.7777, fs_hz=FS)
    assert res.e_rms[1] == pytest.approx(0.5 * res.e_rms[0], rel=1e-12)
    np.testing.assert_allclose(res.e_rms_pct, 100 * res.e_rms / 2.5, rtol=1e-15)


def test_short_period_is_refused():
    """1100 Hz repeats every 500 samples: harmonics above 250 alias onto lower ones, so the
    powers do not add; the exact periodic steady state is the method there."""
    with pytest.raises(ValueError, match="repeats every 500 samples"):
        triangle_series_rms(S_HP, 2.0, scan_hz=1100.0, fs_hz=FS)


@pytest.mark.parametrize("kwargs, match", [
    ({"range_": -1.0}, "range_"), ({"rtol": 0.0}, "rtol"), ({"scan_hz": 30e3}, "scan_hz")])
def test_bad_arguments(kwargs, match):
    args = {"range_": 2.0, "scan_hz": 1234.5678901, "fs_hz": FS, **kwargs}
    with pytest.raises(ValueError, match=match):
        triangle_series_rms(S_HP, args.pop("range_"), **args)


def test_folded_omega_is_symmetric_about_nyquist():
    """Harmonic k at f and at fs - f land on the same folded frequency in [0, pi]."""
    k = np.arange(1, 200, 2)
    a, b = folded_omega(k, 1234.5, FS), folded_omega(k, FS - 1234.5, FS)
    np.testing.assert_allclose(a, b, atol=1e-9)
    assert a.min() >= 0 and a.max() <= np.pi
