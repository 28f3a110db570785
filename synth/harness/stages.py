"""RC stages and chains: the building blocks of a plug-in loop's RC path.

A :class:`Stage` is a delayed rational filter or a recursive delay loop (the
internal model of RC); a chain is a series of stages, with its frequency response
:func:`chain_response` and a state-space realisation for pole checks.  Long
delays are never polynomials: a stage delay ``D`` is ``exp(-1j*omega*D)`` on a
grid (``omega`` in rad/sample) and a ring buffer in time
(:mod:`synth.harness.simulate`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..factored import causal_response
from .statespace import StateSpace, series

__all__ = ["Stage", "chain_response"]


def _coeffs(c, name: str) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(c, dtype=float))
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name}: expected a non-empty 1-D coefficient array, got shape "
                         f"{arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite coefficients")
    return arr


class Stage:
    """One stage of the RC path: a delayed rational filter or a recursive delay loop.

    Polynomials are causal, in powers of ``z^-1``: ``b(z) = b[0] + b[1] z^-1 + ...``.

    * ``kind="filter"``: ``y(k) = g(k) * ([z^-D b(z)/a(z)] x)(k)`` (FIR when ``a = [1]``).
    * ``kind="loop"``: ``y(k) = x(k) + g(k) * ([z^-D b(z)/a(z)] y)(k)``, ``D >= 1``:
      the internal model ``1/(1 - q z^-N)`` of RC (Li et al. [1]_ Fig. 1), the
      ``1/(1 - beta z^-N)`` of C.-X. Li et al. (2015) [2]_ with a time-varying ``beta``
      ([2]_ Sec. III-C), and the ``1/(1 - Q e^{-tau s})`` of Eielsen et al. [3]_ with an
      IIR ``Q`` ([3]_ eq. 6).

    The gain multiplies the *output* of the filter ``z^-D b/a``, so a gain
    schedule never disturbs the filter's internal state.

    Parameters
    ----------
    kind : {"filter", "loop"}
    b : array_like, default (1.0,)
        Numerator in powers of ``z^-1``.
    a : array_like, default (1.0,)
        Denominator in powers of ``z^-1``; normalised so that ``a[0] = 1``.
    delay : int, default 0
        ``D >= 0`` samples (``>= 1`` for a loop).
    gain : float or array_like, default 1.0
        A scalar, or a per-sample schedule (its length must equal the
        simulated length).  Frequency responses use its final value.

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
       stages for high-speed scanning using low-pass FIR variable fractional delay filter",
       IEEE/ASME Transactions on Mechatronics.
    .. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
       stage using modified repetitive control", IEEE Transactions on Automation Science and
       Engineering, 2015.
    .. [3] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust repetitive
       control: application in nanopositioning".

    Examples
    --------
    The ``1/(1 - beta z^-N)`` of [2]_ with N = 100, beta = 0.9:

    >>> import numpy as np
    >>> s = Stage("loop", delay=100, gain=0.9)
    >>> round(float(abs(s.frequency_response([2 * np.pi / 100])[0])), 6)  # 1/(1 - 0.9)
    10.0
    """

    KINDS = ("filter", "loop")

    def __init__(self, kind: str, b=(1.0,), a=(1.0,), *, delay: int = 0, gain=1.0):
        if kind not in self.KINDS:
            raise ValueError(f"Stage kind: expected one of {self.KINDS}, got {kind!r}")
        b = _coeffs(b, "Stage b")
        a = _coeffs(a, "Stage a")
        if a[0] == 0.0:
            raise ValueError("Stage a: expected a[0] != 0 (causal denominator), got a[0] = 0")
        b, a = b / a[0], a / a[0]
        if isinstance(delay, bool) or not isinstance(delay, int | np.integer):
            raise ValueError(f"Stage delay: expected an integer number of samples, got {delay!r}")
        delay = int(delay)
        if delay < 0:
            raise ValueError(f"Stage delay: expected D >= 0, got {delay}")
        if kind == "loop" and delay < 1:
            raise ValueError(
                f"Stage delay: a 'loop' stage needs D >= 1 (its feedback must be strictly "
                f"causal), got D = {delay}"
            )
        g = np.asarray(gain, dtype=float)
        if g.ndim > 1 or g.size == 0:
            raise ValueError(
                f"Stage gain: expected a scalar or a 1-D schedule, got shape {g.shape}"
            )
        if not np.all(np.isfinite(g)):
            raise ValueError("Stage gain: expected finite values")
        self.kind = kind
        self.b = b
        self.a = a
        self.delay = delay
        self.gain = float(g) if g.ndim == 0 else g.copy()
        self.factors = None

    @classmethod
    def from_factors(cls, kind: str, zeros, poles, gain, *, delay: int = 0,
                     schedule=1.0) -> Stage:
        """A stage whose ``b(z^-1)/a(z^-1) = gain prod(1 - z_i z^-1)/prod(1 - p_i z^-1)`` is
        kept in factors: its responses are computed factor by factor
        (:func:`synth.factored.causal_response`), ``b``/``a`` are expanded for the time
        simulation and exports.  ``schedule`` is the stage's gain (or gain schedule).

        Parameters
        ----------
        kind : {"filter", "loop"}
        zeros, poles : array_like
            ``z_i`` and ``p_i`` (complex, conjugate-closed).
        gain : float
            The factored form's ``gain``.
        delay : int, default 0
            ``D`` samples.
        schedule : float or array_like, default 1.0
            The stage's gain ``g(k)``, as ``gain`` of :class:`Stage`.

        Examples
        --------
        >>> import numpy as np
        >>> s = Stage.from_factors("filter", [0.5], [], 2.0)
        >>> s.b.tolist(), complex(s.frequency_response([0.0])[0])
        ([2.0, -1.0], (1+0j))
        """
        zeros = np.atleast_1d(np.asarray(zeros, complex))
        poles = np.atleast_1d(np.asarray(poles, complex))
        b = float(gain) * (np.real(np.poly(zeros)) if zeros.size else np.ones(1))
        a = np.real(np.poly(poles)) if poles.size else np.ones(1)
        st = cls(kind, b, a, delay=delay, gain=schedule)
        st.factors = (zeros, poles, float(gain))
        return st

    # convenience constructors -------------------------------------------------------------
    @classmethod
    def filter(cls, b=(1.0,), a=(1.0,), *, delay: int = 0, gain=1.0) -> Stage:
        """A ``"filter"`` stage (see class docstring).

        Parameters
        ----------
        b, a : array_like, default (1.0,)
            Numerator and denominator in powers of ``z^-1``.
        delay : int, default 0
            ``D`` samples.
        gain : float or array_like, default 1.0
            A scalar or a per-sample schedule.
        """
        return cls("filter", b, a, delay=delay, gain=gain)

    @classmethod
    def loop(cls, b=(1.0,), a=(1.0,), *, delay: int, gain=1.0) -> Stage:
        """A ``"loop"`` stage (see class docstring).

        Parameters
        ----------
        b, a : array_like, default (1.0,)
            Numerator and denominator in powers of ``z^-1``.
        delay : int
            ``D`` samples (>= 1).
        gain : float or array_like, default 1.0
            A scalar or a per-sample schedule.
        """
        return cls("loop", b, a, delay=delay, gain=gain)

    # properties ---------------------------------------------------------------------------
    @property
    def is_scheduled(self) -> bool:
        """True when the gain is a per-sample schedule."""
        return not isinstance(self.gain, float)

    @property
    def final_gain(self) -> float:
        """The steady (last) value of the gain."""
        return self.gain if isinstance(self.gain, float) else float(self.gain[-1])

    @property
    def has_feedthrough(self) -> bool:
        """Whether ``y(k)`` can depend on ``x(k)`` (for any value of the gain)."""
        if self.kind == "loop":
            return True
        g_nonzero = (self.gain != 0.0) if isinstance(self.gain, float) else np.any(self.gain != 0)
        return self.delay == 0 and self.b[0] != 0.0 and bool(g_nonzero)

    def _open(self, omega, gain):
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        g = self.final_gain if gain is None else float(gain)
        zinv = np.exp(-1j * omega)
        if self.factors is not None:
            ba = causal_response(*self.factors, zinv)
        else:
            ba = np.polyval(self.b[::-1], zinv) / np.polyval(self.a[::-1], zinv)
        return g * np.exp(-1j * omega * self.delay) * ba

    def frequency_response(self, omega, *, gain: float | None = None) -> np.ndarray:
        """Frequency response on ``omega`` (rad/sample); the delay is ``exp(-1j*omega*D)``.

        Parameters
        ----------
        omega : array_like
        gain : float, optional
            Gain to use instead of :attr:`final_gain`.

        Returns
        -------
        ndarray
            ``h = g e^{-j omega D} b/a`` for a filter, ``1/(1 - h)`` for a loop
            (infinite where ``h = 1``, e.g. at the harmonics of ``1/(1 - z^-N)``).
        """
        h = self._open(omega, gain)
        if self.kind == "filter":
            return h
        with np.errstate(divide="ignore", invalid="ignore"):
            return 1.0 / (1.0 - h)

    def inverse_response(self, omega, *, gain: float | None = None) -> np.ndarray:
        """``1 / frequency_response``, computed without dividing for a loop (``1 - h``).

        Parameters
        ----------
        omega : array_like
            Frequencies (rad/sample).
        gain : float, optional
            Gain to use instead of :attr:`final_gain`.
        """
        h = self._open(omega, gain)
        if self.kind == "loop":
            return 1.0 - h
        with np.errstate(divide="ignore", invalid="ignore"):
            return 1.0 / h

    def state_space(self, *, gain: float | None = None) -> StateSpace:
        """A realisation with the final (or given) gain; ``D + len(b) - 1`` + ``len(a) - 1`` states.

        Intended for pole checks (:meth:`~synth.harness.plugin_loop.PluginLoop.poles`), not for
        simulation.

        Parameters
        ----------
        gain : float, optional
            Gain to use instead of :attr:`final_gain`.
        """
        g = self.final_gain if gain is None else float(gain)
        num = g * np.concatenate([np.zeros(self.delay), self.b])  # powers of z^-1
        den = self.a
        if self.kind == "loop":
            num, den = den, _padd(den, -num)
        n = max(num.size, den.size)
        num = np.pad(num, (0, n - num.size))
        den = np.pad(den, (0, n - den.size))
        return StateSpace.from_tf(num, den)  # equal length: z^-1 and z conventions coincide

    def __repr__(self) -> str:
        g = f"schedule[{self.gain.size}] -> {self.final_gain:g}" if self.is_scheduled else \
            f"{self.gain:g}"
        return (f"Stage({self.kind!r}, b={np.array2string(self.b, precision=4)}, "
                f"a={np.array2string(self.a, precision=4)}, delay={self.delay}, gain={g})")


def _padd(p, q):
    n = max(p.size, q.size)
    return np.pad(p, (0, n - p.size)) + np.pad(q, (0, n - q.size))


def as_chain(stages, name: str) -> tuple[Stage, ...]:
    """``stages`` (None, one :class:`Stage` or a sequence) as a checked tuple, named ``name``."""
    if stages is None:
        return ()
    if isinstance(stages, Stage):
        return (stages,)
    if not isinstance(stages, Sequence):
        raise ValueError(f"{name}: expected a Stage or a sequence of Stage, got "
                         f"{type(stages).__name__}")
    for i, s in enumerate(stages):
        if not isinstance(s, Stage):
            raise ValueError(f"{name}[{i}]: expected a Stage, got {type(s).__name__}")
    return tuple(stages)


def chain_response(stages, omega) -> np.ndarray:
    """Product of the stages' frequency responses (1 for an empty chain).

    Parameters
    ----------
    stages : Stage or sequence of Stage
    omega : array_like
        Frequencies (rad/sample).

    Examples
    --------
    >>> import numpy as np
    >>> w = np.array([0.3])
    >>> bool(np.allclose(chain_response([Stage.filter(delay=2), Stage.filter(delay=3)], w),
    ...                  np.exp(-5j * w)))
    True
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    h = np.ones(omega.shape, dtype=complex)
    for s in as_chain(stages, "stages"):
        h = h * s.frequency_response(omega)
    return h


def chain_state_space(stages) -> StateSpace:
    """The state space of a chain: its stages in series (identity for none)."""
    out = StateSpace(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]])
    for s in stages:
        out = series(out, s.state_space())
    return out
