"""Rate-independent Coleman-Hodgdon (Duhem) hysteresis, discretised for the simulation kernel.

C.-X. Li et al. (2015) [1]_ eq. (2)-(3) writes the piezo hysteresis ``w = H[v]`` as a
linear gain plus a bounded term, ``w = K v + d(v)``, with ``d`` the solution of the
Coleman-Hodgdon (Duhem) differential equation

.. math::  \\dot w = \\alpha |\\dot v| (K v - w) + b \\dot v ,

whose solution along a monotone input segment is eq. (3):
``d(v) = (w_0 - K v_0) e^{-alpha (v - v_0) sgn(vdot)} + e^{-alpha v sgn(vdot)}
\\int_{v_0}^{v} (b - K) e^{alpha tau sgn(vdot)} dtau``.
Differentiating, ``dd/dv = -alpha sgn(vdot) d + (b - K)``.  Between two samples
the input is taken linear (so the step is exact for piecewise-linear inputs)::

    dv   = v(k) - v(k-1),  s = sgn(dv)
    d_inf = s (b - K) / alpha
    d(k) = d_inf + (d(k-1) - d_inf) exp(-alpha |dv|)
    w(k) = K v(k) + d(k)

The update depends only on the input increments, never on the sampling rate:
the operator is rate independent, as Duhem models are.

Loop width (closed form, used by the tests): for a periodic input sweeping
``[v_c - A, v_c + A]`` the steady loop has, with ``x = alpha A`` and
``c = (b - K)/alpha``, output range ``2 (K A + c tanh x)`` and maximal vertical
width (at the centre) ``2 |c| (1 - sech x)``.  For ``b < K`` (``c < 0``) the
ascending branch lies below the descending one (counter-clockwise, as a piezo).

References
----------
.. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning stage
   using modified repetitive control", IEEE Transactions on Automation Science and Engineering,
   2015.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["ColemanHodgdon", "coleman_hodgdon_step", "apply_hysteresis"]


@njit(cache=True)
def coleman_hodgdon_step(v, v_prev, d_prev, alpha, b, k):
    """One exact step of the discretised operator; returns ``(w, d)``.

    Parameters
    ----------
    v, v_prev : float
        The input now and at the previous sample.
    d_prev : float
        The bounded term ``d`` at the previous sample.
    alpha, b, k : float
        The operator's ``alpha``, ``b`` and ``K`` (:class:`ColemanHodgdon`).
    """
    dv = v - v_prev
    d = d_prev
    if dv != 0.0:
        s = 1.0 if dv > 0.0 else -1.0
        d_inf = s * (b - k) / alpha
        d = d_inf + (d_prev - d_inf) * math.exp(-alpha * abs(dv))
    return k * v + d, d


@njit(cache=True)
def _apply(v, v0, d0, alpha, b, k, out):
    v_prev = v0
    d = d0
    for i in range(v.size):
        w, d = coleman_hodgdon_step(v[i], v_prev, d, alpha, b, k)
        out[i] = w
        v_prev = v[i]
    return out


@dataclass(frozen=True)
class ColemanHodgdon:
    """Coleman-Hodgdon hysteresis ``w = K v + d(v)`` (C.-X. Li et al. (2015) [1]_ eq. 2-3).

    Parameters
    ----------
    alpha : float
        Rate of approach to the asymptotic branch, per unit of input (> 0).
    b : float
        Slope of the branches just after a reversal (the ``b`` of [1]_).
    k : float, default 1.0
        Linear gain ``K``.  Keep 1 when the plant model already carries the
        actuator gain ([1]_ Fig. 1(c) writes ``P = K P_hat``, so an identified
        ``P`` driven by ``w`` sees unit gain).
    v0, w0 : float, default 0.0
        Initial input and output (``d(0) = w0 - K v0``).

    References
    ----------
    .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
       stage using modified repetitive control", IEEE Transactions on Automation Science and
       Engineering, 2015.

    Examples
    --------
    >>> h = ColemanHodgdon.default(input_amplitude=1.0)
    >>> round(h.width_ratio(1.0), 3)   # analytic h/H for a +-1 triangle or sine
    0.125
    """

    alpha: float
    b: float
    k: float = 1.0
    v0: float = 0.0
    w0: float = 0.0

    def __post_init__(self):
        for name in ("alpha", "b", "k", "v0", "w0"):
            val = getattr(self, name)
            if not np.isfinite(val):
                raise ValueError(f"ColemanHodgdon {name}: expected a finite number, got {val}")
        if self.alpha <= 0:
            raise ValueError(f"ColemanHodgdon alpha: expected alpha > 0, got {self.alpha}")
        if self.k <= 0:
            raise ValueError(f"ColemanHodgdon k: expected K > 0, got {self.k}")

    # Default: x = alpha A = 2 and b = 0.7074 K give h/H = 12.5 % (C.-X. Li et al. (2015)
    # Fig. 8 shows 10-15 % open-loop hysteresis at 1 kHz).  From the closed form in the module
    # docstring: ratio = gamma (1 - sech 2) / (1 - gamma tanh 2) with gamma = |c|/A = (K - b)/(2K).
    _X_DEFAULT = 2.0
    _B_DEFAULT = 0.707422

    @classmethod
    def default(cls, input_amplitude: float = 1.0, *, k: float = 1.0) -> ColemanHodgdon:
        """Parameters giving an open-loop loop width of 12.5 % of the output range.

        Parameters
        ----------
        input_amplitude : float
            Half the peak-to-peak of the input ``v`` the operator will see (e.g.
            the reference half-range divided by the plant's DC gain).  The
            operator is amplitude dependent (not rate dependent), so ``alpha``
            scales as ``2 / input_amplitude``.
        k : float
            Linear gain ``K``.
        """
        if not (np.isfinite(input_amplitude) and input_amplitude > 0):
            raise ValueError(
                f"input_amplitude: expected a positive number, got {input_amplitude}"
            )
        return cls(alpha=cls._X_DEFAULT / input_amplitude, b=cls._B_DEFAULT * k, k=k)

    @property
    def asymptote(self) -> float:
        """``c = (b - K)/alpha``: the offset of the branches far from a reversal."""
        return (self.b - self.k) / self.alpha

    def width_ratio(self, input_amplitude: float) -> float:
        """Analytic steady loop width / output range for an input of half-range ``A``.

        Parameters
        ----------
        input_amplitude : float
            ``A``, half the peak-to-peak of the input.
        """
        x = self.alpha * input_amplitude
        c = self.asymptote
        width = 2.0 * abs(c) * (1.0 - 1.0 / math.cosh(x))
        out_range = 2.0 * (self.k * input_amplitude + c * math.tanh(x))
        return width / out_range

    def apply(self, v) -> np.ndarray:
        """Run the operator on an input sequence ``v`` (numba kernel).

        Parameters
        ----------
        v : array_like
            1-D input sequence.
        """
        return apply_hysteresis(self, v)


def apply_hysteresis(h: ColemanHodgdon, v) -> np.ndarray:
    """``w = H[v]`` for a 1-D input array.

    Parameters
    ----------
    h : ColemanHodgdon
        The operator (its parameters and initial state).
    v : array_like
        1-D input sequence.

    Examples
    --------
    >>> import numpy as np
    >>> h = ColemanHodgdon(alpha=2.0, b=0.7)
    >>> w = h.apply(np.array([0.0, 0.5, 1.0, 0.5]))
    >>> bool(w[3] > w[1])   # descending branch above the ascending one
    True
    """
    v = np.ascontiguousarray(np.asarray(v, dtype=float))
    if v.ndim != 1:
        raise ValueError(f"v: expected a 1-D input sequence, got shape {v.shape}")
    out = np.empty_like(v)
    return _apply(v, h.v0, h.w0 - h.k * h.v0, h.alpha, h.b, h.k, out)
