"""Reference and disturbance signals: triangles, the modified triangle, noise, impulses.

Conventions: a triangle of peak-to-peak ``range_`` is zero mean and starts at 0
rising (sine phase), so that it equals its odd-harmonic sine series
``sum_k a_k sin(k w0 t)`` (:func:`triangle_harmonics`).  Lengths are
``round(n_periods * fs_hz / scan_hz)`` samples; sample ``i`` is at ``t = i / fs_hz``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "Harmonics",
    "band_limited_noise",
    "impulses",
    "modified_triangle",
    "n_samples",
    "schedule",
    "triangle",
    "triangle_from_harmonics",
    "triangle_harmonics",
]


def _positive(x, name) -> float:
    x = float(x)
    if not (np.isfinite(x) and x > 0):
        raise ValueError(f"{name}: expected a positive number, got {x}")
    return x


def n_samples(scan_hz: float, fs_hz: float, n_periods: float) -> int:
    """``round(n_periods * fs_hz / scan_hz)`` (the period may be fractional, Li et al. [1]_).

    Parameters
    ----------
    scan_hz : float
        Fundamental (Hz), below ``fs_hz / 2``.
    fs_hz : float
        Sampling rate (Hz).
    n_periods : float
        Number of periods.

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
       stages for high-speed scanning using low-pass FIR variable fractional delay filter",
       IEEE/ASME Transactions on Mechatronics.

    Examples
    --------
    >>> n_samples(1100.0, 50e3, 10)   # N = 45.45 samples per period (Li et al. Table II)
    455
    """
    scan_hz = _positive(scan_hz, "scan_hz")
    fs_hz = _positive(fs_hz, "fs_hz")
    n_periods = _positive(n_periods, "n_periods")
    if scan_hz >= fs_hz / 2:
        raise ValueError(f"scan_hz: expected below the Nyquist rate {fs_hz / 2:g} Hz, "
                         f"got {scan_hz:g}")
    return int(round(n_periods * fs_hz / scan_hz))


def _phase(scan_hz, fs_hz, n_periods):
    n = n_samples(scan_hz, fs_hz, n_periods)
    return np.mod(np.arange(n) * (scan_hz / fs_hz), 1.0)


def triangle(range_: float, scan_hz: float, fs_hz: float, n_periods: float) -> np.ndarray:
    """Zero-mean triangle of peak-to-peak ``range_``, starting at 0 and rising.

    Parameters
    ----------
    range_ : float
        Peak-to-peak amplitude (Li et al. [1]_: 2.5 um; the denominator of eq. 27-28).
    scan_hz, fs_hz : float
        Fundamental and sampling frequencies.
    n_periods : float
        Number of periods (the length is rounded to whole samples).

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
       stages for high-speed scanning using low-pass FIR variable fractional delay filter",
       IEEE/ASME Transactions on Mechatronics.

    Examples
    --------
    >>> triangle(2.0, 1000.0, 8000.0, 1).tolist()
    [0.0, 0.5, 1.0, 0.5, 0.0, -0.5, -1.0, -0.5]
    """
    range_ = _positive(range_, "range_")
    p = _phase(scan_hz, fs_hz, n_periods)
    a = range_ / 2.0
    return np.where(p < 0.25, 4 * a * p, np.where(p < 0.75, 2 * a - 4 * a * p, 4 * a * p - 4 * a))


@dataclass(frozen=True)
class Harmonics:
    """Sine-series harmonics ``r(t) = sum_k amplitudes[k] sin(orders[k] w0 t)``.

    ``magnitudes`` are ``|amplitudes|`` (the ``|R_k|`` of the steady-state error
    prediction, :func:`synth.harness.metrics.predicted_steady_state_rms`).
    """

    orders: np.ndarray
    amplitudes: np.ndarray

    @property
    def magnitudes(self) -> np.ndarray:
        return np.abs(self.amplitudes)

    def omega(self, scan_hz: float, fs_hz: float) -> np.ndarray:
        """Harmonic frequencies in rad/sample.

        Parameters
        ----------
        scan_hz, fs_hz : float
            Fundamental and sampling rate (Hz).
        """
        return 2.0 * np.pi * self.orders * scan_hz / fs_hz


def triangle_harmonics(range_: float, n_odd: int, *, period_samples: int | None = None
                       ) -> Harmonics:
    """The first ``n_odd`` odd harmonics of a triangle of peak-to-peak ``range_``.

    Continuous time (default): ``a_k = (8 A / (pi^2 k^2)) (-1)^((k-1)/2)``,
    ``A = range_/2``, ``k = 1, 3, 5, ...`` (C.-X. Li et al. (2015) [1]_ Sec. IV-B builds its
    triangles from the first seven).

    Sampled (``period_samples = N``, even): the harmonics of the *sampled*
    triangle :func:`triangle`, whose bin ``k`` collects the aliases ``k + m N``:
    ``a_k = 8 A (-1)^((k-1)/2) / (N^2 sin^2(pi k/N))`` for ``N = 0 mod 4`` and
    the same times ``cos(pi k/N)`` for ``N = 2 mod 4`` (from
    ``sum_m 1/(x+m)^2 = pi^2/sin^2(pi x)`` and its alternating form).  Only
    ``k < N/2`` is returned.  The steady-state error of a loop whose ``S`` stays
    near 1 up to Nyquist (an RC loop) is dominated by those high harmonics, where
    aliasing is not negligible.

    Parameters
    ----------
    range_ : float
    n_odd : int
        Number of odd harmonics (fewer when ``period_samples`` caps them).
    period_samples : int, optional
        Even number of samples per period.

    References
    ----------
    .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
       stage using modified repetitive control", IEEE Transactions on Automation Science and
       Engineering, 2015.

    Examples
    --------
    >>> h = triangle_harmonics(2.0, 3)
    >>> h.orders.tolist(), [round(float(a), 6) for a in h.amplitudes]
    ([1, 3, 5], [0.810569, -0.090063, 0.032423])
    >>> hs = triangle_harmonics(2.0, 3, period_samples=8)   # [0, .5, 1, .5, 0, -.5, -1, -.5]
    >>> [round(float(a), 6) for a in hs.amplitudes]
    [0.853553, -0.146447]
    """
    range_ = _positive(range_, "range_")
    if isinstance(n_odd, bool) or not isinstance(n_odd, int | np.integer) or n_odd < 1:
        raise ValueError(f"n_odd: expected a positive integer, got {n_odd!r}")
    k = 2 * np.arange(int(n_odd)) + 1
    sign = np.where(((k - 1) // 2) % 2 == 0, 1.0, -1.0)
    a = range_ / 2.0
    if period_samples is None:
        return Harmonics(k, sign * 8.0 * a / (np.pi ** 2 * k ** 2))
    n = period_samples
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 4 or n % 2:
        raise ValueError(f"period_samples: expected an even integer >= 4 (use periodic_spectrum "
                         f"for other periods), got {n!r}")
    k = k[k < n / 2]
    sign = sign[: k.size]
    x = np.pi * k / n
    amp = 8.0 * a * sign / (n ** 2 * np.sin(x) ** 2)
    if n % 4 == 2:
        amp = amp * np.cos(x)
    return Harmonics(k, amp)


def triangle_from_harmonics(range_: float, scan_hz: float, fs_hz: float, n_periods: float,
                            n_odd: int = 7) -> np.ndarray:
    """A triangle built from its first ``n_odd`` odd harmonics (C.-X. Li et al. (2015) [1]_
    Sec. IV-B: seven).

    The truncated series keeps the amplitudes of the true triangle, so its
    peak-to-peak is a little below ``range_`` (0.9711 ``range_`` for seven harmonics).

    Parameters
    ----------
    range_ : float
        Peak-to-peak amplitude of the true triangle.
    scan_hz, fs_hz : float
        Fundamental and sampling rate (Hz).
    n_periods : float
        Number of periods.
    n_odd : int, default 7
        Number of odd harmonics.

    References
    ----------
    .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
       stage using modified repetitive control", IEEE Transactions on Automation Science and
       Engineering, 2015.

    Examples
    --------
    >>> r = triangle_from_harmonics(2.0, 1000.0, 40e3, 1)   # apex on sample 10
    >>> round(float(r.max()), 4)
    0.9711
    """
    h = triangle_harmonics(range_, n_odd)
    n = n_samples(scan_hz, fs_hz, n_periods)
    t = np.arange(n) * (2.0 * np.pi * scan_hz / fs_hz)
    return np.sin(np.outer(t, h.orders)) @ h.amplitudes


def modified_triangle(range_: float, scan_hz: float, fs_hz: float, h: float = 0.9, *,
                      n_periods: float = 1) -> np.ndarray:
    """The modified triangle of Eielsen et al. [1]_ Sec. 5.2: linear ramps, parabolic turn-arounds.

    Of a regular triangle with amplitude ``alpha = range_/2`` the fraction
    ``h = lambda/alpha`` is kept linear (``|r| <= h alpha``); near each extremum
    the signal is replaced by the second-order spline that joins the two ramps
    with continuous slope.  The spline spans the time the triangle spends above
    ``h alpha``; its apex is ``alpha (1 + h) / 2``.  Fig. 17 of [1]_: ``alpha = 15 um``,
    ``h = 0.9`` gives a 27 um linear range and 14.25 um amplitude.

    Parameters
    ----------
    range_ : float
        Peak-to-peak ``2 alpha`` of the underlying regular triangle.  The
        result's peak-to-peak is ``(1 + h)/2 * range_``.
    scan_hz, fs_hz : float
    h : float, default 0.9
        Linear fraction, ``0 < h <= 1`` (``h = 1``: the plain triangle).
    n_periods : float, default 1

    References
    ----------
    .. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust repetitive
       control: application in nanopositioning".

    Examples
    --------
    >>> r = modified_triangle(30.0, 500.0, 50e3, 0.9)   # apex on a sample
    >>> round(float(r.max()), 6)
    14.25
    """
    range_ = _positive(range_, "range_")
    h = float(h)
    if not (0 < h <= 1):
        raise ValueError(f"h: expected a linear fraction 0 < h <= 1, got {h}")
    a = range_ / 2.0
    p = _phase(scan_hz, fs_hz, n_periods)
    tri = np.where(p < 0.25, 4 * a * p, np.where(p < 0.75, 2 * a - 4 * a * p, 4 * a * p - 4 * a))
    delta = (1.0 - h) / 4.0  # half-width of each spline, in periods
    slope = 4.0 * a  # ramp slope, per period
    out = tri.copy()
    if delta > 0:
        for apex, sgn in ((0.25, 1.0), (0.75, -1.0)):
            t = p - (apex - delta)
            inside = (t >= 0) & (t <= 2 * delta)
            tt = t[inside]
            out[inside] = sgn * (h * a + slope * tt - slope / (2 * delta) * tt ** 2)
    return out


def band_limited_noise(n: int, fs_hz: float, *, cutoff_hz: float = 800.0, rms: float = 1.0,
                       low_hz: float = 0.0, rng=None) -> np.ndarray:
    """Gaussian noise with a flat spectrum on ``[low_hz, cutoff_hz]`` and a given rms.

    C.-X. Li et al. (2015) [1]_ Sec. IV-C: the ambient noise lies in 0-800 Hz.  The band is
    cut by zeroing FFT bins (an ideal band-pass), then the result is scaled to ``rms``.

    Parameters
    ----------
    n : int
        Number of samples.
    fs_hz : float
    cutoff_hz : float, default 800
    rms : float, default 1
    low_hz : float, default 0
    rng : numpy.random.Generator or int, optional
        Generator or seed (default: seed 0, so results are reproducible).

    References
    ----------
    .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
       stage using modified repetitive control", IEEE Transactions on Automation Science and
       Engineering, 2015.

    Examples
    --------
    >>> x = band_limited_noise(5000, 50e3, rng=1)
    >>> round(float(np.sqrt(np.mean(x ** 2))), 12)
    1.0
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
        raise ValueError(f"n: expected an integer >= 2, got {n!r}")
    fs_hz = _positive(fs_hz, "fs_hz")
    cutoff_hz = _positive(cutoff_hz, "cutoff_hz")
    if not (0 <= low_hz < cutoff_hz):
        raise ValueError(f"low_hz: expected 0 <= low_hz < cutoff_hz = {cutoff_hz}, got {low_hz}")
    if rms < 0:
        raise ValueError(f"rms: expected rms >= 0, got {rms}")
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(
        0 if rng is None else rng)
    spec = np.fft.rfft(gen.standard_normal(int(n)))
    f = np.fft.rfftfreq(int(n), 1.0 / fs_hz)
    spec[(f > cutoff_hz) | (f < low_hz)] = 0.0
    x = np.fft.irfft(spec, int(n))
    s = np.sqrt(np.mean(x ** 2))
    if s == 0:
        raise ValueError(f"cutoff_hz: the band [{low_hz}, {cutoff_hz}] Hz holds no FFT bin for "
                         f"n = {n} samples at {fs_hz:g} Hz")
    return x * (rms / s)


def impulses(n: int, at, amplitude=1.0) -> np.ndarray:
    """A length-``n`` signal with impulses at the sample indices ``at``.

    Parameters
    ----------
    n : int
        Length (samples).
    at : array_like of int
        Sample indices in ``[0, n)`` (repeats add up).
    amplitude : float or array_like, default 1.0
        One amplitude, or one per index.

    Examples
    --------
    >>> impulses(5, [1, 3], 2.0).tolist()
    [0.0, 2.0, 0.0, 2.0, 0.0]
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ValueError(f"n: expected a positive integer, got {n!r}")
    idx = np.atleast_1d(np.asarray(at))
    if idx.size and (not np.issubdtype(idx.dtype, np.integer) or idx.min() < 0 or idx.max() >= n):
        raise ValueError(f"at: expected integer sample indices in [0, {n}), got {idx.tolist()}")
    x = np.zeros(int(n))
    np.add.at(x, idx, np.broadcast_to(np.asarray(amplitude, dtype=float), idx.shape))
    return x


def schedule(n: int, knots, values) -> np.ndarray:
    """Piecewise-linear per-sample gain schedule through ``(knots[i], values[i])``.

    Held constant before the first and after the last knot.  C.-X. Li et al. (2015) [1]_
    Sec. III-C: ``beta = 0`` for 2.5 cycles, ramped to 0.9 by cycle 4.5, then constant.

    Parameters
    ----------
    n : int
        Length (samples).
    knots : array_like
        Sample positions, non-decreasing.
    values : array_like
        The gain at each knot.

    References
    ----------
    .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
       stage using modified repetitive control", IEEE Transactions on Automation Science and
       Engineering, 2015.

    Examples
    --------
    >>> schedule(6, [1, 3], [0.0, 0.9]).tolist()
    [0.0, 0.0, 0.45, 0.9, 0.9, 0.9]
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ValueError(f"n: expected a positive integer, got {n!r}")
    knots = np.asarray(knots, dtype=float)
    values = np.asarray(values, dtype=float)
    if knots.ndim != 1 or knots.shape != values.shape or knots.size == 0:
        raise ValueError(f"knots, values: expected two 1-D arrays of equal length, got shapes "
                         f"{knots.shape} and {values.shape}")
    if np.any(np.diff(knots) < 0):
        raise ValueError("knots: expected non-decreasing sample positions")
    return np.interp(np.arange(int(n), dtype=float), knots, values)
