"""Enclosures of a function between grid points, and the checks proven with them.

Two kinds of enclosure, both first order in the width of a cell:

* :class:`Enclosure` -- a complex function's values on an increasing grid ``omega``
  (rad/sample) and a bound ``slope[i]`` of ``|df/d omega|`` on each interval
  ``[omega_i, omega_{i+1}]``.  With ``h_i`` the interval's length every point is within
  ``h_i/2`` of an end, so ``sup |f| <= max(|f_i|, |f_{i+1}|) + slope_i h_i/2`` and
  ``inf |f| >= min(|f_i|, |f_{i+1}|) - slope_i h_i/2`` (:meth:`Enclosure.sup`,
  :meth:`Enclosure.inf`).  One combinator carries the bounds through sums, products and
  quotients::

      |(f + g)'| <= |f'| + |g'|
      |(f g)'|   <= |f'| sup|g| + sup|f| |g'|
      |(f / g)'| <= (|f'| sup|g| + sup|f| |g'|) / inf|g|^2

  Sources: a polynomial in ``z^-1`` (:func:`synth.certify.continuum.rational_slope_bounds`),
  a root factor ``1 - r z^-1`` (slope ``|r|``: a rational filter's denominator is a product
  of them, which stays tight near poles close to the circle where the coefficients of the
  expanded polynomial would not), an ``N``-sample delay (slope ``N``); a state space and a
  plug-in loop's small gain in :mod:`synth.certify.slope_bounds`.  Its check is
  :func:`synth.certify.continuum.continuum_check` with ``upper_of``.
* discs (:mod:`synth.certify.discs`) -- for a check that is not a *product of moduli* of
  rational functions: C.-X. Li et al. (2015) [1]_ eq. (18) is ``|Delta_p|`` times the
  supremum of a Moebius map over the unit circle, ``|centre| + radius``, built from ``P C``,
  ``G`` and ``q`` by sums, products, quotients and conjugates.  Such a function is written
  once, with ordinary operators, and evaluated two ways: on arrays (the grid values) and on
  :class:`~synth.certify.discs.Disc` s -- on each cell of the grid every rational block is
  enclosed in a disc and disc arithmetic encloses the function's value over the whole cell.
  A cell whose enclosure reaches the bound is split, a few times, so the enclosure tightens
  where the function comes close to the bound; :func:`enclosure_check` then passes only when
  every cell's enclosure is below it.

References
----------
.. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE Transactions on Automation Science and
   Engineering, 2015.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..result import Check
from .continuum import TINY, rational_slope_bounds
from .splitting import refine_maximum, split_cells

__all__ = ["Enclosure", "enclosure_check", "nan_to_inf"]

#: :meth:`Enclosure.polynomial` uses the root factors' slope where they reproduce the
#: polynomial's values to this (relative), or to ``POLY_ROUNDING n eps sum |b_k|``, the
#: rounding of evaluating the coefficients, when these cancel.
POLY_RTOL, POLY_ROUNDING = 1e-8, 16
#: :func:`enclosure_check`'s splitting: levels, parts a cell, cells a level may create.
DISC_LEVELS, DISC_SPLIT, DISC_MAX_CELLS = 6, 8, 200_000


def nan_to_inf(s) -> np.ndarray:
    """``s`` as floats with ``nan`` (an undefined bound: ``inf - inf``, ``0 * inf``) as ``inf``.

    Parameters
    ----------
    s : array_like
        Bounds.

    Examples
    --------
    >>> nan_to_inf([1.0, np.nan]).tolist()
    [1.0, inf]
    """
    s = np.asarray(s, dtype=float)
    return np.where(np.isnan(s), np.inf, s)


@dataclass(frozen=True)
class Enclosure:
    """Values of a complex function on ``omega`` and a slope bound on each interval.

    Attributes
    ----------
    omega : ndarray, shape (n,)
        Increasing grid (rad/sample).
    values : ndarray of complex, shape (n,)
    slope : ndarray, shape (n - 1,)
        Bound of ``|df/d omega|`` on each interval (``inf``: no bound).

    Examples
    --------
    ``f = 0.5 e^{-j omega}`` has slope 0.5; ``1/(1 - f)`` stays within its bounds:

    >>> import numpy as np
    >>> w = np.linspace(0, np.pi, 9)
    >>> f = Enclosure.root_factor(0.5, w)                 # 1 - 0.5 e^{-j omega}
    >>> g = 1.0 / f
    >>> bool(np.allclose(g.values, 1 / (1 - 0.5 * np.exp(-1j * w))))
    True
    >>> float(f.slope[0]), round(float(g.sup()[0]), 3)  # max |g| = 2, at omega = 0
    (0.5, 2.608)
    """

    omega: np.ndarray
    values: np.ndarray
    slope: np.ndarray

    # -- constructors ------------------------------------------------------------------------
    @classmethod
    def constant(cls, c, omega) -> Enclosure:
        """The constant ``c``: slope 0.

        Parameters
        ----------
        c : complex
            The value.
        omega : array_like
            Increasing grid, rad/sample.
        """
        w = np.asarray(omega, dtype=float)
        return cls(w, np.full(w.shape, complex(c)), np.zeros(max(w.size - 1, 0)))

    @classmethod
    def delay(cls, n: int, omega) -> Enclosure:
        """``z^-n = e^{-j omega n}``: slope ``|n|``.

        Parameters
        ----------
        n : int
            The delay, samples.
        omega : array_like
            Increasing grid, rad/sample.
        """
        w = np.asarray(omega, dtype=float)
        return cls(w, np.exp(-1j * w * n), np.full(max(w.size - 1, 0), float(abs(n))))

    @classmethod
    def polynomial(cls, b, omega) -> Enclosure:
        """``b(z^-1) = sum_k b_k z^-k`` with real ``b``.

        Two slope bounds, the smaller kept: from the coefficients (on the circle ``b(z^-1)``
        is the conjugate of ``sum_k b_k z^k``: :func:`rational_slope_bounds` of ``b``
        reversed), and from the factors ``b_0 z^-k prod (1 - r_i z^-1)`` over the roots by
        the product rule -- tight near roots close to the circle, where the coefficients
        cancel -- used on the intervals whose ends the factors reproduce (to ``POLY_RTOL``
        = 1e-8, or to the rounding of evaluating the coefficients, ``16 n eps sum |b_k|``,
        when they cancel).

        Parameters
        ----------
        b : array_like
            Real coefficients, ascending powers of ``z^-1``.
        omega : array_like
            Increasing grid, rad/sample.
        """
        w = np.asarray(omega, dtype=float)
        b = np.atleast_1d(np.asarray(b, dtype=float))
        vals = np.polyval(b[::-1], np.exp(-1j * w))
        if w.size < 2:
            return cls(w, vals, np.zeros(0))
        slope = rational_slope_bounds(b[::-1], [1.0], w)[1]
        nz = np.flatnonzero(b)
        if nz.size > 1:
            k = int(nz[0])
            c = b[k:nz[-1] + 1]
            f = cls.constant(c[0], w)
            for r in np.roots(c):
                f = f * cls.root_factor(r, w)
            f = f.delayed(k) if k else f
            # to 1e-8, or within the rounding of the coefficients' sum itself
            tol = (POLY_RTOL * np.abs(vals)
                   + POLY_ROUNDING * b.size * np.finfo(float).eps * np.abs(b).sum())
            ok = np.abs(f.values - vals) <= tol
            use = ok[:-1] & ok[1:]
            slope = np.where(use, np.minimum(slope, f.slope), slope)
        return cls(w, vals, slope)

    @classmethod
    def root_factor(cls, r, omega) -> Enclosure:
        """``1 - r z^-1``: slope ``|r|``.

        Parameters
        ----------
        r : complex
            The root.
        omega : array_like
            Increasing grid, rad/sample.
        """
        w = np.asarray(omega, dtype=float)
        return cls(w, 1.0 - r * np.exp(-1j * w), np.full(max(w.size - 1, 0), float(abs(r))))

    @classmethod
    def rational(cls, b, a, omega) -> Enclosure:
        """``b(z^-1)/a(z^-1)`` (real, powers of ``z^-1``): the quotient of two
        :meth:`polynomial` s; the values are those of ``b/a`` themselves.

        Parameters
        ----------
        b, a : array_like
            Numerator and denominator, ascending powers of ``z^-1``.
        omega : array_like
            Increasing grid, rad/sample.
        """
        w = np.asarray(omega, dtype=float)
        b, a = np.atleast_1d(np.asarray(b, float)), np.atleast_1d(np.asarray(a, float))
        if a.size == 1:
            return cls.polynomial(b / a[0], w)
        out = cls.polynomial(b, w) / cls.polynomial(a, w)
        z1 = np.exp(-1j * w)
        return cls(w, np.polyval(b[::-1], z1) / np.polyval(a[::-1], z1), out.slope)

    # -- bounds ------------------------------------------------------------------------------
    @property
    def h(self) -> np.ndarray:
        return np.diff(self.omega)

    def sup(self) -> np.ndarray:
        """Upper bound of ``|f|`` on each interval."""
        a = np.abs(self.values)
        with np.errstate(invalid="ignore", over="ignore"):
            return nan_to_inf(np.maximum(a[:-1], a[1:]) + self.slope * self.h / 2)

    def inf(self) -> np.ndarray:
        """Lower bound of ``|f|`` on each interval (``>= 0``)."""
        a = np.abs(self.values)
        with np.errstate(invalid="ignore", over="ignore"):
            lo = np.minimum(a[:-1], a[1:]) - self.slope * self.h / 2
        return np.where(np.isnan(lo), 0.0, np.maximum(lo, 0.0))

    # -- the combinator ----------------------------------------------------------------------
    def _lift(self, o) -> Enclosure:
        return o if isinstance(o, Enclosure) else Enclosure.constant(o, self.omega)

    def __add__(self, o) -> Enclosure:
        o = self._lift(o)
        return Enclosure(self.omega, self.values + o.values, nan_to_inf(self.slope + o.slope))

    __radd__ = __add__

    def __neg__(self) -> Enclosure:
        return Enclosure(self.omega, -self.values, self.slope)

    def __sub__(self, o) -> Enclosure:
        return self + (-self._lift(o))

    def __rsub__(self, o) -> Enclosure:
        return self._lift(o) - self

    def __mul__(self, o) -> Enclosure:
        if not isinstance(o, Enclosure):
            return Enclosure(self.omega, self.values * o, self.slope * abs(o))
        with np.errstate(invalid="ignore", over="ignore"):
            s = self.slope * o.sup() + self.sup() * o.slope
        return Enclosure(self.omega, self.values * o.values, nan_to_inf(s))

    __rmul__ = __mul__

    def __truediv__(self, o) -> Enclosure:
        o = self._lift(o)
        lo = o.inf()
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            s = np.where(lo > 0, (self.slope * o.sup() + self.sup() * o.slope)
                         / np.maximum(lo, TINY) ** 2, np.inf)
            v = self.values / o.values
        return Enclosure(self.omega, v, nan_to_inf(s))

    def __rtruediv__(self, o) -> Enclosure:
        return self._lift(o) / self

    def delayed(self, n: int) -> Enclosure:
        """``z^-n f``.

        Parameters
        ----------
        n : int
            The delay, samples.
        """
        return self * Enclosure.delay(n, self.omega)


def _cell_upper(fun, blocks, a, b) -> np.ndarray:
    out = abs(fun(*[blk.cells(a, b) for blk in blocks]))
    return np.where(np.isfinite(out.r), out.upper, np.inf)


def _unbounded(name: str, bound: float, points: int, description: str, where) -> Check:
    """The failed check of a function that is not finite on the grid (a pole on it)."""
    return Check(name=name, value=np.inf, bound=float(bound), worst_frequency_hz=None,
                 grid_points=int(points), description=description, grid_value=np.inf,
                 bound_between_points=None, proven=False, where=dict(where or {}))


def enclosure_check(name: str, fun, blocks, *, bound: float, omega, band=None,
                    fs_hz: float | None = None, hz=None, description: str = "",
                    levels: int = DISC_LEVELS, split: int = DISC_SPLIT,
                    max_cells: int = DISC_MAX_CELLS,
                    where: dict | None = None) -> Check:
    """A check ``fun(blocks) < bound`` proven over a band by disc arithmetic.

    Parameters
    ----------
    name : str
    fun : callable
        ``fun(*block_values)``: the checked (real, ``>= 0``) quantity from the blocks'
        values, written with ``+ - * /``, ``abs()`` and ``.conj()`` only, so that it runs on
        arrays and on :class:`~synth.certify.discs.Disc` s alike.
    blocks : sequence of ZBlock, SBlock or SumBlock
        The rational blocks (:mod:`synth.certify.discs`).
    bound : float
    omega : array_like
        The verification grid (increasing), where the grid value is taken.
    band : (float, float), optional
        The band proven (default: the grid's first and last points); cells are the grid's
        intervals plus any piece of the band outside the grid.
    fs_hz, hz : float or None, callable
        As in :func:`synth.certify.continuum.continuum_check`.
    description : str
    levels, split : int
        Cells whose enclosure reaches ``bound`` are split into ``split`` parts, up to
        ``levels`` times (not at all when the worst value found already reaches ``bound``:
        the check fails whatever lies between the points).
    max_cells : int
        Cap on the number of cells one level may create (beyond it the check stays unproven).
    where : dict, optional
        Extra coordinates stored in ``Check.where``.

    Returns
    -------
    Check
        ``value`` the refined worst value, ``grid_value`` the grid maximum,
        ``bound_between_points`` how far above it the enclosure reaches, ``proven`` whether
        that enclosure is below ``bound`` on every cell of the band.

    Examples
    --------
    ``|1 / (1 - 0.5 z^-1)|`` peaks at 2 at DC; a grid that misses DC sees less, the
    enclosure covers the band from 0:

    >>> from synth.certify.discs import ZBlock
    >>> w = np.linspace(0.1, np.pi, 50)
    >>> blk = ZBlock(np.array([1.0, 0.0]), np.array([1.0, -0.5]))
    >>> c = enclosure_check("g", lambda h: abs(h), [blk], bound=2.5, omega=w,
    ...                     band=(0.0, np.pi), fs_hz=1.0)
    >>> bool(c.grid_value < 2 <= c.grid_value + c.bound_between_points < 2.5), c.proven
    (True, True)
    """
    w = np.asarray(omega, dtype=float)

    def values(x):
        return np.abs(np.asarray(fun(*[blk.values(x) for blk in blocks]), dtype=complex))

    v = values(w)
    to_hz = hz if hz is not None else (lambda x: x * fs_hz / (2 * np.pi))
    if not np.all(np.isfinite(v)):
        return _unbounded(name, bound, v.size, description, where)
    grid_value = float(v.max())
    w_best, value = refine_maximum(values, w, v)
    lo, hi = (w[0], w[-1]) if band is None else band
    edges = np.unique(np.concatenate([[lo], w[(w > lo) & (w < hi)], [hi]]))
    # a grid value at or above the bound fails the check whatever lies between the points:
    # the cells are then enclosed once, not split
    worst, _ = split_cells(
        lambda p: _cell_upper(fun, blocks, p[:, :-1].ravel(), p[:, 1:].ravel()), edges,
        threshold=bound, levels=levels if value < bound else 0, split=split,
        max_cells=max_cells, overflow="stop")
    rise = worst - grid_value
    return Check(name=name, value=value, bound=float(bound),
                 worst_frequency_hz=float(to_hz(w_best)), grid_points=int(v.size),
                 description=description, grid_value=grid_value,
                 bound_between_points=float(max(rise, 0.0)) if np.isfinite(rise) else None,
                 proven=bool(worst < bound), where=dict(where or {}))
