"""Steady-state tracking metrics and their frequency-domain prediction.

Li et al. [1]_ eq. (27)-(28) (also C.-X. Li et al. (2015) [2]_ Table I) define, over the
last ten periods ``(0, 10 T_r]`` of the steady state,

.. math::

    e_m = \\frac{\\max |y_d - y_a|}{\\max y_d - \\min y_d} \\times 100\\%, \\qquad
    e_{rms} = \\frac{\\sqrt{\\tfrac{1}{10 T_r} \\sum (y_d - y_a)^2}}{\\max y_d - \\min y_d}
              \\times 100\\% ,

where the rms is the root of the *mean* square over the window (the typesetting of
[1]_ puts the square root around ``1/(10 T_r)`` only).

For a periodic reference ``r = sum_k |R_k| cos(w_k t + phi_k)`` the steady-state
error of a stable LTI loop is ``e = sum_k |S(e^{j w_k})| |R_k| cos(...)``, so

.. math::  e_{rms} = \\sqrt{\\sum_k |S(e^{j w_k})|^2 |R_k|^2 / 2}

(docs/design-notes.md, the triangle's steady state: a time simulation and this prediction
must agree).

The exact periodic steady state of a sampled periodic reference is in
:mod:`synth.harness.steady_state`.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
   stages for high-speed scanning using low-pass FIR variable fractional delay filter", IEEE/ASME
   Transactions on Mechatronics.
.. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning stage
   using modified repetitive control", IEEE Transactions on Automation Science and Engineering,
   2015.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = [
    "TrackingErrors",
    "periodic_spectrum",
    "predicted_steady_state_error",
    "predicted_steady_state_rms",
    "steady_state_window",
    "tracking_errors",
]


def steady_state_window(n_total: int, period_samples: float, n_periods: float = 10) -> slice:
    """The last ``n_periods`` periods of a record of ``n_total`` samples.

    ``period_samples`` may be fractional (Li et al. [1]_: ``N = fs/f_d = 45.45``); the
    window holds ``round(n_periods * period_samples)`` samples.

    Parameters
    ----------
    n_total : int
        Length of the record (samples).
    period_samples : float
        Samples per period, ``fs / f_d``.
    n_periods : float, default 10
        Periods in the window.

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
       stages for high-speed scanning using low-pass FIR variable fractional delay filter",
       IEEE/ASME Transactions on Mechatronics.

    Examples
    --------
    >>> steady_state_window(1000, 45.45, 10)
    slice(546, 1000, None)
    """
    if not (np.isfinite(period_samples) and period_samples > 0):
        raise ValueError(f"period_samples: expected a positive number, got {period_samples}")
    if not (np.isfinite(n_periods) and n_periods > 0):
        raise ValueError(f"n_periods: expected a positive number, got {n_periods}")
    m = int(round(n_periods * period_samples))
    if m > n_total:
        raise ValueError(
            f"n_periods: the window of {n_periods:g} periods ({m} samples) is longer than the "
            f"record ({n_total} samples)"
        )
    return slice(n_total - m, n_total)


@dataclass(frozen=True)
class TrackingErrors:
    """Steady-state errors (Li et al. [1]_ eq. 27-28), absolute and in % of the range.

    Attributes
    ----------
    e_max, e_rms : float
        Absolute, in the units of the reference.
    e_max_pct, e_rms_pct : float
        In percent of ``range_``.
    range_ : float
        ``max r - min r`` over the window (or the value given).
    window : slice

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
       stages for high-speed scanning using low-pass FIR variable fractional delay filter",
       IEEE/ASME Transactions on Mechatronics.
    """

    e_max: float
    e_rms: float
    e_max_pct: float
    e_rms_pct: float
    range_: float
    window: slice

    def to_dict(self) -> dict:
        return {"e_max": self.e_max, "e_rms": self.e_rms, "e_max_pct": self.e_max_pct,
                "e_rms_pct": self.e_rms_pct, "range": self.range_,
                "window": [self.window.start, self.window.stop]}


def tracking_errors(e, r, *, period_samples: float, n_periods: float = 10,
                    range_: float | None = None) -> TrackingErrors:
    """``e_max`` and ``e_rms`` over the last ``n_periods`` periods (Li et al. [1]_ eq. 27-28).

    Parameters
    ----------
    e : array_like
        Tracking error ``y_d - y_a`` (e.g. ``SimResult.e``).
    r : array_like
        Reference ``y_d``, same length (gives the range unless ``range_`` is given).
    period_samples : float
        ``fs / f_d`` (may be fractional).
    n_periods : float, default 10
    range_ : float, optional
        Denominator of eq. 27-28; default ``max r - min r`` over the window.

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
       stages for high-speed scanning using low-pass FIR variable fractional delay filter",
       IEEE/ASME Transactions on Mechatronics.

    Examples
    --------
    >>> import numpy as np
    >>> r = np.tile([0.0, 1.0, 2.0, 1.0], 20)
    >>> m = tracking_errors(0.01 * np.ones(80), r, period_samples=4)
    >>> round(m.e_max_pct, 9), round(m.e_rms_pct, 9)
    (0.5, 0.5)
    """
    e = np.asarray(e, dtype=float)
    r = np.asarray(r, dtype=float)
    if e.ndim != 1 or r.ndim != 1 or e.shape != r.shape:
        raise ValueError(f"e, r: expected 1-D arrays of equal length, got shapes {e.shape} and "
                         f"{r.shape}")
    w = steady_state_window(e.size, period_samples, n_periods)
    ew = e[w]
    rng = float(np.max(r[w]) - np.min(r[w])) if range_ is None else float(range_)
    if not (np.isfinite(rng) and rng > 0):
        raise ValueError(f"range_: expected a positive reference range, got {rng}")
    e_max = float(np.max(np.abs(ew)))
    e_rms = float(np.sqrt(np.mean(ew ** 2)))
    return TrackingErrors(e_max, e_rms, 100.0 * e_max / rng, 100.0 * e_rms / rng, rng, w)


def periodic_spectrum(r_period) -> tuple[np.ndarray, np.ndarray]:
    """One-sided harmonic content of exactly one period of a sampled periodic signal.

    Returns ``(omega, coefficients)`` with ``omega_k = 2 pi k / N`` (rad/sample,
    ``k = 0 .. N//2``) and complex ``c_k`` such that
    ``r(n) = Re sum_k c_k e^{j omega_k n}`` exactly.  ``|c_k|`` are the
    ``|R_k|`` of :func:`predicted_steady_state_rms`.

    Parameters
    ----------
    r_period : array_like
        Exactly one period, ``N >= 2`` samples.

    Examples
    --------
    >>> import numpy as np
    >>> w, c = periodic_spectrum(np.cos(2 * np.pi * np.arange(8) / 8))
    >>> np.round(np.abs(c), 12).tolist()
    [0.0, 1.0, 0.0, 0.0, 0.0]
    """
    x = np.asarray(r_period, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise ValueError(f"r_period: expected one period of >= 2 samples, got shape {x.shape}")
    n = x.size
    c = np.fft.rfft(x) / n
    c[1:] *= 2.0
    if n % 2 == 0:
        c[-1] /= 2.0  # the Nyquist bin is its own conjugate
    return 2.0 * np.pi * np.arange(c.size) / n, c


def _weights(omega) -> np.ndarray:
    """1/2 for a sinusoid, 1 at DC and Nyquist (where the harmonic is a constant / (-1)^n)."""
    w = np.full(omega.shape, 0.5)
    w[np.isclose(omega, 0.0, atol=1e-12) | np.isclose(omega, np.pi, atol=1e-12)] = 1.0
    return w


def predicted_steady_state_rms(sensitivity: Callable | np.ndarray, amplitudes, *,
                               omega=None) -> float:
    """``sqrt(sum_k |S(e^{j w_k})|^2 |R_k|^2 / 2)``: steady-state rms error of a periodic input.

    Parameters
    ----------
    sensitivity : callable or array_like
        ``S(omega)`` (e.g. ``loop.sensitivity``), or its values at the harmonics.
    amplitudes : array_like
        Harmonic amplitudes ``|R_k|`` (real or complex; the modulus is used),
        e.g. ``triangle_harmonics(...).magnitudes`` or ``periodic_spectrum(...)[1]``.
    omega : array_like, optional
        Harmonic frequencies (rad/sample); required when ``sensitivity`` is a
        callable, and used to give DC / Nyquist terms their weight 1.

    Returns
    -------
    float
        In the units of the reference (divide by the range for eq. 28's %).

    Examples
    --------
    >>> round(predicted_steady_state_rms([0.1, 0.5], [1.0, 0.2]), 12)  # sqrt((0.01+0.01)/2)
    0.1
    """
    amp = np.abs(np.atleast_1d(np.asarray(amplitudes)))
    if callable(sensitivity):
        if omega is None:
            raise ValueError("omega: expected the harmonic frequencies when sensitivity is a "
                             "callable")
        om = np.atleast_1d(np.asarray(omega, dtype=float))
        s = np.asarray(sensitivity(om))
    else:
        s = np.atleast_1d(np.asarray(sensitivity))
        om = None if omega is None else np.atleast_1d(np.asarray(omega, dtype=float))
    if s.shape != amp.shape:
        raise ValueError(f"sensitivity, amplitudes: expected equal lengths, got {s.shape} and "
                         f"{amp.shape}")
    if om is not None and om.shape != amp.shape:
        raise ValueError(f"omega, amplitudes: expected equal lengths, got {om.shape} and "
                         f"{amp.shape}")
    w = np.full(amp.shape, 0.5) if om is None else _weights(om)
    return float(np.sqrt(np.sum(w * np.abs(s) ** 2 * amp ** 2)))


def predicted_steady_state_error(sensitivity: Callable | np.ndarray, r_period) -> np.ndarray:
    """The steady-state error over one period, ``e = S r`` harmonic by harmonic.

    Exact for a stable discrete LTI loop and a reference with an integer
    period of ``N`` samples: gives ``e_max`` (with phases) as well as ``e_rms``
    without a time simulation.  For a fractional ``fs/f`` pass the reference over its
    whole sample period (:func:`~synth.harness.steady_state.sample_period`), or use
    :func:`~synth.harness.steady_state.periodic_steady_state`,
    which does so and computes the metrics.

    Parameters
    ----------
    sensitivity : callable or array_like
        ``S(omega)``, or its values at ``omega_k = 2 pi k / N``, ``k = 0..N//2``; a 2-D
        array ``(m, N//2 + 1)`` gives ``m`` errors at once (one FFT of the reference).
    r_period : array_like
        One period of the reference.

    Examples
    --------
    >>> import numpy as np
    >>> e = predicted_steady_state_error(lambda w: 0.5 * np.ones_like(w), np.ones(4))
    >>> e.tolist()
    [0.5, 0.5, 0.5, 0.5]
    """
    x = np.asarray(r_period, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise ValueError(f"r_period: expected one period of >= 2 samples, got shape {x.shape}")
    omega = 2.0 * np.pi * np.arange(x.size // 2 + 1) / x.size  # periodic_spectrum's bins
    s = np.asarray(sensitivity(omega)) if callable(sensitivity) else \
        np.atleast_1d(np.asarray(sensitivity))
    if s.shape[-1:] != omega.shape or s.ndim > 2:
        raise ValueError(f"sensitivity: expected {omega.size} values (k = 0..N//2), got "
                         f"{s.shape}")
    return np.fft.irfft(np.fft.rfft(x) * s, x.size)
