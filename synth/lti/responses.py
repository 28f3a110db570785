"""Frequency responses on a grid: delays, FIR taps and zero-phase (symmetric) FIR filters.

Long delays never appear as polynomials (python-control issue #344: ``z^-N`` transfer
functions with large ``N`` hang or lose accuracy).  On a grid a delay of ``N`` samples is
the factor ``exp(-1j * omega * N)``, see :func:`delay_response`; in time it is a ring buffer
(:mod:`synth.harness`).
"""

from __future__ import annotations

import numpy as np


def delay_response(omega, n) -> np.ndarray:
    """Frequency response of a delay of ``n`` samples, ``exp(-1j*omega*n)``.

    ``n`` may be fractional (the ideal fractional delay of Li et al. [1]_ eq. 1).

    Parameters
    ----------
    omega : array_like
        Frequencies (rad/sample).
    n : float
        Delay (samples).

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
       stages for high-speed scanning using low-pass FIR variable fractional delay filter",
       IEEE/ASME Transactions on Mechatronics.

    Examples
    --------
    >>> import numpy as np
    >>> np.round(delay_response(np.array([0.0, np.pi]), 3), 12)
    array([ 1.+0.j, -1.-0.j])
    """
    return np.exp(-1j * np.asarray(omega, dtype=float) * n)


def fir_response(taps, omega, *, first_index: int = 0) -> np.ndarray:
    """Frequency response of FIR taps, ``H(w) = sum_k taps[..., k] e^{-j w (k + first_index)}``.

    The one FIR response of the toolkit: a causal filter (``first_index = 0``), a
    non-causal one whose first tap multiplies ``z^-first_index`` (the ``F(z)`` of Li et al.
    [1]_ with ``n = n1 ..``), a symmetric zero-phase filter (:func:`zero_phase_taps`,
    ``first_index = -M``), or a MIMO FIR (taps ``[out][in][k]``).  Computed as one
    matrix product of the ``(len(omega), n_taps)`` exponential matrix with the taps.

    Parameters
    ----------
    taps : array_like
        Real or complex taps of any shape; the last axis is the tap index ``k``.
    omega : array_like
        Frequencies in rad/sample (a scalar counts as one frequency).
    first_index : int, default 0
        Power of ``z^-1`` that multiplies ``taps[..., 0]``.

    Returns
    -------
    ndarray (complex)
        Shape ``(len(omega), *taps.shape[:-1])``.

    Raises
    ------
    ValueError
        Empty or non-finite taps, ``omega`` not 1-D and finite, non-integer ``first_index``.

    Notes
    -----
    A symmetric FIR ``taps[k] = taps[2M - k]`` with ``first_index = -M`` has the real
    response ``h_M + 2 sum_{k>=1} h_{M+k} cos(k w)``; the imaginary part of the result is
    rounding only (~1e-16 times the taps' sum of moduli).

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
       stages for high-speed scanning using low-pass FIR variable fractional delay filter",
       IEEE/ASME Transactions on Mechatronics.

    Examples
    --------
    A two-tap average, causal:

    >>> import numpy as np
    >>> np.round(fir_response([0.5, 0.5], [0.0, np.pi / 2, np.pi]), 12) + 0.0  # no -0
    array([1. +0.j , 0.5-0.5j, 0. +0.j ])

    With ``first_index=-1`` the same taps are ``(z + 1)/2``, ``e^{jw}`` times the causal
    response:

    >>> np.round(fir_response([0.5, 0.5], [np.pi / 2], first_index=-1), 12)
    array([0.5+0.5j])

    MIMO taps ``[out][in][k]``:

    >>> fir_response(np.ones((2, 3, 4)), np.linspace(0, np.pi, 5)).shape
    (5, 2, 3)
    """
    t = np.asarray(taps)
    if not np.issubdtype(t.dtype, np.number) or t.dtype == np.bool_:
        raise ValueError(f"taps: expected numeric taps, got dtype {t.dtype}")
    if t.ndim == 0 or t.shape[-1] == 0:
        raise ValueError(f"taps: expected at least one tap along the last axis, got shape "
                         f"{t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError("taps: expected finite values")
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    if w.ndim != 1 or not np.all(np.isfinite(w)):
        raise ValueError(f"omega: expected a finite 1-D grid (rad/sample), got shape {w.shape}")
    if isinstance(first_index, bool) or not isinstance(first_index, int | np.integer):
        raise ValueError(f"first_index: expected an integer, got {first_index!r}")
    n = t.shape[-1]
    k = np.arange(n, dtype=float) + float(first_index)
    e = np.exp(-1j * np.outer(w, k))
    return (e @ t.reshape(-1, n).T).reshape((w.size, *t.shape[:-1]))


def zero_phase_taps(half_taps) -> np.ndarray:
    """Full symmetric taps ``[h_M, .., h_1, h_0, h_1, .., h_M]`` from ``[h_0, .., h_M]``.

    The half representation is the zero-phase filter
    ``q(e^{jw}) = h_0 + 2 sum_{k=1}^{M} h_k cos(k w)`` (C.-X. Li et al. (2015) [1]_ eq. 10), i.e.
    ``fir_response(zero_phase_taps(h), omega, first_index=-M)`` with
    ``M = len(h) - 1``; that response is real (:func:`fir_response`, Notes).  The
    causal version ``z^-M q`` is the same taps with ``first_index = 0``.

    Parameters
    ----------
    half_taps : array_like
        ``[h_0, h_1, .., h_M]`` along the last axis (leading axes are kept).

    Returns
    -------
    ndarray
        ``2M + 1`` taps along the last axis.

    References
    ----------
    .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
       stage using modified repetitive control", IEEE Transactions on Automation Science and
       Engineering, 2015.

    Examples
    --------
    The low-pass ``(z^-1 + 2 + z)/4`` ([1]_ Sec. III-C), unity DC gain and a zero at
    Nyquist:

    >>> import numpy as np
    >>> h = zero_phase_taps([0.5, 0.25])
    >>> h.tolist()
    [0.25, 0.5, 0.25]
    >>> np.round(fir_response(h, [0.0, np.pi], first_index=-1).real, 12).tolist()
    [1.0, 0.0]
    """
    h = np.asarray(half_taps, dtype=float)
    if h.ndim == 0 or h.shape[-1] == 0:
        raise ValueError(f"half_taps: expected at least one tap [h_0, ...] along the last axis, "
                         f"got shape {h.shape}")
    return np.concatenate([h[..., :0:-1], h], axis=-1)

