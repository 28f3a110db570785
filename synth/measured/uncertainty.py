"""Uncertainty discs around measured frequency-response points.

At each measured frequency the plant is known up to a disc: ``G = G_hat + r Delta`` with
``|Delta| <= 1`` (``G_hat`` the measured value, ``r >= 0`` its radius, see
:class:`~synth.measured.response.MeasuredResponse`).  Two facts let a certificate work on
discs instead of points:

1. **Affine maps** (:func:`worst_affine`): for complex ``a``, ``b``,
   ``max_{|Delta|<=1} |a + b (G_hat + r Delta)| = |a + b G_hat| + |b| r``, attained at
   ``Delta = e^{j(arg(a + b G_hat) - arg b)}`` (triangle inequality, with equality when
   ``b r Delta`` points along ``a + b G_hat``).  Every small-gain condition of the form
   ``|a(w) + b(w) G(w)| < 1`` on data therefore reads ``|a + b G_hat| + |b| r < 1``.
2. **Moebius maps** (:func:`mobius_disc`): ``f(G) = (alpha G + beta)/(gamma G + delta)``
   (``alpha delta != beta gamma``) maps the closed disc ``|G - c| <= r`` onto a closed disc
   **when the pole** ``-delta/gamma`` **lies outside it** (``|c + delta/gamma| > r``).  With
   ``w = gamma G + delta`` (a disc of centre ``w0 = gamma c + delta``, radius
   ``rho = |gamma| r``, ``|w0| > rho``), ``1/w`` covers the disc of centre
   ``conj(w0)/(|w0|^2 - rho^2)`` and radius ``rho/(|w0|^2 - rho^2)``; ``f = alpha/gamma +
   k/w`` with ``k = (beta gamma - alpha delta)/gamma`` scales it by ``|k|``.  When the pole
   is inside the disc the image is the *outside* of a circle (unbounded; on the circle, a
   half-plane): no finite bound exists and :func:`mobius_disc` raises (or flags with
   ``nan``/``inf``).  For a loop ``L = G C`` the sensitivity ``S = 1/(1 + G C)`` and the
   complementary sensitivity ``T = G C/(1 + G C)`` are such maps with the pole at
   ``G = -1/C``: the disc must exclude the critical point (:func:`loop_discs`).

:func:`coherence_radius` turns a magnitude-squared coherence into the radius convention
of the problem files (Bendat and Piersol, *Random Data*, 4th ed., Table 9.6).
"""

from __future__ import annotations

import numpy as np

__all__ = ["coherence_radius", "loop_discs", "mobius_disc", "worst_affine"]


def worst_affine(a, b, center, radius) -> np.ndarray:
    """``max |a + b G|`` over the disc ``|G - center| <= radius``: ``|a + b center| + |b| radius``.

    Parameters
    ----------
    a, b : array_like of complex
        Broadcast against ``center``.
    center : array_like of complex
    radius : array_like of float, ``>= 0``

    Returns
    -------
    ndarray of float

    Examples
    --------
    Hand computation: ``a = 1``, ``b = 2j``, ``G_hat = 0.5``, ``r = 0.1``:
    ``|1 + 1j| + 2 * 0.1 = sqrt(2) + 0.2``.

    >>> bool(worst_affine(1.0, 2j, 0.5, 0.1) == np.sqrt(2) + 0.2)
    True
    """
    a, b, c = (np.asarray(x, dtype=complex) for x in (a, b, center))
    r = np.asarray(radius, dtype=float)
    if np.any(r < 0):
        raise ValueError("radius: expected values >= 0")
    return np.abs(a + b * c) + np.abs(b) * r


def mobius_disc(center, radius, alpha, beta, gamma, delta, *, strict: bool = True):
    """The image ``(centre, radius)`` of the disc ``|G - center| <= radius`` under a Moebius map.

    ``f(G) = (alpha G + beta) / (gamma G + delta)``; valid where the pole ``-delta/gamma``
    lies strictly outside the disc (see the module docstring).

    Parameters
    ----------
    center, radius : array_like
        The disc (complex centre, radius ``>= 0``).
    alpha, beta, gamma, delta : array_like of complex
        The map, ``alpha delta - beta gamma != 0``; broadcast against ``center``.
    strict : bool
        Raise ``ValueError`` where the disc reaches the pole (default); with
        ``strict=False`` return ``nan`` centres and ``inf`` radii there.

    Returns
    -------
    centre : ndarray of complex
    radius : ndarray of float

    Examples
    --------
    ``1/G`` of the disc centred at 2 of radius 1 (the segment [1, 3] maps to [1/3, 1]):

    >>> c, r = mobius_disc(2.0, 1.0, 0, 1, 1, 0)
    >>> complex(c), float(r)
    ((0.6666666666666666+0j), 0.3333333333333333)
    >>> mobius_disc(0.5, 1.0, 0, 1, 1, 0)
    Traceback (most recent call last):
    ...
    ValueError: the disc contains the pole of the map (pole distance - radius = -0.5 at \
index 0): its image is not a bounded disc
    """
    c = np.asarray(center, dtype=complex)
    r = np.asarray(radius, dtype=float)
    al, be, ga, de = (np.asarray(x, dtype=complex) for x in (alpha, beta, gamma, delta))
    c, r, al, be, ga, de = np.broadcast_arrays(c, r, al, be, ga, de)
    if np.any(r < 0):
        raise ValueError("radius: expected values >= 0")
    det = al * de - be * ga
    if np.any(det == 0):
        raise ValueError("alpha delta - beta gamma = 0: a constant map, not a Moebius map")
    affine = ga == 0
    safe_ga = np.where(affine, 1.0, ga)
    w0 = ga * c + de                       # the disc of w = gamma G + delta
    rho = np.abs(ga) * r
    margin = np.abs(w0) - rho              # = |gamma| (|c + delta/gamma| - r)
    bad = ~affine & ~(margin > 0)
    if strict and bad.any():
        i = int(np.flatnonzero(bad.ravel())[0])
        m = (margin / np.abs(safe_ga)).ravel()[i]
        raise ValueError(f"the disc contains the pole of the map (pole distance - radius = "
                         f"{m:.3g} at index {i}): its image is not a bounded disc")
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.abs(w0) ** 2 - rho**2
        inv_c = np.conj(w0) / q
        inv_r = rho / q
        k = -det / safe_ga
        centre = np.where(affine, (al * c + be) / np.where(affine, de, 1.0),
                          al / safe_ga + k * inv_c)
        rad = np.where(affine, np.abs(al / np.where(affine, de, 1.0)) * r, np.abs(k) * inv_r)
    centre = np.where(bad, np.nan + 0j, centre)
    rad = np.where(bad, np.inf, rad)
    return centre, rad


def loop_discs(center, radius, controller):
    """Discs of ``S = 1/(1 + G C)`` and ``T = G C/(1 + G C)`` for ``G`` in the plant's disc.

    Parameters
    ----------
    center, radius : array_like
        The plant's disc at each frequency.
    controller : array_like of complex
        ``C`` on the same grid.

    Returns
    -------
    (s_centre, s_radius), (t_centre, t_radius)

    Raises
    ------
    ValueError
        Where the plant's disc contains ``-1/C`` (``|1 + C center| <= |C| radius``): some
        plant in the disc puts the loop through the critical point.

    Examples
    --------
    ``G = 1 +- 0.5``, ``C = 1``: ``1 + G`` ranges over the disc ``2 +- 0.5``, so ``|T|``
    ranges over [1/3, 3/5] on the real axis and ``|T|`` is at most 0.6:

    >>> (sc, sr), (tc, tr) = loop_discs(1.0, 0.5, 1.0)
    >>> round(float(abs(tc) + tr), 12), round(float(abs(sc) + sr), 12)
    (0.6, 0.666666666667)
    """
    C = np.asarray(controller, dtype=complex)
    s = mobius_disc(center, radius, 0.0, 1.0, C, 1.0)
    t = mobius_disc(center, radius, C, 0.0, C, 1.0)
    return s, t


def coherence_radius(H, coherence, averages: int) -> np.ndarray:
    """Radius ``|H| sqrt((1 - gamma^2) / (2 gamma^2 N))`` from a coherence ``gamma^2``.

    Bendat and Piersol's normalised random error of an H1 estimate's magnitude from ``N``
    averages (the standard deviation of ``|H_hat|`` over ``|H|``; the phase error in
    radians has the same standard deviation), times ``|H|``: the one-standard-deviation
    radius of the problem files' convention.

    Parameters
    ----------
    H : array_like of complex, shape (n,)
    coherence : array_like, shape (n,)
        Magnitude-squared coherence, ``0 < gamma^2 <= 1``.
    averages : int
        ``N >= 1``, the number of averaged (independent) segments.

    Examples
    --------
    ``|H| = 2``, ``gamma^2 = 0.5``, ``N = 8``: ``2 sqrt(0.5 / 8) = 0.5``.

    >>> coherence_radius([2.0], [0.5], 8)
    array([0.5])
    """
    g2 = np.asarray(coherence, dtype=float)
    if np.any(~(g2 > 0) | (g2 > 1)):
        raise ValueError("coherence: expected values in (0, 1]")
    if averages < 1:
        raise ValueError(f"averages: expected N >= 1, got {averages}")
    return np.abs(np.asarray(H)) * np.sqrt((1.0 - g2) / (2.0 * g2 * averages))
