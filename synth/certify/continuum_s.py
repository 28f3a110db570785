"""Certificates over the continuum of the imaginary axis: ``sum_t prod_i |N_i/D_i|(j omega)``.

The s-domain companion of :mod:`synth.certify.continuum` (which works on the unit circle).
A continuous-time small-gain quantity such as ``|w_G T-bar|`` or ``|Q - T-bar R| + |T-bar
w_T R|`` (Eielsen et al. [1]_ eq. 21, 10, 14) is a sum of *terms*, each a product of moduli
of rational functions of ``s`` at ``s = j omega`` (a delay factor ``|e^{-s tau}| = 1`` drops
out).
:func:`imaginary_axis_check` proves such a check over every ``omega >= 0``:

* the band of the verification grid, cell by cell: on a cell ``[t_0, t_1]`` (centre ``c``,
  half-width ``r``) each polynomial is expanded in Taylor series at ``j c``,
  ``p(j c + u) = sum_k c_k u^k``, so that on the disc ``|u| <= r``
  ``|p| <= sum_k |c_k| r^k``, ``|p'| <= sum_k k |c_k| r^(k-1)`` and
  ``|p| >= |c_0| - sum_(k>=1) |c_k| r^k`` (:func:`poly_disc_bounds`; exact to first order
  in ``r``, so wide cells of a log grid at high frequency are not inflated by the size of
  ``omega^k``); ``|(N/D)'| <= |N'|/inf|D| + sup|N| |D'|/inf|D|^2``, the product rule over the
  factors and the sum over the terms bound the slope ``L`` of the checked function, and on
  the cell it stays below ``(f(t_0) + f(t_1))/2 + L r`` (:func:`cell_upper_bounds`);
* ``[0, omega_lo]`` below the grid, on a uniform grid, the same way;
* the tail ``[omega_hi, inf)`` through ``v = 1/s``: ``|N/D|(s) = |v|^(deg D - deg N)
  |N_rev(v)/D_rev(v)|`` with the reversed coefficients, a rational function of ``v`` on the
  segment ``v = -j u``, ``0 <= u <= 1/omega_hi`` (``u = 0`` is ``omega = inf``); a term that
  is not proper has no finite bound there and the check is not proven.

Cells whose bound is not tight enough (above the bound, or above the best value found plus
a tolerance) are split and bounded again (a branch and bound that only tightens), the best
value is refined by a bounded local search around the worst grid points and cells, and the
check reports the refined worst value, the grid maximum and the bound between points, as
:func:`synth.certify.continuum.continuum_check` does.  Polynomials are evaluated in the
scaled variable ``x = s/omega_ref`` (conditioning); floating-point rounding is not bounded
(as in :mod:`synth.certify.continuum`).

References
----------
.. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning".
"""

from __future__ import annotations

from math import factorial

import numpy as np
from scipy.optimize import minimize_scalar

from ..result import Check
from .splitting import refine_maximum, split_cells

__all__ = ["cell_upper_bounds", "imaginary_axis_check", "poly_disc_bounds", "terms_response"]

#: The grids of ``[0, omega_lo]`` and of ``1/omega`` on the tail (points).
LOW_POINTS, TAIL_POINTS = 65, 257
#: Cells are split until their bound is below the best value found plus this times the bound.
TOLERANCE = 1e-3
#: The branch and bound of each segment: levels, cells split a level, highest cells searched.
SPLIT_LEVELS, SPLIT_MAX_CELLS, SEARCH_CELLS = 6, 20000, 8
#: Brent's tolerance of the local search in a cell, in the cell's own coordinate [0, 1].
CELL_XATOL = 1e-12
#: Given grid values must agree with the terms to this (atol relative to ``max(1, max|v|)``).
VALUES_RTOL, VALUES_ATOL = 1e-8, 1e-12
#: Appended to the description: what the check covers.
COVERAGE = ("; over every omega >= 0: the verification grid, [0, f_lo] and the tail beyond "
            "f_hi (in 1/omega), the rise between points bounded from the coefficients")


def _trim(p) -> np.ndarray:
    p = np.atleast_1d(np.asarray(p, dtype=complex))
    nz = np.flatnonzero(p != 0)
    return p[nz[0]:] if nz.size else np.zeros(1, complex)


def poly_disc_bounds(p, centres, radius) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``sup |p|``, ``sup |p'|`` and ``inf |p|`` on the discs ``|s - centre| <= radius``.

    From the Taylor coefficients at the centre, ``c_k = p^(k)(centre)/k!``:
    ``sup |p| <= sum_k |c_k| r^k``, ``sup |p'| <= sum_(k>=1) k |c_k| r^(k-1)``,
    ``inf |p| >= |c_0| - sum_(k>=1) |c_k| r^k`` (may be negative: no lower bound).

    Parameters
    ----------
    p : array_like
        Coefficients, descending powers (complex allowed).
    centres : array_like of complex
    radius : array_like of float, same shape

    Examples
    --------
    ``p(s) = s^2 + 1`` on the disc of radius 0.5 around ``s = 2j``: ``|p| in [3 - 2.25,
    3 + 2.25]`` (``c = (-3, 4j, 1)``), ``|p'| <= 4 + 2 * 0.5``:

    >>> sup, dsup, inf = poly_disc_bounds([1.0, 0.0, 1.0], np.array([2j]), np.array([0.5]))
    >>> float(sup[0]), float(dsup[0]), float(inf[0])
    (5.25, 5.0, 0.75)
    """
    q = _trim(p)
    c = np.asarray(centres, dtype=complex)
    r = np.asarray(radius, dtype=float)
    n = q.size - 1
    ck = []
    for k in range(n + 1):
        ck.append(np.abs(np.polyval(q, c)) / factorial(k))
        q = np.polyder(q) if q.size > 1 else np.zeros(1, complex)
    sup = ck[0].copy()
    dsup = np.zeros_like(sup)
    rest = np.zeros_like(sup)
    for k in range(1, n + 1):
        rest = rest + ck[k] * r ** k
        dsup = dsup + k * ck[k] * r ** (k - 1)
    return sup + rest, dsup, ck[0] - rest


def terms_response(terms, s) -> np.ndarray:
    """``sum_t prod_(num, den) in t |num(s)/den(s)|`` at the points ``s`` (descending powers).

    Parameters
    ----------
    terms : sequence of sequence of (num, den)
        The terms, each a product of rational factors of ``s``.
    s : array_like of complex
        Points of the ``s`` plane (``j omega``, ``omega`` in rad/s).

    Examples
    --------
    >>> float(terms_response([[([1.0], [1.0, 1.0])], [([2.0], [1.0])]], np.array([0j]))[0])
    3.0
    """
    return _response([[(_trim(n), _trim(d)) for n, d in term] for term in terms], s)


def _response(terms, s) -> np.ndarray:
    s = np.asarray(s, dtype=complex)
    out = np.zeros(s.shape)
    for term in terms:
        v = np.ones(s.shape)
        for num, den in term:
            with np.errstate(divide="ignore", invalid="ignore"):
                v = v * np.abs(np.polyval(num, s) / np.polyval(den, s))
        out = out + v
    return np.where(np.isnan(out), np.inf, out)


def _quotient(a: complex, b: complex) -> complex:
    """``a / b`` by numpy's formula for complex division (Smith's, with the reciprocal of the
    denominator; Python's own divides by it), so that it rounds as :func:`_response` does.
    ``ZeroDivisionError`` where numpy would give an inf or a nan."""
    ar, ai, br, bi = a.real, a.imag, b.real, b.imag
    if abs(br) >= abs(bi):
        rat = bi / br
        scl = 1.0 / (br + bi * rat)
        return complex((ar + ai * rat) * scl, (ai - ar * rat) * scl)
    rat = br / bi
    scl = 1.0 / (bi + br * rat)
    return complex((ar * rat + ai) * scl, (ai * rat - ar) * scl)


def _point_response(terms, direction: complex):
    """``x -> _response(terms, direction * [x])[0]`` for one real ``x``, bit for bit, without
    numpy's per-call cost on one-element arrays (the local searches call it thousands of
    times): Horner in Python complex arithmetic (numpy's ``polyval`` does the same
    operations), :func:`_quotient`, and numpy's complex modulus (on a numpy scalar: it
    rounds unlike ``hypot``).  A point where a quotient is not finite goes through
    :func:`_response`."""
    factors = [[([complex(c) for c in num], [complex(c) for c in den]) for num, den in term]
               for term in terms]
    cabs, c128 = np.abs, np.complex128

    def fun(x: float) -> float:
        s = direction * float(x)
        out = 0.0
        try:
            for term in factors:
                v = 1.0
                for num, den in term:
                    n = d = 0j
                    for c in num:
                        n = n * s + c
                    for c in den:
                        d = d * s + c
                    v = v * float(cabs(c128(_quotient(n, d))))
                out = out + v
        except (ZeroDivisionError, OverflowError):
            return float(_response(terms, np.array([direction * float(x)]))[0])
        return np.inf if out != out else out

    return fun


def cell_upper_bounds(terms, t0, t1, direction: complex = 1j):
    """Upper bounds of ``f(t) = terms_response(terms, direction * t)`` on the cells ``[t0, t1]``.

    ``f <= (f(t0) + f(t1))/2 + L (t1 - t0)/2`` with ``L`` a bound of ``|f'|`` on the cell
    (module docstring), and ``f <= sum_t prod sup|N|/inf|D|``; the smaller of the two.
    ``inf`` where a denominator may vanish on the cell.

    Parameters
    ----------
    terms : sequence of sequence of (num, den)
        The checked function, as in :func:`terms_response`.
    t0, t1 : array_like
        The cells' ends, ``t0 < t1``.
    direction : complex
        The line of the cells: ``s = direction * t`` (``1j``: the imaginary axis).

    Returns
    -------
    upper, f0, f1 : ndarray
        The bounds and ``f`` at both ends of every cell.
    """
    t0, t1 = np.asarray(t0, dtype=float), np.asarray(t1, dtype=float)
    c, r = direction * (t0 + t1) / 2, (t1 - t0) / 2
    slope, sup_total = np.zeros(t0.shape), np.zeros(t0.shape)
    bounds = {}   # a polynomial shared by several factors (P = L_d + L_n) is bounded once

    def disc(p):
        key = np.asarray(p).tobytes()
        if key not in bounds:
            bounds[key] = poly_disc_bounds(p, c, r)
        return bounds[key]

    for term in terms:
        sup, sl = np.ones(t0.shape), np.zeros(t0.shape)
        for num, den in term:
            sn, dn, _ = disc(num)
            sd, dd, inf_d = disc(den)
            ok = inf_d > 0
            inv = 1.0 / np.where(ok, inf_d, 1.0)
            a = np.where(ok, sn * inv, np.inf)
            s = np.where(ok, dn * inv + sn * dd * inv ** 2, np.inf)
            with np.errstate(invalid="ignore", over="ignore"):
                sl, sup = sl * a + sup * s, sup * a
        slope, sup_total = slope + sl, sup_total + sup
    # the cells' ends, each evaluated once (neighbouring cells share one)
    ends, at = np.unique(np.concatenate([t0, t1]), return_inverse=True)
    f = _response(terms, direction * ends)
    f0, f1 = f[at[:t0.size]].reshape(t0.shape), f[at[t0.size:]].reshape(t1.shape)
    with np.errstate(invalid="ignore", over="ignore"):
        upper = np.minimum((f0 + f1) / 2 + slope * r, sup_total)
    return np.where(np.isnan(upper), np.inf, upper), f0, f1


def _scaled(p, w_ref: float) -> np.ndarray:
    """Coefficients of ``p(w_ref x)`` in ``x`` (descending powers)."""
    q = _trim(p)
    return q * w_ref ** np.arange(q.size - 1, -1, -1)


def _tail_terms(terms):
    """The terms as rational functions of ``v = 1/x`` (``None`` for a term not proper)."""
    out = []
    for term in terms:
        m = sum(_trim(d).size - _trim(n).size for n, d in term)
        if m < 0:
            return None
        out.append([(_trim(n)[::-1], _trim(d)[::-1]) for n, d in term]
                   + [(np.r_[1.0, np.zeros(m)], np.ones(1))])
    return out


def _local_max(point, cells, grid, values):
    """``(t, f)`` of the best of: the bounded local search around the grid's worst points
    (:func:`synth.certify.splitting.refine_maximum`) and in each of the highest cells whose bound
    is above the best value found (no other cell can hold a larger one).  ``point`` is the
    checked function at one ``t`` (:func:`_point_response`)."""
    best_t, best_v = refine_maximum(lambda x: np.array([point(x[0])]), grid, values)
    for a, b, ub in cells:
        if ub <= best_v:
            break
        # in the cell's own coordinate (Brent's tolerance is relative to |x|)
        res = minimize_scalar(lambda x, a=a, b=b: -point(a + x * (b - a)),
                              bounds=(0.0, 1.0), method="bounded", options={"xatol": CELL_XATOL})
        if -res.fun > best_v:
            best_t, best_v = float(a + res.x * (b - a)), float(-res.fun)
    return best_t, best_v


def imaginary_axis_check(name: str, terms, *, bound: float, omega_rad_s, values=None,
                         description: str = "", omega_ref_rad_s: float | None = None,
                         low_points: int = LOW_POINTS, tail_points: int = TAIL_POINTS,
                         tolerance: float = TOLERANCE) -> Check:
    """A check of ``f(omega) = sum_t prod |N/D|(j omega) < bound`` for every ``omega >= 0``.

    Parameters
    ----------
    name : str
    terms : sequence of sequence of (num, den)
        The checked function (coefficients in descending powers of ``s``; a polynomial
        factor is ``(p, [1])``).
    bound : float
    omega_rad_s : array_like
        The verification grid (rad/s), increasing, positive: the grid of the sampled check.
    values : array_like, optional
        The sampled check's values on that grid (kept as ``grid_value``, so that it is the
        sampled check's value exactly); they must agree with ``terms`` (``VALUES_RTOL``).
    description : str
        The condition; the coverage is appended.
    omega_ref_rad_s : float, optional
        Scale of ``s`` for the polynomial arithmetic (default: the grid's geometric mean).
    low_points, tail_points : int
        Uniform grids of ``[0, omega_lo]`` and of ``1/omega`` in ``[0, 1/omega_hi]``.
    tolerance : float
        Cells are split until their bound is below ``bound`` and below the best value found
        plus ``tolerance * bound`` (or the subdivision depth is reached).

    Returns
    -------
    Check
        ``value`` the refined worst value over ``[0, inf)`` (``>= grid_value``, the grid
        maximum), ``bound_between_points`` (the largest cell bound minus ``grid_value``),
        ``proven`` (that bound is below ``bound``); ``grid_points`` the verification grid's.

    Raises
    ------
    ValueError
        ``values`` do not agree with ``terms`` (a developer error).

    Examples
    --------
    ``|1/(s^2 + 0.2 s + 1)|`` peaks at ``1/(0.2 sqrt(0.99)) = 5.025`` near ``omega = 1``:

    >>> w = np.geomspace(0.01, 100.0, 401)
    >>> c = imaginary_axis_check("peak", [[([1.0], [1.0, 0.2, 1.0])]], bound=6.0,
    ...                          omega_rad_s=w)
    >>> round(c.value, 6), c.proven, bool(c.value <= c.grid_value + c.bound_between_points)
    (5.025189, True, True)
    """
    w = np.asarray(omega_rad_s, dtype=float)
    w_ref = float(np.sqrt(w[0] * w[-1])) if omega_ref_rad_s is None else float(omega_ref_rad_s)
    xt = [[(_scaled(n, w_ref), _scaled(d, w_ref)) for n, d in term] for term in terms]
    t = w / w_ref
    v = _grid_values(name, xt, t, values)
    if not np.all(np.isfinite(v)):
        return Check(name=name, value=np.inf, bound=float(bound), worst_frequency_hz=None,
                     grid_points=int(w.size), description=description + COVERAGE,
                     grid_value=np.inf, bound_between_points=None, proven=False)
    grid_value = float(v.max())
    segments = _segments(xt, t, v, low_points, tail_points)
    tops, worst = _search_segments(segments, bound=bound, tolerance=tolerance,
                                   start=(grid_value, float(w[int(np.argmax(v))])),
                                   w_ref=w_ref)
    if len(segments) < 3:        # a term is not proper: no bound of the tail
        tops.append(np.inf)
    top = float(max(tops))
    value = max(worst[0], grid_value)
    return Check(name=name, value=value, bound=float(bound),
                 worst_frequency_hz=worst[1] / (2 * np.pi), grid_points=int(w.size),
                 description=description + COVERAGE, grid_value=grid_value,
                 bound_between_points=top - grid_value,
                 proven=bool(np.isfinite(top) and top < bound))


def _grid_values(name, xt, t, values) -> np.ndarray:
    """The checked function on the verification grid: ``values`` when given (checked against
    ``terms``), else computed from the (scaled) terms ``xt`` at ``x = j t``."""
    band = _response(xt, 1j * t)
    v = band if values is None else np.asarray(values, dtype=float)
    if values is not None and np.all(np.isfinite(v)) and not np.allclose(
            band, v, rtol=VALUES_RTOL, atol=VALUES_ATOL * max(1.0, float(np.max(np.abs(v))))):
        raise ValueError(f"{name}: terms do not reproduce the checked function on the grid")
    return v


def _segments(xt, t, v, low_points, tail_points):
    """The pieces of ``[0, inf)`` as ``(terms, grid, direction, grid values)``: the band
    (``x = j t``), ``[0, t_lo]`` and, when every term is proper, the tail (``v = -j u`` with
    the reversed terms, ``u`` in ``[0, 1/t_hi]``)."""
    tl = np.linspace(0.0, t[0], int(low_points))
    tail = _tail_terms(xt)
    tu = np.linspace(0.0, 1.0 / t[-1], int(tail_points))
    segments = [(xt, t, 1j, v), (xt, tl, 1j, _response(xt, 1j * tl))]
    if tail is not None:
        segments.append((tail, tu, -1j, _response(tail, -1j * tu)))
    return segments


def _search_segments(segments, *, bound, tolerance, start, w_ref):
    """The branch and bound of every segment and the local search of the worst value.

    Returns
    -------
    tops : list of float
        The largest cell bound of each segment.
    worst : (float, float)
        The largest value found and its frequency (rad/s), from ``start`` (the grid's).
    """
    best = {"v": start[0]}

    def target(found):
        best["v"] = max(best["v"], found)
        return min(bound, best["v"] + tolerance * bound)

    tops, worst = [], start
    for k, (tm, grid, direction, vals) in enumerate(segments):
        seen = [-np.inf]         # the largest value at a cell end of this segment

        def cell_bounds(p, tm=tm, direction=direction, seen=seen):
            upper, f0, f1 = cell_upper_bounds(tm, p[:, :-1].ravel(), p[:, 1:].ravel(),
                                              direction)
            seen[0] = max(seen[0], float(np.max(f0)), float(np.max(f1)))
            return upper

        top, cells = split_cells(cell_bounds, grid, threshold=lambda seen=seen: target(seen[0]),
                                 levels=SPLIT_LEVELS, max_cells=SPLIT_MAX_CELLS,
                                 top_cells=SEARCH_CELLS)
        tops.append(top)

        if k and top <= worst[0]:        # nothing out there above what was found
            continue
        tb, vb = _local_max(_point_response(tm, direction), cells, grid, vals)
        if vb > worst[0]:
            om = tb * w_ref if k < 2 else (w_ref / tb if tb > 0 else np.inf)
            worst = (vb, float(om))
    return tops, worst
