"""Reference signals and steady-state metrics (synth.harness.signals, synth.harness.metrics)."""

from __future__ import annotations

import numpy as np
import pytest

from synth.harness import (
    band_limited_noise,
    impulses,
    modified_triangle,
    periodic_spectrum,
    predicted_steady_state_error,
    predicted_steady_state_rms,
    schedule,
    steady_state_window,
    tracking_errors,
    triangle,
    triangle_from_harmonics,
    triangle_harmonics,
)
from synth.harness.signals import n_samples

FS_HZ = 50e3


def test_triangle_shape():
    r = triangle(2.5, 1000.0, FS_HZ, 3)  # seed 000: 2.5 um peak to peak
    assert r.size == 150
    assert r[0] == 0.0 and r.max() == pytest.approx(1.25 * 0.96)  # apex at sample 12.5
    assert abs(r.mean()) < 1e-12  # zero mean over whole periods
    r4 = triangle(2.5, 1000.0, 48e3, 2)  # 48 samples: apex on a sample
    assert r4.max() - r4.min() == pytest.approx(2.5, abs=1e-12)
    assert np.allclose(np.abs(np.diff(r4)), 2.5 * 2 * 1000.0 / 48e3)  # constant slope


def test_fractional_period_length():
    # seed 000 Table II: 1100 Hz at 50 kHz is N = 45.45 samples per period
    assert n_samples(1100.0, FS_HZ, 100) == 4545
    assert triangle(1.0, 1100.0, FS_HZ, 100).size == 4545


@pytest.mark.parametrize("n", [8, 48, 50, 100, 454])
def test_sampled_harmonics_are_the_dft_of_the_sampled_triangle(n):
    # closed form 8A/(N^2 sin^2(pi k/N)) [x cos(pi k/N) for N = 2 mod 4] vs the FFT
    r = triangle(2.0, 1.0, float(n), 1)
    _, c = periodic_spectrum(r)
    h = triangle_harmonics(2.0, n, period_samples=n)
    assert np.allclose(c[h.orders], -1j * h.amplitudes, atol=1e-13)  # sine series: -j a_k
    rest = np.delete(np.abs(c), h.orders)
    assert np.max(rest) < 1e-13  # nothing at even harmonics


def test_continuous_harmonics_rebuild_the_triangle():
    # 8A/(pi^2 k^2) series, many terms: the sampled sum approaches the triangle (tail ~ 1/K)
    r = triangle(2.0, 1000.0, 48e3, 1)
    rh = triangle_from_harmonics(2.0, 1000.0, 48e3, 1, n_odd=2000)
    assert np.max(np.abs(rh - r)) < 1e-3
    # seed 001 Sec. IV-B: seven odd harmonics reach 97.11 % of the peak
    r7 = triangle_from_harmonics(2.0, 1000.0, 48e3, 1, n_odd=7)
    k = np.arange(1, 14, 2)
    assert r7.max() == pytest.approx(8 / np.pi**2 * np.sum(1.0 / k**2), rel=1e-12)


def test_modified_triangle_seed003_fig17():
    # Seed 003 Fig. 17: 14.25 um amplitude, 27 um linear range with h = 0.9 (alpha = 15 um)
    fs = 50e3
    r = modified_triangle(30.0, 500.0, fs, 0.9, n_periods=2)  # apex on a sample
    assert r.max() == pytest.approx(14.25, abs=1e-12)
    assert r.min() == pytest.approx(-14.25, abs=1e-12)
    slope = 30.0 * 2 * 500.0 / fs  # ramp increment per sample of the regular triangle
    d = np.diff(r)
    linear = np.abs(r[:-1]) < 13.5 - 1e-9  # |r| < h alpha = 13.5: exactly the triangle ramps
    assert np.allclose(np.abs(d[linear & (np.abs(r[1:]) < 13.5 - 1e-9)]), slope)
    # C1: the slope changes by at most the spline's second difference 16 alpha dp^2 / (1 - h)
    # (dp = scan/fs periods per sample); a kink would jump by 2 * slope = 1.2
    dp = 500.0 / fs
    dd = np.abs(np.diff(d))
    assert dd.max() == pytest.approx(16 * 15.0 * dp**2 / (1 - 0.9), rel=1e-9)
    # h = 1 is the regular triangle
    assert np.allclose(modified_triangle(30.0, 500.0, fs, 1.0), triangle(30.0, 500.0, fs, 1))


def test_modified_triangle_has_less_high_frequency_content():
    # the reason seed 003 uses it: less spectral content at high harmonics
    n = 100
    _, c_tri = periodic_spectrum(triangle(2.0, 500.0, FS_HZ, 1))
    _, c_mod = periodic_spectrum(modified_triangle(2.0, 500.0, FS_HZ, 0.9))
    assert np.sum(np.abs(c_mod[15:n // 2]) ** 2) < 0.5 * np.sum(np.abs(c_tri[15:n // 2]) ** 2)


def test_band_limited_noise():
    # seed 001 Sec. IV-C: ambient noise in 0-800 Hz
    x = band_limited_noise(20000, FS_HZ, cutoff_hz=800.0, rms=3e-3, rng=7)
    assert np.sqrt(np.mean(x**2)) == pytest.approx(3e-3, rel=1e-12)
    spec = np.abs(np.fft.rfft(x))
    f = np.fft.rfftfreq(x.size, 1 / FS_HZ)
    assert np.max(spec[f > 800.0]) < 1e-12 * np.max(spec)
    assert np.array_equal(x, band_limited_noise(20000, FS_HZ, cutoff_hz=800.0, rms=3e-3, rng=7))
    assert not np.array_equal(x, band_limited_noise(20000, FS_HZ, cutoff_hz=800.0, rms=3e-3,
                                                    rng=8))


def test_impulses_and_schedule():
    assert impulses(6, [0, 5], [1.0, -2.0]).tolist() == [1.0, 0, 0, 0, 0, -2.0]
    # seed 001 Sec. III-C: beta 0 for 2.5 cycles, linear to 0.9 at 4.5 cycles, then 0.9
    n = 100
    b = schedule(10 * n, [2.5 * n, 4.5 * n], [0.0, 0.9])
    assert b[: 250].max() == 0.0 and b[450:].min() == pytest.approx(0.9)
    assert b[350] == pytest.approx(0.45)


# ---------------------------------------------------------------------------------------------
# metrics
# ---------------------------------------------------------------------------------------------


def test_tracking_errors_eq27_28():
    # seed 000 eq. (27)-(28) on a hand-made error: last 10 periods only, % of the range
    n = 40
    r = triangle(2.5, 1.0, float(n), 30)
    e = np.zeros(r.size)
    e[: 20 * n] = 5.0  # transient: outside the window
    tail = np.tile(np.r_[0.1, -0.1, np.zeros(n - 2)], 10)
    e[20 * n:] = tail
    m = tracking_errors(e, r, period_samples=n, n_periods=10)
    assert m.window == slice(20 * n, 30 * n)
    assert m.e_max == pytest.approx(0.1) and m.e_max_pct == pytest.approx(0.1 / 2.5 * 100)
    assert m.e_rms == pytest.approx(0.1 * np.sqrt(2 / n))
    assert m.e_rms_pct == pytest.approx(100 * 0.1 * np.sqrt(2 / n) / 2.5)


def test_prediction_of_a_scaled_and_delayed_reference():
    # S = constant 0.3 e^{-j 2 omega}: steady e = 0.3 r(n - 2), rms = 0.3 rms(r)
    n = 64
    r = triangle(2.0, 1.0, float(n), 1)
    w, c = periodic_spectrum(r)
    def s(om):
        return 0.3 * np.exp(-2j * om)
    assert predicted_steady_state_rms(s, c, omega=w) == pytest.approx(
        0.3 * np.sqrt(np.mean(r**2)), rel=1e-12)
    assert np.allclose(predicted_steady_state_error(s, r), 0.3 * np.roll(r, 2))


def test_prediction_weights_dc_and_nyquist():
    # a constant and (-1)^n have rms equal to their amplitude, not amplitude/sqrt(2)
    n = 8
    x = 0.5 + 0.25 * (-1.0) ** np.arange(n)
    w, c = periodic_spectrum(x)
    assert predicted_steady_state_rms(np.ones(w.size), c, omega=w) == pytest.approx(
        np.sqrt(np.mean(x**2)), rel=1e-12)


BAD = [
    (lambda: steady_state_window(100, 30.0, 10), r"n_periods: the window of 10 periods \(300"),
    (lambda: steady_state_window(100, -3.0), r"period_samples: expected a positive number"),
    (lambda: tracking_errors(np.zeros(5), np.zeros(6), period_samples=1),
     r"e, r: expected 1-D arrays of equal length"),
    (lambda: tracking_errors(np.zeros(50), np.zeros(50), period_samples=5),
     r"range_: expected a positive reference range, got 0.0"),
    (lambda: predicted_steady_state_rms([1.0, 2.0], [1.0]),
     r"sensitivity, amplitudes: expected equal lengths"),
    (lambda: predicted_steady_state_rms(np.abs, [1.0]), r"omega: expected the harmonic"),
    (lambda: predicted_steady_state_error(np.ones(3), np.ones(8)),
     r"sensitivity: expected 5 values"),
    (lambda: triangle(-1.0, 1.0, 10.0, 1), r"range_: expected a positive number, got -1.0"),
    (lambda: triangle(1.0, 30e3, FS_HZ, 1), r"scan_hz: expected below the Nyquist rate"),
    (lambda: triangle_harmonics(1.0, 0), r"n_odd: expected a positive integer, got 0"),
    (lambda: triangle_harmonics(1.0, 3, period_samples=45), r"period_samples: expected an even"),
    (lambda: modified_triangle(1.0, 10.0, 1e3, 1.5), r"h: expected a linear fraction 0 < h <= 1"),
    (lambda: band_limited_noise(100, FS_HZ, cutoff_hz=10.0, low_hz=1.0),
     r"cutoff_hz: the band \[1.0, 10.0\] Hz holds no FFT bin"),
    (lambda: impulses(5, [7]), r"at: expected integer sample indices in \[0, 5\)"),
    (lambda: schedule(5, [0, 1], [0.0]), r"knots, values: expected two 1-D arrays of equal"),
    (lambda: schedule(5, [3, 1], [0.0, 1.0]), r"knots: expected non-decreasing"),
]


@pytest.mark.parametrize(("call", "match"), BAD)
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()
