"""Certificates over the continuum: a grid maximum refined, and a bound between grid points.

A check evaluated on a grid says nothing between its points.  Here the grid maximum is
refined by a bounded local search around the worst grid points, and the rise of the checked
function between neighbouring points is bounded from the coefficients of its rational
factors (:func:`rational_slope_bounds`, :func:`product_rise_bound`), so that a check passes
only when the worst case over the whole band is below its bound: :func:`continuum_check`
in frequency (from rational ``factors``, or from any bound of the function on an interval,
``upper_of``, with interval splitting), :func:`fd_continuum_check` over frequency and the
fractional delay ``d`` of ``F(z, d)`` (seed 000 eq. 2-5).  The checks keep the grid value
(``Check.grid_value``), the bound between points and ``proven``; the refinement of the
grid maximum is :func:`synth.certify.splitting.refine_maximum`.
"""

from __future__ import annotations

import numpy as np

from ..result import Check
from .splitting import REFINE_PEAKS, grid_bounds, refine_maximum, split_cells

__all__ = ["continuum_check", "fd_continuum_check", "fd_response", "fd_rise_bounds",
           "product_rise_bound", "rational_slope_bounds"]

#: Floor of a denominator's lower bound in a quotient used only where that bound is > 0 (it
#: keeps the masked-out entries finite).
TINY = 1e-300
#: ``factors`` must reproduce the checked function on the grid to this (a developer check).
FACTORS_RTOL, FACTORS_ATOL = 1e-8, 1e-12
#: :func:`continuum_check` with ``upper_of``: default levels, cells split a level (the highest).
UPPER_OF_LEVELS, UPPER_OF_MAX_CELLS = 5, 4000
#: :func:`fd_continuum_check`'s cells of ``(omega, d)``: levels, parts an axis, cells a level.
FD_LEVELS, FD_SPLIT, FD_MAX_CELLS = 4, 8, 5000
#: L-BFGS-B tolerances of the local search in ``(omega, d)`` (scaled to the unit box).
FD_FTOL, FD_GTOL, FD_MAXITER = 1e-15, 1e-12, 200


def _interval_sup(vals: np.ndarray, slope: float, h: np.ndarray) -> np.ndarray:
    """Upper bound of ``|p|`` on each grid interval from its end values and a slope bound."""
    return np.maximum(vals[:-1], vals[1:]) + slope * h / 2


def _abs_coeff_sum(c) -> float:
    return float(np.sum(np.abs(np.asarray(c, dtype=complex))))


def rational_slope_bounds(num, den, omega, shift: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Per-interval bounds of ``|H|`` and ``|d|H|/d omega|`` for ``H = num(z)/den(z)`` on the
    unit circle ``z = e^{j omega}`` (coefficients in descending powers of ``z``).

    On ``[omega_i, omega_{i+1}]`` (length ``h``) a polynomial ``p`` has
    ``|d p(e^{jw})/dw| = |p'(e^{jw})| <= sum_k k |p_k|``, so ``|p| <= max(|p(w_i)|, |p(w_{i+1})|)
    + h/2 sum_k k |p_k|`` and ``|p| >= min(...) - h/2 sum_k k |p_k|``; the same holds for
    ``p'`` with the coefficients of ``p''``.  Then
    ``|H'| <= (sup|N'| sup|D| + sup|N| sup|D'|) / inf|D|^2`` (infinite when ``inf|D| <= 0``).

    With ``shift = k`` the numerator is the Laurent polynomial ``z^k num(z)`` (a
    zero-phase or delayed FIR): its derivatives in ``omega`` have the coefficients
    ``e_i num_i`` and ``e_i^2 num_i`` with the exponents ``e_i`` of ``z^k num``, so a
    centred filter's slope bound counts the taps' distance from ``n = -k``, not from 0.

    Returns
    -------
    sup_abs, sup_slope : ndarray, shape (n - 1,)
        Bounds of ``|H|`` and of its slope on each interval.
    """
    w = np.asarray(omega, dtype=float)
    z = np.exp(1j * w)
    h = np.diff(w)
    n, d = np.atleast_1d(np.asarray(num, complex)), np.atleast_1d(np.asarray(den, complex))
    dd = np.polyder(d) if d.size > 1 else np.zeros(1)
    ddd = np.polyder(dd) if dd.size > 1 else np.zeros(1)
    if shift:  # |d/dw z^k N| = |sum e_i n_i z^(e_i)|, |d2/dw2| <= sum e_i^2 |n_i|
        ex = np.arange(n.size - 1, -1, -1) + int(shift)
        dn, ddn_sum = ex * n, _abs_coeff_sum(ex * ex * n)
    else:
        dn = np.polyder(n) if n.size > 1 else np.zeros(1)
        ddn_sum = _abs_coeff_sum(np.polyder(dn) if dn.size > 1 else np.zeros(1))
    sup = {}
    for key, p, slope_sum in (("n", n, _abs_coeff_sum(dn)), ("d", d, _abs_coeff_sum(dd)),
                              ("dn", dn, ddn_sum), ("dd", dd, _abs_coeff_sum(ddd))):
        sup[key] = _interval_sup(np.abs(np.polyval(p, z)), slope_sum, h)
    ad = np.abs(np.polyval(d, z))
    inf_d = np.minimum(ad[:-1], ad[1:]) - _abs_coeff_sum(dd) * h / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.where(inf_d > 0, (sup["dn"] * sup["d"] + sup["n"] * sup["dd"])
                         / np.maximum(inf_d, TINY) ** 2, np.inf)
        absb = np.where(inf_d > 0, sup["n"] / np.maximum(inf_d, TINY), np.inf)
    return absb, slope


def product_rise_bound(factors, omega) -> np.ndarray:
    """Per-interval bound of how far ``prod_i |N_i/D_i|(e^{j omega})`` can rise above the larger
    of its two end values: ``h/2`` times the slope bound of the product
    (``|(fg)'| <= |f'| sup|g| + sup|f| |g'|``, from :func:`rational_slope_bounds`).

    Examples
    --------
    The FIR ``z - 0.5`` (``|p'| <= 1``) on a grid of step 0.1 rises at most ``0.1 / 2``:

    >>> import numpy as np
    >>> r = product_rise_bound([([1.0, -0.5], [1.0])], np.linspace(0, 1, 11))
    >>> bool(np.allclose(r, 0.1 / 2))
    True
    """
    w = np.asarray(omega, dtype=float)
    _, slope = _product_bounds(factors, w)
    return slope * np.diff(w) / 2


def _factors_rise(name, factors, w, v, grid_value, bound) -> tuple[float, bool]:
    """``(bound_between_points, proven)`` of :func:`continuum_check` with ``factors``."""
    if not np.allclose(_factor_values(factors, w), v, rtol=FACTORS_RTOL, atol=FACTORS_ATOL):
        raise ValueError(f"{name}: factors do not reproduce the checked function on the "
                         "grid")
    upper = np.maximum(v[:-1], v[1:]) + product_rise_bound(factors, w)
    return (float(np.max(upper) - grid_value),
            bool(np.all(np.isfinite(upper)) and np.max(upper) < bound))


def continuum_check(name: str, fun, *, bound: float, omega, fs_hz: float | None,
                    factors=None, upper_of=None, levels: int = UPPER_OF_LEVELS,
                    description: str = "", hz=None) -> Check:
    """A check on the unit circle proven over the whole band: grid maximum, local refinement,
    between-points bound.

    Parameters
    ----------
    name : str
    fun : callable
        ``fun(omega) -> values`` (vectorised, real, ``>= 0``), the quantity that must stay below
        ``bound`` (e.g. :func:`synth.harness.small_gain` of a loop).
    bound : float
    omega : array_like
        The verification grid in rad/sample (a discrete check), increasing.
    fs_hz : float or None
        Sampling rate for the reported frequency (``None``: ``hz`` converts).
    factors : sequence of (num, den), optional
        ``fun = prod |num_i(z)/den_i(z)|`` at ``z = e^{j omega}`` (descending powers of z;
        an FIR is ``(taps, [1])``).  With them the check states ``bound_between_points``
        (:func:`product_rise_bound`: the most ``fun`` can exceed the larger of two neighbouring
        grid values) and is ``proven``: it passes only when ``grid maximum + that bound`` --
        an upper bound of ``fun`` over the continuum -- is below ``bound``.
    upper_of : callable, optional
        Instead of ``factors``, for a function that is not a product of moduli of rational
        factors: ``upper_of(grid)`` returns an upper bound of ``fun`` on each interval of an
        increasing grid (e.g. :meth:`~synth.certify.enclosure.Enclosure.sup` of
        :func:`synth.certify.slope_bounds.small_gain_enclosure`).  Intervals whose bound
        reaches ``bound`` are split and bounded again
        (:func:`synth.certify.splitting.split_cells` of
        :func:`~synth.certify.splitting.grid_bounds`, at most ``UPPER_OF_MAX_CELLS`` a level,
        the rest keeping their bound).  With neither, the check is refined but sampled only
        (``proven = None``).
    levels : int
        The splitting levels with ``upper_of``.
    description : str
    hz : callable, optional
        ``omega -> Hz`` when ``fs_hz`` is None.

    Returns
    -------
    Check
        ``value``: the refined worst value (``>=`` the grid maximum ``grid_value``,
        :func:`synth.certify.splitting.refine_maximum`); ``worst_frequency_hz`` where it
        occurs; ``bound_between_points`` the largest interval bound minus ``grid_value``;
        ``proven`` whether that bound is below ``bound``.

    Raises
    ------
    ValueError
        ``factors`` do not reproduce ``fun`` on the grid, or both ``factors`` and
        ``upper_of`` are given (developer errors).

    Examples
    --------
    ``|1 - 0.5 e^{-j omega}| = |z - 0.5| / |z|`` peaks at 1.5 at ``omega = pi``:

    >>> import numpy as np
    >>> f = lambda w: np.abs(1 - 0.5 * np.exp(-1j * np.asarray(w)))
    >>> c = continuum_check("x", f, bound=1.6, omega=np.linspace(0, np.pi, 65),
    ...                     fs_hz=2 * np.pi, factors=[([1.0, -0.5], [1.0, 0.0])])
    >>> round(c.value, 9), c.proven, bool(c.grid_value + c.bound_between_points < 1.6)
    (1.5, True, True)
    """
    if factors is not None and upper_of is not None:
        raise ValueError(f"{name}: expected factors or upper_of, not both")
    w = np.asarray(omega, dtype=float)
    v = np.asarray(fun(w), dtype=float)
    to_hz = hz if hz is not None else (lambda x: x * fs_hz / (2 * np.pi))
    if not np.all(np.isfinite(v)):
        return Check(name=name, value=np.inf, bound=float(bound), worst_frequency_hz=None,
                     grid_points=int(v.size), description=description, grid_value=np.inf,
                     bound_between_points=None,
                     proven=False if factors or upper_of is not None else None)
    grid_value = float(v.max())
    w_best, value = refine_maximum(fun, w, v)
    rise, proven = None, None
    if factors is not None:
        rise, proven = _factors_rise(name, factors, w, v, grid_value, bound)
    elif upper_of is not None:
        top, _ = split_cells(grid_bounds(upper_of), w, threshold=bound, levels=levels,
                             max_cells=UPPER_OF_MAX_CELLS)
        rise, proven = top - grid_value, bool(np.isfinite(top) and top < bound)
    return Check(name=name, value=value, bound=float(bound),
                 worst_frequency_hz=float(to_hz(w_best)), grid_points=int(v.size),
                 description=description, grid_value=grid_value,
                 bound_between_points=rise, proven=proven)


# -- F(z, d): a variable fractional-delay filter, over omega and d ---------------------------

def _product_bounds(factors, w) -> tuple[np.ndarray, np.ndarray]:
    """Per-interval ``sup`` and slope bounds of ``prod_i |N_i/D_i|`` (ones/zeros without
    factors), from :func:`rational_slope_bounds` and the product rule; ``factors`` may
    instead be an object with ``values(omega)`` and ``bounds(omega) -> (sup, slope)``."""
    if hasattr(factors, "bounds"):
        return factors.bounds(w)
    sup_abs, slope = np.ones(w.size - 1), np.zeros(w.size - 1)
    for num, den in factors or ():
        a, s = rational_slope_bounds(num, den, w)
        with np.errstate(invalid="ignore", over="ignore"):
            slope, sup_abs = slope * a + sup_abs * s, sup_abs * a
    return sup_abs, np.where(np.isnan(slope), np.inf, slope)


def _factor_values(factors, w) -> np.ndarray:
    if hasattr(factors, "values"):
        return np.asarray(factors.values(np.asarray(w, dtype=float)), dtype=float)
    z = np.exp(1j * np.asarray(w, dtype=float))
    out = np.ones(z.shape)
    for num, den in factors or ():
        out = out * np.abs(np.polyval(np.asarray(num, complex), z)
                           / np.polyval(np.asarray(den, complex), z))
    return out


def fd_response(G, first_index: int, omega, d) -> np.ndarray:
    """``F(e^{j omega}, d) = sum_n sum_k G[n, k] d^k e^{-j omega n}``, ``n = first_index ..``,
    shape ``(len(omega), len(d))`` (Li et al. eq. 4; the same as
    :func:`synth.filters.farrow.vfd_response`)."""
    G = np.asarray(G, dtype=float)
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    d = np.atleast_1d(np.asarray(d, dtype=float))
    n = np.arange(first_index, first_index + G.shape[0])
    return np.exp(-1j * np.outer(omega, n)) @ G @ (d[None, :] ** np.arange(G.shape[1])[:, None])


def _taylor_bounds(G, dv):
    """``sup |f_n^{(i)}|``, ``i = 0, 1, 2``, of the taps ``f_n(d) = sum_k G[n, k] d^k`` on each
    interval of ``dv``, from their Taylor coefficients at the interval's midpoint:
    ``f_n(d_c + t) = sum_k c_k t^k``, ``|t| <= r = h/2``, so ``|f_n^{(i)}| <= sum_k
    k!/(k-i)! |c_k| r^(k-i)``.  Returns three arrays of shape ``(n_taps, len(dv) - 1)``."""
    from math import comb

    kk = G.shape[1]
    dc = (dv[:-1] + dv[1:]) / 2
    r = np.diff(dv) / 2
    t = np.zeros((dc.size, kk, kk))
    for j in range(kk):
        for k in range(j, kk):
            t[:, j, k] = comb(k, j) * dc ** (k - j)
    c = np.abs(np.einsum("nk,cjk->ncj", G, t))                  # (n_taps, cells, K + 1)
    out = []
    for i in range(3):
        fac = np.array([np.prod(np.arange(k - i + 1, k + 1)) if k >= i else 0.0
                        for k in range(kk)], dtype=float)
        pw = np.array([r ** (k - i) if k >= i else np.zeros_like(r) for k in range(kk)]).T
        out.append(np.einsum("ncj,cj->nc", c, fac[None, :] * pw))
    return out


def fd_rise_bounds(G, first_index: int, omega, d, factors=None):
    """Upper bound of ``rho = |F(e^{j omega}, d)| g(omega)``, ``g = prod |N_i/D_i|(e^{j omega})``,
    on every grid cell ``[omega_i, omega_{i+1}] x [d_j, d_{j+1}]``.

    From the nearest corner a point of the cell is at most ``h_w/2`` away in ``omega`` and
    ``h_d/2`` in ``d``, so ``rho <= max(corners) + S_w h_w/2 + S_d h_d/2`` with ``S_w, S_d``
    bounds of ``|d rho/d omega|`` and ``|d rho/d d|`` on the cell:

    * ``F_w = dF/d omega`` (of ``z^c F``, which has the same modulus; ``c`` the tap-weighted
      median index) and ``F_d = dF/dd`` are evaluated exactly at the corners, and bounded on
      the cell by the largest corner value plus their own rises, from the taps:
      ``|d F_w/d omega| <= sum |n - c|^2 |f_n|``, ``|d F_w/dd|, |d F_d/d omega| <= sum |n - c|
      |f_n'|``, ``|d F_d/dd| <= sum |f_n''|`` with the Taylor bounds of the taps
      ``f_n(d) = sum_k G[n, k] d^k`` on the cell (:func:`_taylor_bounds`; exact in ``d``
      to first order, so large cancelling coefficients of ``G`` do not inflate them);
    * ``sup |F|`` on the cell: the largest corner value plus ``h_w/2 sup|F_w| + h_d/2
      sup|F_d|``;
    * ``g``: :func:`rational_slope_bounds` and the product rule;
    * ``S_w = sup|F_w| sup g + sup|F| sup|g'|``, ``S_d = sup g sup|F_d|``.

    Returns
    -------
    upper : ndarray, shape (len(omega) - 1, len(d) - 1)
        The bound of ``rho`` on each cell (``inf`` where a denominator may vanish).
    values : ndarray, shape (len(omega), len(d))
        ``rho`` on the grid.
    """
    G = np.asarray(G, dtype=float)
    w = np.asarray(omega, dtype=float)
    dv = np.asarray(d, dtype=float)
    n = np.arange(first_index, first_index + G.shape[0], dtype=float)
    weight = np.abs(G).sum(axis=1)
    cum = np.cumsum(weight)
    c = float(n[min(int(np.searchsorted(cum, cum[-1] / 2)), n.size - 1)])
    nc = n - c
    gd = G[:, 1:] * np.arange(1, G.shape[1])[None, :]             # d/dd of the taps
    gd = np.concatenate([gd, np.zeros((G.shape[0], 1))], axis=1)
    fabs = np.abs(fd_response(G, first_index, w, dv))
    fw = np.abs(fd_response(nc[:, None] * G, first_index, w, dv))
    fdd = np.abs(fd_response(gd, first_index, w, dv))
    gval = _factor_values(factors, w)
    values = fabs * gval[:, None]
    hw, hd = np.diff(w)[:, None], np.diff(dv)[None, :]
    a0, a1, a2 = _taylor_bounds(G, dv)

    def corners(x):
        return np.maximum(np.maximum(x[:-1, :-1], x[1:, :-1]), np.maximum(x[:-1, 1:], x[1:, 1:]))

    an = np.abs(nc)
    sup_fw = corners(fw) + hw / 2 * (an ** 2 @ a0)[None, :] + hd / 2 * (an @ a1)[None, :]
    sup_fd = corners(fdd) + hw / 2 * (an @ a1)[None, :] + hd / 2 * a2.sum(axis=0)[None, :]
    sup_f = corners(fabs) + hw / 2 * sup_fw + hd / 2 * sup_fd
    g_sup, g_slope = _product_bounds(factors, w)
    with np.errstate(invalid="ignore", over="ignore"):
        s_w = sup_fw * g_sup[:, None] + sup_f * g_slope[:, None]
        s_d = g_sup[:, None] * sup_fd
        upper = corners(values) + s_w * hw / 2 + s_d * hd / 2
    return np.where(np.isnan(upper), np.inf, upper), values


def _refine_2d(fun, w, dv, v, top: int = REFINE_PEAKS):
    """Local maximisation (L-BFGS-B) of ``fun(omega, d)`` around the ``top`` largest local
    maxima of ``v`` on the grid, each in the box of its grid neighbours."""
    from scipy.ndimage import maximum_filter
    from scipy.optimize import minimize

    peaks = np.flatnonzero((maximum_filter(v, size=3, mode="nearest") == v).ravel())
    peaks = peaks[np.argsort(v.ravel()[peaks])[::-1][:top]]
    i0, j0 = np.unravel_index(int(np.argmax(v)), v.shape)
    best = (float(w[i0]), float(dv[j0]), float(v[i0, j0]))
    sw, sd = float(w[-1] - w[0]) or 1.0, float(dv[-1] - dv[0]) or 1.0
    for p in peaks:
        i, j = np.unravel_index(int(p), v.shape)
        box = [((w[max(i - 1, 0)] - w[0]) / sw, (w[min(i + 1, w.size - 1)] - w[0]) / sw),
               ((dv[max(j - 1, 0)] - dv[0]) / sd, (dv[min(j + 1, dv.size - 1)] - dv[0]) / sd)]

        def neg(x):
            return -float(fun(w[0] + x[0] * sw, dv[0] + x[1] * sd))

        x0 = [(w[i] - w[0]) / sw, (dv[j] - dv[0]) / sd]
        res = minimize(neg, x0, method="L-BFGS-B", bounds=box,
                       options={"ftol": FD_FTOL, "gtol": FD_GTOL, "maxiter": FD_MAXITER})
        if -res.fun > best[2]:
            best = (float(w[0] + res.x[0] * sw), float(dv[0] + res.x[1] * sd), float(-res.fun))
    return best


def _subdivide(G, first_index, w, dv, factors, upper, bound, *, levels: int = FD_LEVELS,
               split: int = FD_SPLIT, max_cells: int = FD_MAX_CELLS) -> float:
    """The largest cell bound after subdividing the cells whose bound reaches ``bound``.

    A cell whose bound is not below ``bound`` is split ``split x split`` and bounded again
    (:func:`fd_rise_bounds` on the sub-grid), up to ``levels`` times and ``max_cells`` cells
    per level (beyond that the cell keeps its bound); a branch and bound that only tightens:
    every sub-cell bound is a valid bound of its part of the cell.  The policy of
    :func:`synth.certify.splitting.split_cells` with ``threshold=bound`` and
    ``overflow="settle"``, on two-dimensional cells (each bounded on its own sub-grid).
    """
    cells = [(w[i], w[i + 1], dv[j], dv[j + 1], float(upper[i, j]))
             for i, j in zip(*np.nonzero(upper >= bound), strict=True)]
    done = float(np.max(np.where(upper >= bound, -np.inf, upper)))
    for _ in range(levels):
        if not cells:
            break
        cells.sort(key=lambda c: -c[4])
        keep, cells = cells[max_cells:], cells[:max_cells]
        done = max([done] + [c[4] for c in keep])
        nxt = []
        for w0, w1, d0, d1, _ub in cells:
            sw, sd = np.linspace(w0, w1, split + 1), np.linspace(d0, d1, split + 1)
            ub, _ = fd_rise_bounds(G, first_index, sw, sd, factors)
            for i, j in zip(*np.nonzero(ub >= bound), strict=True):
                nxt.append((sw[i], sw[i + 1], sd[j], sd[j + 1], float(ub[i, j])))
            done = max(done, float(np.max(np.where(ub >= bound, -np.inf, ub))))
        cells = nxt
    return max([done] + [c[4] for c in cells])


def fd_continuum_check(name: str, G, first_index: int, *, bound: float, omega, d,
                       fs_hz: float, factors=None, description: str = "",
                       d_name: str = "d") -> Check:
    """A check of ``rho = |F(e^{j omega}, d)| g(omega) < bound`` over the whole band and every
    ``d`` in ``[d[0], d[-1]]``: grid maximum, local refinement in ``(omega, d)``, and the
    between-points bound of :func:`fd_rise_bounds`.

    Parameters
    ----------
    name : str
    G : array_like, shape (n_taps, K + 1)
        ``F(z, d) = sum_n sum_k G[n, k] d^k z^-n``, ``n = first_index ..`` (seed 000 eq. 4).
    first_index : int
    bound : float
    omega : array_like
        Verification grid in rad/sample, increasing.
    d : array_like
        Verification grid of the delay, increasing (the polynomial variable of ``G``).
    fs_hz : float
    factors : sequence of (num, den), optional
        ``g = prod |num_i(z)/den_i(z)|`` at ``z = e^{j omega}`` (descending powers of ``z``);
        none: ``g = 1`` (the check of ``|F|`` alone).
    description : str
    d_name : str
        The key of the delay in ``where``.

    Returns
    -------
    Check
        ``value`` the refined worst value (``>=`` ``grid_value``, the grid maximum, which is
        the value of the sampled check on the same grid), ``where[d_name]`` its delay,
        ``bound_between_points`` (the largest cell bound minus the grid maximum) and
        ``proven`` (the largest cell bound is below ``bound``).

    Examples
    --------
    The two-tap interpolator ``F(z, d) = (1 - d) + d z^-1`` has ``|F| <= 1``, with equality
    at DC and at ``d = 0`` or ``1``:

    >>> import numpy as np
    >>> G = np.array([[1.0, -1.0], [0.0, 1.0]])
    >>> c = fd_continuum_check("f", G, 0, bound=1.1, omega=np.linspace(0, np.pi, 33),
    ...                        d=np.linspace(0, 1, 9), fs_hz=1.0)
    >>> round(c.value, 12), c.proven
    (1.0, True)
    """
    w = np.asarray(omega, dtype=float)
    dv = np.asarray(d, dtype=float)
    upper, v = fd_rise_bounds(G, first_index, w, dv, factors)
    if not np.all(np.isfinite(v)):
        return Check(name=name, value=np.inf, bound=float(bound), worst_frequency_hz=None,
                     grid_points=int(v.size), description=description, grid_value=np.inf,
                     bound_between_points=None, proven=False)

    def fun(om, dd):
        return fd_response(G, first_index, [om], [dd])[0, 0].__abs__() * \
            float(_factor_values(factors, [om])[0])

    grid_value = float(v.max())
    w_best, d_best, value = _refine_2d(fun, w, dv, v)
    top = _subdivide(G, first_index, w, dv, factors, upper, bound)
    return Check(name=name, value=value, bound=float(bound),
                 worst_frequency_hz=float(w_best * fs_hz / (2 * np.pi)),
                 grid_points=int(v.size), description=description, where={d_name: d_best},
                 grid_value=grid_value, bound_between_points=top - grid_value,
                 proven=bool(np.isfinite(top) and top < bound))
