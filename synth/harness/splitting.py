"""One-dimensional branch and bound over the cells of a grid (:func:`split_cells`): the
splitting of the continuum certificates, their policies as parameters."""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["split_cells"]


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
