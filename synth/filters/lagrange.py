"""Lagrange fractional-delay FIR filters ``L(z, d) = sum_k A_k(d) z^-k``.

The taps of order ``M`` interpolate a delay of ``d`` samples exactly on polynomials of degree
``<= M``: ``A_k(d) = prod_{i != k} (d - i)/(k - i)``, ``k = 0..M`` (Li et al. [1]_ eq. 24-25,
the filter of their LIFRC scheme).  Each ``A_k`` is a polynomial of degree ``M`` in ``d``, so
the filter is also a Farrow structure ``sum_n sum_p G[n, p] d^p z^-n``
(:func:`lagrange_g`), the form of :mod:`synth.filters.farrow`.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
"""

from __future__ import annotations

import numpy as np

__all__ = ["lagrange_taps", "lagrange_g"]


def lagrange_taps(d, order: int = 3) -> np.ndarray:
    """``A_k = prod_{i != k} (d - i)/(k - i)``, ``k = 0..M``: ``L(z, d) = sum A_k z^-k`` (eq. 25).

    Parameters
    ----------
    d : float or array_like
        The delay in samples (best inside ``[(M - 1)/2, (M + 1)/2]``, e.g. ``[1, 2]`` for
        ``M = 3``).
    order : int
        ``M``, the order of the interpolation (``M + 1`` taps).

    Returns
    -------
    ndarray
        ``d`` a number gives shape ``(M + 1,)``; an array of delays gives one row of taps per
        delay, shape ``d.shape + (M + 1,)`` (the same arithmetic, element by element).

    Examples
    --------
    >>> (lagrange_taps(1.0) + 0.0).tolist()   # an integer delay is exact
    [0.0, 1.0, 0.0, 0.0]
    >>> float(lagrange_taps(1.5).sum())   # unity DC gain
    1.0
    >>> bool(np.array_equal(lagrange_taps(np.array([1.0, 1.5]))[1], lagrange_taps(1.5)))
    True
    """
    d = np.asarray(d, dtype=float)
    a = np.ones(d.shape + (order + 1,))
    for k in range(order + 1):
        for i in range(order + 1):
            if i != k:
                a[..., k] *= (d - i) / (k - i)
    return a


def lagrange_g(q_taps, order: int) -> np.ndarray:
    """``G`` of ``L(z, d) q(z) = sum_n sum_k G[n, k] d^k z^-n`` (``n`` from ``q``'s first index):
    the Lagrange filter cascaded with ``q`` as a polynomial in ``d`` (eq. 24-25), the form of
    ``F(z, d)`` (:func:`synth.filters.farrow.vfd_taps`).

    Parameters
    ----------
    q_taps : array_like
        A filter in cascade (``[1.0]`` for the Lagrange filter alone).
    order : int
        ``M`` of :func:`lagrange_taps`.

    Returns
    -------
    ndarray
        Shape ``(len(q_taps) + M, M + 1)``: rows the taps, columns the powers ``d^0..d^M``.

    Examples
    --------
    >>> q = np.array([0.25, 0.5, 0.25])
    >>> G = lagrange_g(q, 3)
    >>> bool(np.allclose(G @ 1.3 ** np.arange(4), np.convolve(lagrange_taps(1.3, 3), q)))
    True
    """
    q = np.asarray(q_taps, dtype=float)
    a = np.zeros((order + 1, order + 1))   # a[k, p]: coefficient of d^p in A_k(d)
    for k in range(order + 1):
        roots = [i for i in range(order + 1) if i != k]
        scale = np.prod([k - i for i in roots]) if roots else 1.0
        a[k] = np.poly(roots)[::-1] / scale if roots else 1.0
    return np.stack([np.convolve(a[:, p], q) for p in range(order + 1)], axis=1)
