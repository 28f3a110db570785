"""The continuum check over frequency and the fractional delay ``d`` of ``F(z, d)``.

:func:`fd_continuum_check` proves ``|F(e^{j omega}, d)| g(omega) < bound`` over every
``omega`` of a band and every ``d`` of an interval (Li et al. [1]_ eq. 2-5; ``g`` a product
of rational moduli as in :func:`synth.certify.continuum.continuum_check`): the grid maximum
is refined by a bounded local search in ``(omega, d)``, and the rise between grid points is
bounded from the Taylor coefficients of the Farrow taps in ``d`` (:func:`fd_rise_bounds`),
the cells whose bound is not tight enough subdivided in both axes.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
"""

from __future__ import annotations

from math import comb

import numpy as np
from scipy.ndimage import maximum_filter
from scipy.optimize import minimize

from ..result import Check
from .continuum import factor_values, product_bounds
from .splitting import REFINE_PEAKS

__all__ = ["fd_continuum_check", "fd_response", "fd_rise_bounds"]

#: :func:`fd_continuum_check`'s cells of ``(omega, d)``: levels, parts an axis, cells a level.
FD_LEVELS, FD_SPLIT, FD_MAX_CELLS = 4, 8, 5000
#: L-BFGS-B tolerances of the local search in ``(omega, d)`` (scaled to the unit box).
FD_FTOL, FD_GTOL, FD_MAXITER = 1e-15, 1e-12, 200


def fd_response(G, first_index: int, omega, d) -> np.ndarray:
    """``F(e^{j omega}, d) = sum_n sum_k G[n, k] d^k e^{-j omega n}``, ``n = first_index ..``,
    shape ``(len(omega), len(d))`` (Li et al. eq. 4; the same as
    :func:`synth.filters.farrow.vfd_response`).

    Parameters
    ----------
    G : array_like, shape (n_taps, K + 1)
        Farrow coefficients, ``G[n, k]`` of ``d^k z^-n``.
    first_index : int
        The power ``n`` of ``z^-n`` of the first row of ``G``.
    omega : array_like
        Frequencies, rad/sample.
    d : array_like
        Fractional delays, samples.
    """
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

    Parameters
    ----------
    G : array_like, shape (n_taps, K + 1)
        Farrow coefficients, ``G[n, k]`` of ``d^k z^-n``.
    first_index : int
        The power ``n`` of ``z^-n`` of the first row of ``G``.
    omega : array_like
        Increasing grid, rad/sample.
    d : array_like
        Increasing grid of the fractional delay, samples.
    factors : sequence of (num, den), optional
        The rational factors of ``g`` (descending powers of ``z``); none: ``g = 1``.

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
    gval = factor_values(factors, w)
    values = fabs * gval[:, None]
    hw, hd = np.diff(w)[:, None], np.diff(dv)[None, :]
    a0, a1, a2 = _taylor_bounds(G, dv)

    def corners(x):
        return np.maximum(np.maximum(x[:-1, :-1], x[1:, :-1]), np.maximum(x[:-1, 1:], x[1:, 1:]))

    an = np.abs(nc)
    sup_fw = corners(fw) + hw / 2 * (an ** 2 @ a0)[None, :] + hd / 2 * (an @ a1)[None, :]
    sup_fd = corners(fdd) + hw / 2 * (an @ a1)[None, :] + hd / 2 * a2.sum(axis=0)[None, :]
    sup_f = corners(fabs) + hw / 2 * sup_fw + hd / 2 * sup_fd
    g_sup, g_slope = product_bounds(factors, w)
    with np.errstate(invalid="ignore", over="ignore"):
        s_w = sup_fw * g_sup[:, None] + sup_f * g_slope[:, None]
        s_d = g_sup[:, None] * sup_fd
        upper = corners(values) + s_w * hw / 2 + s_d * hd / 2
    return np.where(np.isnan(upper), np.inf, upper), values


def _refine_2d(fun, w, dv, v, top: int = REFINE_PEAKS):
    """Local maximisation (L-BFGS-B) of ``fun(omega, d)`` around the ``top`` largest local
    maxima of ``v`` on the grid, each in the box of its grid neighbours."""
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
        ``F(z, d) = sum_n sum_k G[n, k] d^k z^-n``, ``n = first_index ..`` (Li et al. [1]_ eq. 4).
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

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
       nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
       delay filter", IEEE/ASME Transactions on Mechatronics.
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
            float(factor_values(factors, [om])[0])

    grid_value = float(v.max())
    w_best, d_best, value = _refine_2d(fun, w, dv, v)
    # a value attained at a point already reaches the bound: no subdivision can prove the
    # check (each cell bound is at least the values in it), and with a far too large
    # ``rho`` (a gain of 1e300) every cell would be split to FD_MAX_CELLS at every level
    top = (float(np.max(upper)) if value >= bound
           else _subdivide(G, first_index, w, dv, factors, upper, bound))
    return Check(name=name, value=value, bound=float(bound),
                 worst_frequency_hz=float(w_best * fs_hz / (2 * np.pi)),
                 grid_points=int(v.size), description=description, where={d_name: d_best},
                 grid_value=grid_value, bound_between_points=top - grid_value,
                 proven=bool(np.isfinite(top) and top < bound))
