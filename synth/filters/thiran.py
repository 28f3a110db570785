"""The Thiran all-pass fractional delay and the split of a delay it serves.

A delay of ``D + d`` samples is run as an integer ``z^-D`` (a ring buffer) in series with
an all-pass of order ``N`` whose group delay at DC is the fractional remainder ``d``:
Thiran's maximally flat design, as given by Laakso et al. [1]_.
:func:`delay_split` chooses ``d`` in ``[N - 1/2, N + 1/2)``, where the filter is stable and
its group delay nearly flat.

References
----------
.. [1] T. I. Laakso, V. Valimaki, M. Karjalainen, U. K. Laine, "Splitting the unit delay:
   tools for fractional delay filter design", IEEE Signal Processing Magazine 13(1),
   30-60, 1996.
"""

from __future__ import annotations

from math import comb

import numpy as np

__all__ = ["delay_split", "thiran", "thiran_zpk"]


def thiran(d: float, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Thiran all-pass fractional delay of ``d`` samples, order ``N`` (Laakso et al. [1]_).

    ``H(z) = z^-N A(z^-1)/A(z)``, ``a_k = (-1)^k C(N,k) prod_n (d-N+n)/(d-N+k+n)``;
    maximally flat group delay ``d`` at DC, stable for ``d > N - 1``; at ``d = N`` the pure
    delay ``z^-N``.

    Parameters
    ----------
    d : float
        The delay in samples, ``d > order - 1``.
    order : int
        ``N >= 1``.

    Returns
    -------
    (b, a) : ndarray
        Coefficients in powers of ``z^-1``; ``b`` is ``a`` reversed.

    Raises
    ------
    ValueError
        ``order < 1`` or ``d <= order - 1``.

    Examples
    --------
    >>> b, a = thiran(1.5, 1)
    >>> np.round(a, 6).tolist(), np.round(b, 6).tolist()
    ([1.0, -0.2], [-0.2, 1.0])
    >>> bool(np.array_equal(thiran(2.0, 2)[0], [0.0, 0.0, 1.0]))   # d = N: z^-2
    True
    """
    n = int(order)
    if n < 1:
        raise ValueError(f"order: expected >= 1, got {order}")
    if not d > n - 1:
        raise ValueError(f"d: a Thiran filter of order {n} needs d > {n - 1}, got {d}")
    # a_0 = 1: its product is of x/x, exactly 1 in floating point except at d = N, where
    # it is 0/0 (the other a_k are 0 there: the pure delay z^-N)
    a = np.array([1.0] + [(-1) ** k * comb(n, k) * np.prod([(d - n + i) / (d - n + k + i)
                                                            for i in range(n + 1)])
                          for k in range(1, n + 1)])
    return a[::-1].copy(), a


def thiran_zpk(d: float, order: int) -> tuple[np.ndarray, np.ndarray, float]:
    """:func:`thiran` in factors.

    ``b(z^-1)/a(z^-1) = gain prod(1 - z_i z^-1)/prod(1 - p_i z^-1)`` (the causal form of
    :meth:`~synth.harness.stages.Stage.from_factors`); the zeros are the poles' reciprocals.

    Parameters
    ----------
    d : float
        The delay in samples, ``d > order - 1``.
    order : int
        ``N >= 1``.

    Returns
    -------
    (zeros, poles, gain)
        Complex zeros and poles and the real gain ``b[0]/a[0]``.

    Examples
    --------
    >>> z, p, k = thiran_zpk(1.5, 1)
    >>> np.round(p.real, 6).tolist(), np.round(z.real, 6).tolist(), round(k, 6)
    ([0.2], [5.0], -0.2)
    """
    b, a = thiran(d, order)
    return np.roots(b).astype(complex), np.roots(a).astype(complex), float(b[0] / a[0])


def delay_split(total_samples: float, order: int) -> tuple[int, float]:
    """Split ``total = D + d`` with integer ``D`` and Thiran delay ``d`` in ``[N - 1/2, N + 1/2)``.

    Parameters
    ----------
    total_samples : float
        The whole delay in samples.
    order : int
        The order ``N`` of the Thiran all-pass that runs ``d``.

    Returns
    -------
    (D, d) : (int, float)
        ``D + d = total_samples`` (to rounding), ``N - 1/2 <= d < N + 1/2``.

    Examples
    --------
    >>> delay_split(3969.2291, 2)
    (3967, 2.2291...)
    """
    n = int(order)
    big = int(np.floor(total_samples - (n - 0.5)))
    return big, float(total_samples - big)
