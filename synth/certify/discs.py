"""Circular (disc) arithmetic and the rational blocks of a check enclosed in discs per cell.

A :class:`Disc` is a closed complex disc, elementwise over arrays; its operations enclose
(Gargantini & Henrici, "Circular arithmetic and the determination of polynomial zeros",
Numer. Math. 18, 1972).  A block is a rational function of frequency with ``values(omega)``
on a grid and ``cells(a, b)``, a disc per cell ``[a_k, b_k]`` containing its value over the
whole cell (the value at the midpoint and a slope bound times half the width):
:class:`ZBlock` (discrete, on the unit circle), :class:`SBlock` (continuous, on the
imaginary axis), :class:`SumBlock`.  :func:`synth.certify.enclosure.enclosure_check` writes
a check once in these blocks and proves it cell by cell.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .continuum import rational_slope_bounds
from .continuum_s import poly_disc_bounds

__all__ = ["Disc", "SBlock", "SumBlock", "ZBlock"]


class Disc:
    """Closed complex discs ``{c + r u : |u| <= 1}``, elementwise over arrays.

    The operations enclose: the result contains every value of the operation on members of
    the operands (a product's radius is ``|a| r_b + |b| r_a + r_a r_b``, a reciprocal's is
    exact).  ``abs`` gives the real interval ``[max(|c| - r, 0), |c| + r]`` as a disc on the
    real axis.  Arrays and numbers mix in as discs of radius 0.

    Examples
    --------
    >>> d = Disc(np.array([2.0]), np.array([1.0]))
    >>> float((1 / d).upper[0]), float(abs(d - 2).upper[0])  # 1/[1, 3] and |[-1, 1]|
    (1.0, 1.0)
    """

    __array_ufunc__ = None  # ndarray op Disc defers to Disc's reflected operators

    def __init__(self, c, r=0.0):
        c = np.asarray(c, dtype=complex)
        r = np.broadcast_to(np.asarray(r, dtype=float), c.shape)
        bad = ~(np.isfinite(c) & (np.isfinite(r) | np.isinf(r))) | np.isnan(r)
        # an undefined result (inf - inf, 0 * inf) is the whole plane
        self.c = np.where(bad | np.isinf(r), 0.0, c)
        self.r = np.where(bad, np.inf, r)

    @staticmethod
    def _of(x) -> Disc:
        return x if isinstance(x, Disc) else Disc(x, 0.0)

    @property
    def upper(self) -> np.ndarray:
        """Largest modulus of the disc's members."""
        return np.abs(self.c) + self.r

    def __add__(self, other):
        o = Disc._of(other)
        with np.errstate(all="ignore"):
            return Disc(self.c + o.c, self.r + o.r)

    __radd__ = __add__

    def __neg__(self):
        return Disc(-self.c, self.r)

    def __sub__(self, other):
        return self + (-Disc._of(other))

    def __rsub__(self, other):
        return Disc._of(other) - self

    def __mul__(self, other):
        o = Disc._of(other)
        with np.errstate(all="ignore"):
            return Disc(self.c * o.c, np.abs(self.c) * o.r + np.abs(o.c) * self.r + self.r * o.r)

    __rmul__ = __mul__

    def reciprocal(self) -> Disc:
        """``1 / disc``: exact when ``|c| > r``; the whole plane (radius inf) otherwise."""
        with np.errstate(all="ignore"):
            m = np.abs(self.c) ** 2 - self.r ** 2
            ok = m > 0
            safe = np.where(ok, m, 1.0)
            return Disc(np.where(ok, np.conj(self.c) / safe, 0.0),
                        np.where(ok, self.r / safe, np.inf))

    def __truediv__(self, other):
        return self * Disc._of(other).reciprocal()

    def __rtruediv__(self, other):
        return Disc._of(other) * self.reciprocal()

    def __pow__(self, k: int):
        if int(k) != k or k < 1:
            raise ValueError(f"Disc power: expected a positive integer, got {k!r}")
        out = self
        for _ in range(int(k) - 1):
            out = out * self
        return out

    def conj(self) -> Disc:
        return Disc(np.conj(self.c), self.r)

    def __abs__(self) -> Disc:
        with np.errstate(all="ignore"):
            hi = np.abs(self.c) + self.r
            lo = np.maximum(np.abs(self.c) - self.r, 0.0)
            return Disc((hi + lo) / 2, (hi - lo) / 2)


@dataclass(frozen=True)
class ZBlock:
    """``H(e^{j omega}) = z^shift num(z)/den(z)`` (descending powers of ``z``), a block of a
    discrete check (a Laurent polynomial such as a zero-phase FIR has ``den = [1]`` and a
    negative ``shift``)."""

    num: np.ndarray
    den: tuple = (1.0,)
    shift: int = 0

    def values(self, omega) -> np.ndarray:
        """``H`` on a grid.

        Parameters
        ----------
        omega : array_like
            Frequencies, rad/sample.
        """
        z = np.exp(1j * np.asarray(omega, dtype=float))
        return z ** self.shift * np.polyval(np.asarray(self.num, complex), z) \
            / np.polyval(np.asarray(self.den, complex), z)

    def cells(self, a, b) -> Disc:
        """A disc per cell ``[a_k, b_k]`` containing ``H`` over the cell.

        Parameters
        ----------
        a, b : array_like
            The cells' ends, rad/sample.
        """
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        if a.size > 1 and np.array_equal(a[1:], b[:-1]):  # adjacent cells: each edge once
            _, slope = rational_slope_bounds(self.num, self.den, np.r_[a, b[-1:]],
                                             shift=self.shift)
        else:  # one call on the interleaved edges a0 b0 a1 b1 ...: the even intervals
            _, slope = (x[::2] for x in rational_slope_bounds(
                self.num, self.den, np.stack([a, b], axis=1).ravel(), shift=self.shift))
        return Disc(self.values((a + b) / 2), slope * (b - a) / 2)


@dataclass(frozen=True)
class SBlock:
    """``H(j omega scale)`` of a continuous-time ``num(s)/den(s)`` (descending powers of
    ``s``) on a discrete frequency axis: ``scale`` maps ``omega`` to rad/s (``fs``)."""

    num: np.ndarray
    den: np.ndarray
    scale: float = 1.0

    def values(self, omega) -> np.ndarray:
        """``H`` on a grid.

        Parameters
        ----------
        omega : array_like
            Frequencies, rad/sample (``omega * scale`` in rad/s).
        """
        s = 1j * np.asarray(omega, dtype=float) * self.scale
        return np.polyval(np.asarray(self.num, float), s) / np.polyval(
            np.asarray(self.den, float), s)

    def cells(self, a, b) -> Disc:
        """A disc per cell ``[a_k, b_k]`` containing ``H``: on the disc of ``s`` around the
        cell's centre ``|H'| <= sup|N'|/inf|D| + sup|N| sup|D'|/inf|D|^2``, each from the
        Taylor coefficients there (:func:`synth.certify.continuum_s.poly_disc_bounds`).

        Parameters
        ----------
        a, b : array_like
            The cells' ends, rad/sample.
        """
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        centre, r = 1j * self.scale * (a + b) / 2, self.scale * (b - a) / 2
        sup_n, sup_dn, _ = poly_disc_bounds(self.num, centre, r)
        _, sup_dd, inf_d = poly_disc_bounds(self.den, centre, r)
        with np.errstate(divide="ignore", invalid="ignore"):
            slope = np.where(inf_d > 0, sup_dn / inf_d + sup_n * sup_dd / inf_d ** 2, np.inf)
        return Disc(self.values((a + b) / 2), slope * r)


@dataclass(frozen=True)
class SumBlock:
    """The sum of blocks (each enclosed on its own: a sum of discs is exact), e.g. a modal
    plant's element ``sum_r c_r H_r(z)``."""

    parts: tuple

    def values(self, omega) -> np.ndarray:
        """The sum of the parts' values on a grid.

        Parameters
        ----------
        omega : array_like
            Frequencies, rad/sample.
        """
        return sum(p.values(omega) for p in self.parts)

    def cells(self, a, b) -> Disc:
        """The sum of the parts' discs per cell ``[a_k, b_k]``.

        Parameters
        ----------
        a, b : array_like
            The cells' ends, rad/sample.
        """
        return sum((p.cells(a, b) for p in self.parts[1:]), self.parts[0].cells(a, b))
