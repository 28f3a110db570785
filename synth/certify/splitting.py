"""One-dimensional branch and bound over the cells of a grid, the two sides of a continuum
certificate's worst case.

* :func:`split_cells` -- the upper side: the largest cell bound after splitting the cells that
  reach a threshold (the policies of the certificates as parameters), and
  :func:`grid_bounds`, which turns bounds on the intervals of one grid into its ``bounds``;
* :func:`refine_maximum` -- the lower side: the grid maximum refined by a bounded local search
  around the worst grid points (a value the function really takes).

Every continuum check of the package reports ``value`` from :func:`refine_maximum` (in the
``(omega, d)`` plane of :func:`synth.certify.continuum_fd.fd_continuum_check`, its
two-dimensional analogue) and ``bound_between_points`` from a cell bound.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.optimize import minimize_scalar

__all__ = ["REFINE_PEAKS", "REFINE_XATOL", "grid_bounds", "refine_maximum", "split_cells"]

#: How many of the grid's largest local maxima :func:`refine_maximum` searches around.
REFINE_PEAKS = 8
#: Brent's absolute tolerance in :func:`refine_maximum`, relative to ``max(1, upper end)``
#: of the searched interval (rad/sample: near the resolution of a double at pi).
REFINE_XATOL = 1e-13


def refine_maximum(fun, grid, values, top: int = REFINE_PEAKS) -> tuple[float, float]:
    """The grid maximum of a function refined by a bounded local search around its peaks.

    Parameters
    ----------
    fun : callable
        ``fun(x) -> values`` on an array of points (called with one point at a time).
    grid : ndarray, shape (n,)
        Increasing.
    values : ndarray, shape (n,)
        ``fun(grid)``.
    top : int
        How many of the largest local maxima of ``values`` (an end counts when it is at least
        its one neighbour) are refined, each by bounded Brent between its two neighbours.

    Returns
    -------
    x, value : float
        Where the largest value found lies and that value (``>= values.max()``: the grid's
        worst point when no search improves it).

    Examples
    --------
    ``sin`` on a grid that misses ``pi / 2``:

    >>> import numpy as np
    >>> x = np.linspace(0.0, 3.0, 7)
    >>> xb, vb = refine_maximum(np.sin, x, np.sin(x))
    >>> bool(abs(xb - np.pi / 2) < 1e-6), bool(np.sin(x).max() < vb <= 1.0)
    (True, True)
    """
    w, v = grid, values
    order = np.argsort(v)[::-1]
    local = np.ones(v.size, bool)  # v[i] >= both neighbours (an end: its one neighbour)
    local[1:] &= v[1:] >= v[:-1]
    local[:-1] &= v[:-1] >= v[1:]
    peaks = order[local[order]][:top].tolist()
    best_w, best_v = float(w[order[0]]), float(v[order[0]])
    for i in peaks:
        lo, hi = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]
        res = minimize_scalar(lambda x: -float(fun(np.array([x]))[0]), bounds=(lo, hi),
                              method="bounded",
                              options={"xatol": REFINE_XATOL * max(1.0, hi)})
        if -res.fun > best_v:
            best_w, best_v = float(res.x), float(-res.fun)
    return best_w, best_v


def split_cells(bounds: Callable[[np.ndarray], np.ndarray], grid, *,
                threshold: float | Callable[[], float], levels: int, split: int = 8,
                max_cells: int, overflow: str = "settle", top_cells: int = 0):
    """The largest cell bound over ``grid`` after splitting the cells that reach a threshold.

    Parameters
    ----------
    bounds : callable
        ``bounds(points)``, ``points`` of shape ``(m, k + 1)`` (rows increasing): an upper
        bound on each cell ``[points[r, j], points[r, j + 1]]`` (``m * k`` values, row by
        row; ``inf`` where none is known); called on ``grid[None, :]``, then once a level.
    grid : array_like
        Increasing; its intervals are the first cells.
    threshold : float or callable
        A cell whose bound is ``>= threshold`` is split in ``split`` equal parts (its ends
        kept exactly), up to ``levels`` times; a callable is called without arguments before
        each level's splitting (after the ``bounds`` call of the level before).
    levels, split : int
    max_cells : int
        ``overflow="settle"``: at most ``max_cells`` cells (the highest) are split a level,
        the others keep their bound; ``overflow="stop"``: when the split would create more
        than ``max_cells`` children, nothing is split any more (every cell keeps its bound).
    overflow : {"settle", "stop"}
    top_cells : int
        How many of the highest final cells to return.

    Returns
    -------
    top : float
        The largest bound kept (``-inf`` for an empty grid).
    cells : list of (float, float, float)
        ``(lo, hi, upper)`` of the ``top_cells`` highest final cells, highest first.

    Examples
    --------
    ``sin`` (slope at most 1) on ``[0, pi]``: a cell's bound is its larger end value plus
    half its width; splitting the cells at or above 1.05 brings the bound under it:

    >>> import numpy as np
    >>> def up(p):
    ...     f = np.sin(p)
    ...     return np.maximum(f[:, :-1], f[:, 1:]) + np.diff(p, axis=1) / 2
    >>> top, cells = split_cells(up, np.linspace(0, np.pi, 5), threshold=1.05, levels=3,
    ...                          max_cells=100, top_cells=1)
    >>> bool(1.0 < top < 1.05), bool(cells[0][0] < np.pi / 2 <= cells[0][1])
    (True, True)
    """
    g = np.asarray(grid, dtype=float)
    lo, hi = g[:-1], g[1:]
    upper = np.asarray(bounds(g[None, :]), dtype=float).reshape(-1)
    top, final = -np.inf, []
    for level in range(levels + 1):
        if level < levels:
            limit = threshold() if callable(threshold) else threshold
            idx = np.flatnonzero(upper >= limit)
        else:
            idx = np.zeros(0, dtype=int)
        idx = idx[np.argsort(-upper[idx], kind="stable")]
        if overflow == "settle":
            idx = idx[:max_cells]
        elif idx.size * split > max_cells:
            idx = idx[:0]
        kept = np.ones(upper.size, dtype=bool)
        kept[idx] = False
        settled = np.flatnonzero(kept)
        if settled.size:
            top = max(top, float(np.max(upper[settled])))
            if top_cells:
                high = settled[np.argsort(-upper[settled], kind="stable")[:top_cells]]
                final = sorted(final + list(zip(lo[high], hi[high], upper[high], strict=True)),
                               key=lambda c: -c[2])[:top_cells]
        if not idx.size:
            break
        points = np.linspace(lo[idx], hi[idx], split + 1, axis=1)
        lo, hi = points[:, :-1].ravel(), points[:, 1:].ravel()
        upper = np.asarray(bounds(points), dtype=float).reshape(-1)
    return top, final


def grid_bounds(upper_of):
    """``upper_of`` (interval bounds on one increasing grid) as the ``bounds`` of
    :func:`split_cells`.

    Parameters
    ----------
    upper_of : callable
        ``upper_of(grid) -> (len(grid) - 1,)`` upper bounds of the checked function, one per
        interval of an increasing grid.

    Returns
    -------
    callable
        ``bounds(points)`` for ``points`` of shape ``(m, k + 1)``: the rows are bounded in one
        call on their concatenation (the intervals joining two rows are dropped); ``nan``
        becomes ``inf``.

    Examples
    --------
    >>> import numpy as np
    >>> b = grid_bounds(lambda g: np.maximum(g[:-1], g[1:]))
    >>> b(np.array([[0.0, 1.0, 2.0], [5.0, 6.0, 7.0]])).tolist()
    [[1.0, 2.0], [6.0, 7.0]]
    """
    def bounds(points):
        ub = np.append(np.asarray(upper_of(points.ravel()), dtype=float), np.nan)
        ub = ub.reshape(points.shape)[:, :-1]
        return np.where(np.isnan(ub), np.inf, ub)
    return bounds
