"""The exact periodic steady state of a sampled periodic reference.

A reference of fundamental ``f`` sampled at ``fs`` is periodic in samples only over
``p`` samples, ``fs/f = p/q`` in lowest terms (:func:`sample_period`; Li et al. [1]_ at
1100 Hz: ``N = 45.45 = 500/11``, ``q = 11`` scan periods in ``p = 500`` samples).  Over
that period the steady-state error of a stable LTI loop is exactly

.. math::  e = \\mathrm{irfft}\\big(\\mathrm{rfft}(r)\\, S(e^{j 2\\pi k/p})\\big),
           \\quad k = 0 .. \\lfloor p/2 \\rfloor ,

which includes every alias of the sampled reference (no harmonic series, no folding, no
truncation): :func:`periodic_steady_state`.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
   stages for high-speed scanning using low-pass FIR variable fractional delay filter", IEEE/ASME
   Transactions on Mechatronics.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from .metrics import predicted_steady_state_error

__all__ = ["MAX_PERIOD_SAMPLES", "SteadyState", "periodic_rms", "periodic_steady_state",
           "periodic_steady_states", "sample_period"]

#: Default guard of :func:`sample_period`: 2**22 = 4194304 samples (84 s at 50 kHz).
MAX_PERIOD_SAMPLES = 2 ** 22


def _exact(x, name: str) -> Fraction:
    if isinstance(x, Fraction | int | np.integer) and not isinstance(x, bool):
        fx = Fraction(int(x)) if isinstance(x, np.integer) else Fraction(x)
    elif isinstance(x, float | np.floating):
        if not np.isfinite(x):
            raise ValueError(f"{name}: expected a positive finite rate, got {x}")
        fx = Fraction(str(float(x)))  # the decimal as written: 1587.3 -> 15873/10
    else:
        raise ValueError(f"{name}: expected a number (int, float or Fraction), got "
                         f"{type(x).__name__}")
    if fx <= 0:
        raise ValueError(f"{name}: expected a positive rate, got {x}")
    return fx


def sample_period(fs_hz, scan_hz, *, max_samples: int = MAX_PERIOD_SAMPLES,
                  rtol: float = 1e-12) -> tuple[int, int]:
    """``(p, q)`` with ``fs/f = p/q`` in lowest terms: ``q`` scan periods in ``p`` samples.

    Each rate is read as written: a float through its shortest decimal representation
    (``Fraction(str(x))``, so ``1587.3`` is ``15873/10``), an ``int`` or a
    :class:`fractions.Fraction` as is.  ``p/q`` is then the fraction of smallest
    denominator within ``rtol`` of ``fs/f``: a float that stands for a ratio with a
    repeating decimal (``50e3/31.5 = 1587.3015873015873``) is not that ratio exactly, but
    within 1e-15 of it, so it gives ``p = 63``, ``q = 2``; a decimal such as ``1587.3``
    is matched exactly (``p = 500000``).  The reference sampled at the float rate and at
    ``p/q`` differ by less than ``rtol`` times the number of samples in phase.

    Parameters
    ----------
    fs_hz, scan_hz : float, int or Fraction
        Sampling rate and fundamental (``0 < scan_hz < fs_hz / 2``).
    max_samples : int, default ``MAX_PERIOD_SAMPLES`` (2**22)
        Largest ``p`` accepted: a guard against a period so long that one period of the
        reference does not fit in memory, never a silent truncation.
    rtol : float, default 1e-12
        Relative tolerance of ``p/q`` against ``fs/f`` (far above float rounding, far
        below anything a scan rate means).

    Returns
    -------
    p, q : int

    Raises
    ------
    ValueError
        Non-positive or non-finite rates, ``scan_hz >= fs_hz / 2``, ``p > max_samples``.

    Examples
    --------
    >>> sample_period(50e3, 1100.0)      # Li et al.: N = 45.45 = 500/11
    (500, 11)
    >>> sample_period(50e3, 1587.3)
    (500000, 15873)
    >>> from fractions import Fraction
    >>> sample_period(50e3, Fraction(100000, 63))   # N = 31.5 exactly
    (63, 2)
    >>> sample_period(50e3, 50e3 / 31.5)            # the float of the same rate
    (63, 2)
    """
    fs = _exact(fs_hz, "fs_hz")
    f = _exact(scan_hz, "scan_hz")
    if isinstance(max_samples, bool) or not isinstance(max_samples, int | np.integer) \
            or max_samples < 2:
        raise ValueError(f"max_samples: expected an integer >= 2, got {max_samples!r}")
    if 2 * f >= fs:
        raise ValueError(f"scan_hz: expected below the Nyquist rate {float(fs) / 2:g} Hz, "
                         f"got {float(f):g}")
    if not 0 <= rtol < 1e-6:
        raise ValueError(f"rtol: expected a number in [0, 1e-6), got {rtol!r}")
    exact = fs / f
    ratio, limit = exact, 1
    while limit <= exact.denominator:  # smallest denominator within rtol: q <= 10^k
        ratio = exact.limit_denominator(limit)
        if abs(ratio - exact) <= rtol * exact:
            break
        limit *= 10
    else:
        ratio = exact
    p, q = ratio.numerator, ratio.denominator
    if p > max_samples:
        raise ValueError(
            f"fs_hz, scan_hz: fs/f = {fs}/{f} = {p}/{q} repeats only every p = {p} samples, "
            f"more than max_samples = {max_samples}; raise max_samples, or give the rates "
            f"as the exact Fractions they stand for (e.g. Fraction(100000, 63) for 50e3/31.5)")
    return int(p), int(q)


def _one_period(reference, fs_hz, scan_hz, max_samples: int):
    """``(r, p, q)``: ``reference`` checked to be one whole sample period (finite)."""
    p, q = sample_period(fs_hz, scan_hz, max_samples=max_samples)
    r = np.asarray(reference, dtype=float)
    if r.shape != (p,):
        raise ValueError(f"reference: expected one sample period of p = {p} samples "
                         f"(fs/f = {p}/{q}), got shape {r.shape}")
    if not np.all(np.isfinite(r)):
        raise ValueError("reference: expected finite values")
    return r, p, q


@dataclass(frozen=True)
class SteadyState:
    """The exact periodic steady state of a tracking error (:func:`periodic_steady_state`).

    Attributes
    ----------
    e : ndarray
        The error over one sample period (``p`` samples, aligned with the reference).
    e_max, e_rms : float
        ``max |e|`` and ``sqrt(mean e^2)`` over the period, in the units of the reference.
    e_max_pct, e_rms_pct : float
        In percent of ``range_`` (Li et al. [1]_ eq. 27-28).
    range_ : float
    samples, periods : int
        ``p`` and ``q`` of :func:`sample_period`.

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
       stages for high-speed scanning using low-pass FIR variable fractional delay filter",
       IEEE/ASME Transactions on Mechatronics.
    """

    e: np.ndarray = field(repr=False)
    e_max: float
    e_rms: float
    e_max_pct: float
    e_rms_pct: float
    range_: float
    samples: int
    periods: int

    def to_dict(self) -> dict:
        return {"e_max": self.e_max, "e_rms": self.e_rms, "e_max_pct": self.e_max_pct,
                "e_rms_pct": self.e_rms_pct, "range": self.range_, "samples": self.samples,
                "periods": self.periods}


def periodic_steady_state(sensitivity: Callable | np.ndarray, reference, *, fs_hz, scan_hz,
                          range_: float | None = None,
                          max_samples: int = MAX_PERIOD_SAMPLES) -> SteadyState:
    """Exact steady-state error of a stable LTI loop tracking a periodic reference.

    ``e = irfft(rfft(r) S(2 pi k / p))`` over the whole sample period ``p`` of the
    reference (:func:`sample_period`): every alias of the sampled reference is included,
    for any rational ``fs/f`` (see the module docstring).

    Parameters
    ----------
    sensitivity : callable or array_like
        ``S(omega)`` (rad/sample; e.g. ``loop.sensitivity``), or its ``p//2 + 1`` values on
        ``omega_k = 2 pi k / p``.
    reference : array_like
        The reference over one sample period, ``p`` samples starting at a period boundary
        of the samples, e.g. ``triangle(range_, scan_hz, fs_hz, n_periods=q)``.
    fs_hz, scan_hz : float, int or Fraction
        As in :func:`sample_period` (they fix ``p``, which ``reference`` must match).
    range_ : float, optional
        Denominator of eq. 27-28; default ``max r - min r``.
    max_samples : int, optional
        Passed to :func:`sample_period`.

    Returns
    -------
    SteadyState
        ``e_rms`` is the rms over the ``q`` scan periods of one sample period (for a
        fractional ``fs/f`` a window of 10 scan periods, eq. 28, is not a whole number of
        samples and differs from it slightly).

    Raises
    ------
    ValueError
        ``reference`` not of ``p`` finite samples, ``sensitivity`` values of the wrong
        length, a non-positive range, and the errors of :func:`sample_period`.

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
       stages for high-speed scanning using low-pass FIR variable fractional delay filter",
       IEEE/ASME Transactions on Mechatronics.

    Examples
    --------
    The 1100 Hz triangle of 2.5 um of Li et al. [1]_ (``p = 500``, ``q = 11``) through
    ``S = 1/2``:

    >>> import numpy as np
    >>> from synth.harness.signals import triangle
    >>> p, q = sample_period(50e3, 1100.0)
    >>> r = triangle(2.5, 1100.0, 50e3, n_periods=q)
    >>> ss = periodic_steady_state(lambda w: 0.5 + 0 * w, r, fs_hz=50e3, scan_hz=1100.0)
    >>> ss.samples, ss.periods, round(ss.e_max_pct, 9)
    (500, 11, 25.0)
    """
    return periodic_steady_states(sensitivity, reference, fs_hz=fs_hz, scan_hz=scan_hz,
                                  range_=range_, max_samples=max_samples)[0]


def periodic_steady_states(sensitivities, reference, *, fs_hz, scan_hz,
                           range_: float | None = None,
                           max_samples: int = MAX_PERIOD_SAMPLES) -> list[SteadyState]:
    """:func:`periodic_steady_state` of several loops tracking the same reference.

    ``sensitivities`` is a callable ``S(omega)`` (one loop) or an array of shape
    ``(p//2 + 1,)`` or ``(m, p//2 + 1)`` (``m`` loops on the same DFT bins, e.g. the
    schemes of one scan rate): one FFT of the reference, one batched inverse FFT.

    Parameters
    ----------
    sensitivities : callable or array_like
        ``S(omega)`` (rad/sample), or its values on ``omega_k = 2 pi k / p``, one row per loop.
    reference : array_like
        The reference over one sample period (``p`` samples).
    fs_hz, scan_hz : float, int or Fraction
        Sampling rate and fundamental (Hz), as in :func:`sample_period`.
    range_ : float, optional
        Denominator of the percentages; default ``max r - min r``.
    max_samples : int, optional
        Passed to :func:`sample_period`.

    Examples
    --------
    >>> from synth.harness.signals import triangle
    >>> r = triangle(2.5, 1100.0, 50e3, n_periods=11)
    >>> s = np.array([0.5, 0.25])[:, None] * np.ones(251)
    >>> [round(x.e_max_pct, 9) for x in periodic_steady_states(s, r, fs_hz=50e3,
    ...                                                          scan_hz=1100.0)]
    [25.0, 12.5]
    """
    r, p, q = _one_period(reference, fs_hz, scan_hz, max_samples)
    e = np.atleast_2d(predicted_steady_state_error(sensitivities, r))
    rng = float(np.max(r) - np.min(r)) if range_ is None else float(range_)
    if not (np.isfinite(rng) and rng > 0):
        raise ValueError(f"range_: expected a positive reference range, got {rng}")
    out = []
    for row in e:
        e_max = float(np.max(np.abs(row)))
        e_rms = float(np.sqrt(np.mean(row ** 2)))
        out.append(SteadyState(row, e_max, e_rms, 100.0 * e_max / rng, 100.0 * e_rms / rng,
                               rng, p, q))
    return out


def periodic_rms(sensitivities, reference, *, fs_hz, scan_hz, range_: float | None = None,
                 max_samples: int = MAX_PERIOD_SAMPLES) -> tuple[np.ndarray, np.ndarray]:
    """``e_rms`` and ``e_rms_pct`` of :func:`periodic_steady_states` without the error signal.

    By Parseval over the sample period, ``mean e^2 = sum_k |R_k S_k|^2 / p^2`` (every bin
    ``k = 0 .. p-1``, the one-sided bins counted twice but DC and Nyquist): exact like the
    time-domain error, one FFT of the reference and no inverse FFT, for sweeps that need the
    rms only.

    Parameters
    ----------
    sensitivities : callable or array_like
        ``S(omega)`` (rad/sample), or its values on ``omega_k = 2 pi k / p``, one row per loop.
    reference : array_like
        The reference over one sample period (``p`` samples).
    fs_hz, scan_hz : float, int or Fraction
        Sampling rate and fundamental (Hz), as in :func:`sample_period`.
    range_ : float, optional
        Denominator of the percentages; default ``max r - min r``.
    max_samples : int, optional
        Passed to :func:`sample_period`.

    Returns
    -------
    e_rms, e_rms_pct : ndarray
        One value per row of ``sensitivities`` (shape ``(m,)``; ``(1,)`` for one loop).

    Examples
    --------
    >>> from synth.harness.signals import triangle
    >>> r = triangle(2.5, 1100.0, 50e3, n_periods=11)
    >>> s = np.array([0.5, 0.25])[:, None] * np.exp(1j * np.arange(251))
    >>> a = periodic_rms(s, r, fs_hz=50e3, scan_hz=1100.0)[1]
    >>> b = [x.e_rms_pct for x in periodic_steady_states(s, r, fs_hz=50e3, scan_hz=1100.0)]
    >>> bool(np.allclose(a, b, rtol=1e-12))
    True
    """
    r, p, q = _one_period(reference, fs_hz, scan_hz, max_samples)
    s = np.atleast_2d(np.asarray(sensitivities))
    if s.shape[-1] != p // 2 + 1 or s.ndim != 2:
        raise ValueError(f"sensitivities: expected {p // 2 + 1} values (k = 0..p//2) per "
                         f"row, got {s.shape}")
    w = np.full(p // 2 + 1, 2.0)
    w[0] = 1.0
    if p % 2 == 0:
        w[-1] = 1.0  # the Nyquist bin is its own conjugate
    power = w * np.abs(np.fft.rfft(r)) ** 2
    e_rms = np.sqrt((np.abs(s) ** 2 @ power) / p ** 2)
    rng = float(np.max(r) - np.min(r)) if range_ is None else float(range_)
    if not (np.isfinite(rng) and rng > 0):
        raise ValueError(f"range_: expected a positive reference range, got {rng}")
    return e_rms, 100.0 * e_rms / rng
