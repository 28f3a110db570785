"""Plug-in repetitive-control loops: the structure shared by seeds 000, 001 and 003.

One block diagram covers the plug-in RC schemes of the seeds::

            r_c = r + u_rc (reference injection)
    r ──┬──▶ controller K([r_c, y_m]) ──u──▶(+)──u_t──▶(+ d_in)──▶ H ──v──▶ P ──y──▶(+ d_out)─ y_out
        │                                    ▲ u_rc (plant-input injection)                     │
        │         ┌──────── RC path ─────────┘                                                   │
        │   x = E e + M u_t ──▶ L ──▶ u_rc                                                        │
        └──(+)── e = r - y_m  ◀──────────────── y_m = y_out + noise ◀──────────────────────────────┘

* ``P`` -- the plant, a discrete SISO state space with ``D == 0`` (strictly
  proper, so the loop has no algebraic loop).
* ``K`` -- the controller, a discrete state space with two inputs
  ``[r_c, y_m]`` and one output ``u``: ``u = K_r r_c + K_y y_m``.  For unity
  feedback ``K_r = C``, ``K_y = -C`` (:func:`unity_feedback`); the general form
  carries seed 003's reference and feedback filters
  (:func:`two_degree_of_freedom`).
* ``L`` -- the RC path, a series chain of :class:`Stage` objects; ``E`` -- an
  optional chain in front of it acting on the error (identity by default);
  ``M`` -- an optional chain feeding the total plant input ``u_t`` back into the
  RC input (disconnected by default).  ``M`` is what seed 001's MRC needs: its
  sensitivity (seed 001 eq. 8, 13) is reproduced exactly by ``E = P_ZPET``,
  ``M = z^-m``, ``L = Q`` with plant-input injection.
* ``inject="reference"``: ``r_c = r + u_rc`` (seed 000, where ``C_i`` inverts
  the closed loop); ``inject="plant_input"``: ``u_t = u + u_rc`` (seed 001,
  where ``P_ZPET`` inverts the plant).
* ``H`` -- an optional hysteresis operator (:mod:`synth.harness.hysteresis`);
  identity in every frequency-domain method (they describe the linear loop).

Frequencies are ``omega`` in rad/sample (``[0, pi]``).  Long delays are never
polynomials: a stage delay ``D`` is ``exp(-1j*omega*D)`` on a grid and a ring
buffer in time (:mod:`synth.harness.simulate`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import signal

__all__ = [
    "StateSpace",
    "Stage",
    "PluginLoop",
    "as_state_space",
    "unity_feedback",
    "two_degree_of_freedom",
    "chain_response",
    "pi_state_space",
]

_CHUNK = 2048  # frequency points per batched solve in StateSpace.frequency_response


# --------------------------------------------------------------------------------------------
# discrete state space
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class StateSpace:
    """Discrete-time state space ``x(k+1) = A x + B u``, ``y = C x + D u``.

    Parameters
    ----------
    A, B, C, D : ndarray
        Shapes ``(n, n)``, ``(n, m)``, ``(p, n)``, ``(p, m)``; ``n`` may be 0
        (a static gain).

    Examples
    --------
    >>> ss = StateSpace.from_tf([0.1, 0.02], [1.0, -1.0])   # seed 001's PI at 50 kHz
    >>> ss.shape
    (1, 1, 1)
    >>> round(float(ss.frequency_response([0.5])[0, 0, 0].real), 6)  # kp + ki Ts Re 1/(z-1)
    0.04
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    def __post_init__(self):
        mats = {}
        for name in ("A", "B", "C", "D"):
            m = np.asarray(getattr(self, name), dtype=float)
            if m.ndim == 0:
                m = m.reshape(1, 1)
            if m.ndim == 1:
                m = m.reshape(1, -1) if name in ("C", "D") else m.reshape(-1, 1)
            if m.ndim != 2:
                raise ValueError(f"state space {name}: expected a 2-D matrix, got shape {m.shape}")
            if not np.all(np.isfinite(m)):
                raise ValueError(f"state space {name}: expected finite entries")
            mats[name] = m
        a, b, c, d = mats["A"], mats["B"], mats["C"], mats["D"]
        n = a.shape[0]
        if a.size == 0:
            n = max(b.shape[0] if b.size else 0, c.shape[1] if c.size else 0)
            a = np.zeros((n, n))
        if a.shape != (n, n):
            raise ValueError(f"state space A: expected a square matrix, got shape {a.shape}")
        p, m = d.shape
        if b.size == 0:
            b = np.zeros((n, m))
        if c.size == 0:
            c = np.zeros((p, n))
        if b.shape != (n, m):
            raise ValueError(f"state space B: expected shape {(n, m)}, got {b.shape}")
        if c.shape != (p, n):
            raise ValueError(f"state space C: expected shape {(p, n)}, got {c.shape}")
        for name, val in zip("ABCD", (a, b, c, d), strict=True):
            object.__setattr__(self, name, val)

    @classmethod
    def from_tf(cls, num, den) -> StateSpace:
        """SISO realisation of ``num(z)/den(z)`` (descending powers of ``z``, causal)."""
        num = np.trim_zeros(np.atleast_1d(np.asarray(num, dtype=float)), "f")
        den = np.trim_zeros(np.atleast_1d(np.asarray(den, dtype=float)), "f")
        if den.size == 0:
            raise ValueError("transfer function den: expected a non-zero polynomial")
        if num.size == 0:
            num = np.zeros(1)
        if num.size > den.size:
            raise ValueError(
                f"transfer function: expected a causal system (deg num <= deg den), "
                f"got deg num = {num.size - 1} > deg den = {den.size - 1}"
            )
        if den.size == 1:
            return cls(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)),
                       np.array([[num[-1] / den[0]]]))
        a, b, c, d = signal.tf2ss(num, den)
        return cls(a, b, c, d)

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(n_states, n_inputs, n_outputs)``."""
        return self.A.shape[0], self.B.shape[1], self.C.shape[0]

    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A``."""
        return np.linalg.eigvals(self.A) if self.A.size else np.zeros(0, complex)

    def frequency_response(self, omega) -> np.ndarray:
        """``C (e^{j omega} I - A)^{-1} B + D`` on a grid, shape ``(len(omega), p, m)``.

        Infinite at a pole that lies exactly on the grid (e.g. an integrator at 0).
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        n, m, p = self.shape
        out = np.empty((omega.size, p, m), dtype=complex)
        if n == 0:
            out[:] = self.D
            return out
        eye = np.eye(n)
        for lo in range(0, omega.size, _CHUNK):
            z = np.exp(1j * omega[lo:lo + _CHUNK])
            mats = z[:, None, None] * eye - self.A
            try:
                x = np.linalg.solve(mats, np.broadcast_to(self.B, (z.size, n, m)))
                out[lo:lo + _CHUNK] = self.C @ x + self.D
            except np.linalg.LinAlgError:  # a pole on the grid: infinite response there
                for i, mat in enumerate(mats):
                    try:
                        out[lo + i] = self.C @ np.linalg.solve(mat, self.B) + self.D
                    except np.linalg.LinAlgError:
                        out[lo + i] = np.inf
        return out


def as_state_space(sys, *, name: str = "system") -> StateSpace:
    """Convert a discrete SISO/MIMO system description to :class:`StateSpace`.

    Parameters
    ----------
    sys : object
        One of: a :class:`StateSpace`; a tuple ``(A, B, C, D)``; a tuple
        ``(num, den)`` in descending powers of ``z``; an object with ``num`` and
        ``den`` attributes in descending powers of ``z`` (``synth.lti.DiscreteTF``);
        a python-control ``StateSpace``/``TransferFunction`` (discrete, SISO);
        a ``scipy.signal`` discrete LTI object.
    name : str
        Used in error messages ("plant", "controller", ...).

    Returns
    -------
    StateSpace

    Examples
    --------
    >>> as_state_space(([1.0], [1.0, -0.5]), name="plant").shape
    (1, 1, 1)
    """
    if isinstance(sys, StateSpace):
        return sys
    try:
        import control  # noqa: PLC0415 - optional at import time

        if isinstance(sys, control.StateSpace):
            if not sys.isdtime(strict=True):
                raise ValueError(f"{name}: expected a discrete-time system, got continuous time")
            return StateSpace(sys.A, sys.B, sys.C, sys.D)
        if isinstance(sys, control.TransferFunction):
            if not sys.isdtime(strict=True):
                raise ValueError(f"{name}: expected a discrete-time system, got continuous time")
            if sys.ninputs != 1 or sys.noutputs != 1:
                raise ValueError(f"{name}: expected a SISO transfer function")
            return StateSpace.from_tf(sys.num[0][0], sys.den[0][0])
    except ImportError:  # pragma: no cover - control is a dependency
        pass
    if isinstance(sys, signal.dlti):
        s = sys.to_ss()
        return StateSpace(s.A, s.B, s.C, s.D)
    if isinstance(sys, signal.lti):
        raise ValueError(f"{name}: expected a discrete-time system, got a continuous scipy lti")
    if hasattr(sys, "num") and hasattr(sys, "den") and not isinstance(sys, tuple | list):
        if getattr(sys, "fs_hz", 1.0) is None:
            raise ValueError(f"{name}: expected a discrete-time system")
        if type(sys).__name__.startswith("Continuous"):
            raise ValueError(f"{name}: expected a discrete-time system, got {type(sys).__name__}")
        return StateSpace.from_tf(sys.num, sys.den)
    if isinstance(sys, tuple | list):
        if len(sys) == 4:
            return StateSpace(*sys)
        if len(sys) == 2:
            return StateSpace.from_tf(*sys)
        raise ValueError(
            f"{name}: expected (A, B, C, D) or (num, den), got a sequence of length {len(sys)}"
        )
    raise ValueError(f"{name}: cannot interpret {type(sys).__name__} as a discrete system")


def pi_state_space(kp: float, ki: float, fs_hz: float) -> StateSpace:
    """``C(z) = kp + ki Ts / (z - 1)`` (seed 000 Sec. II-B, seed 001 Sec. II-C).

    Examples
    --------
    >>> c = pi_state_space(0.1, 6000.0, 50e3)
    >>> round(float(c.C[0, 0] * c.B[0, 0]), 12), float(c.D[0, 0])
    (0.12, 0.1)
    """
    ts = 1.0 / fs_hz
    return StateSpace([[1.0]], [[1.0]], [[ki * ts]], [[kp]])


def _series(first: StateSpace, second: StateSpace) -> StateSpace:
    """``second ∘ first`` (SISO or conformable)."""
    n1, n2 = first.A.shape[0], second.A.shape[0]
    a = np.block([[first.A, np.zeros((n1, n2))], [second.B @ first.C, second.A]])
    b = np.vstack([first.B, second.B @ first.D])
    c = np.hstack([second.D @ first.C, second.C])
    d = second.D @ first.D
    return StateSpace(a, b, c, d)


def _append(s1: StateSpace, s2: StateSpace) -> StateSpace:
    """Block-diagonal: inputs and outputs stacked."""
    n1, n2 = s1.A.shape[0], s2.A.shape[0]
    a = np.block([[s1.A, np.zeros((n1, n2))], [np.zeros((n2, n1)), s2.A]])
    b = np.block([[s1.B, np.zeros((n1, s2.B.shape[1]))], [np.zeros((n2, s1.B.shape[1])), s2.B]])
    c = np.block([[s1.C, np.zeros((s1.C.shape[0], n2))], [np.zeros((s2.C.shape[0], n1)), s2.C]])
    d = np.block([[s1.D, np.zeros((s1.D.shape[0], s2.D.shape[1]))],
                  [np.zeros((s2.D.shape[0], s1.D.shape[1])), s2.D]])
    return StateSpace(a, b, c, d)


def _siso(sys, name) -> StateSpace:
    ss = as_state_space(sys, name=name)
    if ss.shape[1:] != (1, 1):
        raise ValueError(f"{name}: expected a SISO system, got {ss.shape[1]} inputs and "
                         f"{ss.shape[2]} outputs")
    return ss


def unity_feedback(controller) -> StateSpace:
    """Two-input controller ``[r_c, y] -> C (r_c - y)`` from a SISO ``C``.

    Examples
    --------
    >>> k = unity_feedback(pi_state_space(0.1, 6000.0, 50e3))
    >>> k.shape, k.D.tolist()
    ((1, 2, 1), [[0.1, -0.1]])
    """
    c = _siso(controller, "controller")
    return StateSpace(c.A, np.hstack([c.B, -c.B]), c.C, np.hstack([c.D, -c.D]))


def two_degree_of_freedom(controller, *, reference_filter=None, feedback_filter=None):
    """Two-input controller ``u = C (F_r r_c - F_y y)``.

    Parameters
    ----------
    controller : system
        SISO ``C``.
    reference_filter, feedback_filter : system, optional
        SISO ``F_r`` and ``F_y`` (identity when omitted) -- e.g. seed 003's
        anti-aliasing/reconstruction filters in the feedback path.

    Returns
    -------
    StateSpace
        Inputs ``[r_c, y]``, output ``u``.

    Examples
    --------
    >>> k = two_degree_of_freedom(pi_state_space(0.1, 6000.0, 50e3),
    ...                           feedback_filter=([0.5], [1.0, -0.5]))
    >>> k.shape
    (2, 2, 1)
    """
    c = _siso(controller, "controller")
    one = StateSpace(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]])
    fr = _siso(reference_filter, "reference_filter") if reference_filter is not None else one
    fy = _siso(feedback_filter, "feedback_filter") if feedback_filter is not None else one
    neg = StateSpace(fy.A, fy.B, -fy.C, -fy.D)
    both = _append(fr, neg)  # [r_c, y] -> [F_r r_c, -F_y y]
    summed = StateSpace(both.A, both.B, both.C.sum(axis=0, keepdims=True),
                        both.D.sum(axis=0, keepdims=True))
    return _series(summed, c)


# --------------------------------------------------------------------------------------------
# RC stages
# --------------------------------------------------------------------------------------------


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
      the internal model ``1/(1 - q z^-N)`` of RC (seed 000 Fig. 1), seed 001's
      ``1/(1 - beta z^-N)`` with a time-varying ``beta`` (seed 001 Sec. III-C), and
      seed 003's ``1/(1 - Q e^{-tau s})`` with an IIR ``Q`` (seed 003 eq. 6).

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

    Examples
    --------
    Seed 001's ``1/(1 - beta z^-N)`` with N = 100, beta = 0.9:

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

    # convenience constructors -------------------------------------------------------------
    @classmethod
    def filter(cls, b=(1.0,), a=(1.0,), *, delay: int = 0, gain=1.0) -> Stage:
        """A ``"filter"`` stage (see class docstring)."""
        return cls("filter", b, a, delay=delay, gain=gain)

    @classmethod
    def loop(cls, b=(1.0,), a=(1.0,), *, delay: int, gain=1.0) -> Stage:
        """A ``"loop"`` stage (see class docstring)."""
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
        """``1 / frequency_response``, computed without dividing for a loop (``1 - h``)."""
        h = self._open(omega, gain)
        if self.kind == "loop":
            return 1.0 - h
        with np.errstate(divide="ignore", invalid="ignore"):
            return 1.0 / h

    def state_space(self, *, gain: float | None = None) -> StateSpace:
        """A realisation with the final (or given) gain; ``D + len(b) - 1`` + ``len(a) - 1`` states.

        Intended for pole checks (:meth:`PluginLoop.poles`), not for simulation.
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


def _as_chain(stages, name: str) -> tuple[Stage, ...]:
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
    for s in _as_chain(stages, "stages"):
        h = h * s.frequency_response(omega)
    return h


def _chain_state_space(stages) -> StateSpace:
    out = StateSpace(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]])
    for s in stages:
        out = _series(out, s.state_space())
    return out


# --------------------------------------------------------------------------------------------
# the loop
# --------------------------------------------------------------------------------------------


class PluginLoop:
    """A plug-in RC closed loop (see the module docstring for the block diagram).

    Parameters
    ----------
    plant : system
        Discrete SISO plant ``P`` with ``D == 0`` (any form :func:`as_state_space` reads).
    controller : system
        Two-input ``[r_c, y_m] -> u`` state space, or a SISO ``C`` which is read as
        unity feedback (:func:`unity_feedback`).
    rc : Stage or sequence of Stage, optional
        The RC path ``L``.  Empty / None: no RC (``u_rc = 0``).
    inject : {"reference", "plant_input"}, default "reference"
        Where ``u_rc`` enters the loop.
    rc_input : Stage or sequence of Stage, optional
        Chain ``E`` on the error in front of ``L`` (identity when empty).
    rc_feedback : Stage or sequence of Stage, optional
        Chain ``M`` from the total plant input ``u_t`` into the RC input;
        must be strictly causal (its first stage a ``filter`` with ``D >= 1``).
        None: disconnected.
    fs_hz : float, optional
        Sampling rate, for :meth:`omega` and reports.

    Notes
    -----
    With ``K_r, K_y`` the controller's responses to ``r_c`` and ``y``, ``G = K_r``
    for reference injection and ``G = 1`` for plant-input injection, solving the
    loop equations ``e = r - P u_t``, ``u_t = K_r r + K_y P u_t + G L (E e + M u_t)``
    gives the sensitivity ``e/r``

    .. math::  S = \\frac{1 - P (K_r + K_y) - G L M}{1 - P K_y + G L (E P - M)} .

    Special cases: unity feedback (``K_r = C = -K_y``), reference injection,
    ``E = 1``, ``M = 0``: ``S = 1/(1 + P C (1 + L))`` (seed 000 Fig. 1); plant-input
    injection, ``E = P_ZPET``, ``M = z^-m``, ``L = Q``:
    ``S = (1 - z^-m Q)/(1 + P C + (P P_ZPET - z^-m) Q)`` (seed 001 eq. 8, 13).
    Without RC (``L = 0``): ``S_0 = (1 - P (K_r + K_y))/(1 - P K_y)``.

    Examples
    --------
    >>> import numpy as np
    >>> loop = PluginLoop(([0.5], [1.0, -0.5]), pi_state_space(0.1, 6000.0, 50e3),
    ...                   rc=[Stage.loop([0.25, 0.5, 0.25], delay=49, gain=1.0),
    ...                       Stage.filter(gain=0.5)], fs_hz=50e3)
    >>> loop.is_stable()
    True
    >>> w = 2 * np.pi * 1000.0 / 50e3 * np.array([1.0, 1.5])  # a harmonic and a midpoint
    >>> bool(abs(loop.sensitivity(w)[0]) < abs(loop.baseline_sensitivity(w)[0]))
    True
    """

    INJECT = ("reference", "plant_input")

    def __init__(self, plant, controller, rc=(), *, inject: str = "reference", rc_input=(),
                 rc_feedback=None, fs_hz: float | None = None):
        p = as_state_space(plant, name="plant")
        if p.shape[1:] != (1, 1):
            raise ValueError(f"plant: expected a SISO system, got {p.shape[1]} inputs and "
                             f"{p.shape[2]} outputs")
        if p.D[0, 0] != 0.0:
            raise ValueError(
                f"plant: expected a strictly proper plant (D == 0), got D = {p.D[0, 0]:g}; "
                "a direct feedthrough would make the loop algebraic"
            )
        k = as_state_space(controller, name="controller")
        if k.shape[1:] == (1, 1):
            k = unity_feedback(k)
        if k.shape[1:] != (2, 1):
            raise ValueError(
                f"controller: expected 2 inputs [r_c, y] and 1 output, got {k.shape[1]} inputs "
                f"and {k.shape[2]} outputs"
            )
        if inject not in self.INJECT:
            raise ValueError(f"inject: expected one of {self.INJECT}, got {inject!r}")
        self.plant = p
        self.controller = k
        self.rc = _as_chain(rc, "rc")
        self.rc_input = _as_chain(rc_input, "rc_input")
        self.rc_feedback = None if rc_feedback is None else _as_chain(rc_feedback, "rc_feedback")
        if self.rc_feedback is not None:
            if len(self.rc_feedback) == 0:
                raise ValueError("rc_feedback: expected at least one Stage (None disconnects it); "
                                 "an empty chain is an algebraic loop")
            first = self.rc_feedback[0]
            if first.kind != "filter" or first.delay < 1:
                raise ValueError(
                    f"rc_feedback[0]: expected a 'filter' stage with delay D >= 1 (strictly "
                    f"causal feedback of u_t), got kind={first.kind!r}, D={first.delay}"
                )
        if fs_hz is not None and not (np.isfinite(fs_hz) and fs_hz > 0):
            raise ValueError(f"fs_hz: expected a positive sampling rate, got {fs_hz}")
        self.inject = inject
        self.fs_hz = None if fs_hz is None else float(fs_hz)

    # ---------------------------------------------------------------------------------------
    def __repr__(self) -> str:
        return (f"PluginLoop(plant {self.plant.shape[0]} states, controller "
                f"{self.controller.shape[0]} states, rc={len(self.rc)} stages, "
                f"inject={self.inject!r})")

    @property
    def has_rc(self) -> bool:
        return len(self.rc) > 0

    def without_rc(self) -> PluginLoop:
        """The baseline loop (same plant and controller, no RC path)."""
        return PluginLoop(self.plant, self.controller, fs_hz=self.fs_hz)

    def omega(self, f_hz) -> np.ndarray:
        """``2 pi f / fs`` in rad/sample (needs ``fs_hz``)."""
        if self.fs_hz is None:
            raise ValueError("fs_hz: this loop was built without fs_hz; pass fs_hz=... to use Hz")
        return 2.0 * np.pi * np.asarray(f_hz, dtype=float) / self.fs_hz

    # frequency responses -------------------------------------------------------------------
    def plant_response(self, omega) -> np.ndarray:
        """``P(e^{j omega})``."""
        return self.plant.frequency_response(omega)[:, 0, 0]

    def controller_response(self, omega) -> tuple[np.ndarray, np.ndarray]:
        """``(K_r, K_y)`` on the grid."""
        h = self.controller.frequency_response(omega)
        return h[:, 0, 0], h[:, 0, 1]

    def rc_response(self, omega) -> np.ndarray:
        """``L(e^{j omega})``, the product of the RC stages (0 when there is no RC)."""
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        if not self.has_rc:
            return np.zeros(omega.shape, dtype=complex)
        return chain_response(self.rc, omega)

    def baseline_responses(self, omega) -> dict[str, np.ndarray]:
        """Responses of the stable baseline loop (no RC) from ``[r_c, d_u]`` to ``[y, u_t]``.

        ``d_u`` is a signal added at the plant input.  Keys: ``"T0"`` (``y/r_c``),
        ``"U0"`` (``u_t/r_c``), ``"Pd"`` (``y/d_u``), ``"Su"`` (``u_t/d_u``) and
        ``"S0" = 1 - T0``.  Computed from the closed-loop state space, so an
        integrator in the controller gives no singularity at ``omega = 0``.
        """
        h = self.baseline_state_space().frequency_response(omega)
        t0 = h[:, 0, 0]
        return {"T0": t0, "U0": h[:, 1, 0], "Pd": h[:, 0, 1], "Su": h[:, 1, 1], "S0": 1.0 - t0}

    def _rc_inverse(self, omega) -> np.ndarray:
        """``1/L`` stage by stage (a loop stage inverts without a division)."""
        inv = np.ones(omega.shape, dtype=complex)
        with np.errstate(invalid="ignore"):
            for st in self.rc:
                inv = inv * st.inverse_response(omega)
        return inv

    def sensitivity(self, omega) -> np.ndarray:
        """``S = e/r`` including the RC path (see the class Notes).

        Evaluated as ``S = S0 - Y_w (E S0 + M U0) / (1/L + E Y_w - M U_w)`` with
        the stable baseline responses (:meth:`baseline_responses`), ``(Y_w, U_w) =
        (T0, U0)`` for reference injection and ``(Pd, Su)`` for plant-input
        injection: algebraically the formula of the Notes, but finite where the
        controller or the internal model has a pole on the unit circle.
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        b = self.baseline_responses(omega)
        if not self.has_rc:
            return b["S0"]
        yw, uw = (b["T0"], b["U0"]) if self.inject == "reference" else (b["Pd"], b["Su"])
        e = chain_response(self.rc_input, omega)
        m = (np.zeros(omega.shape, dtype=complex) if self.rc_feedback is None
             else chain_response(self.rc_feedback, omega))
        inv_l = self._rc_inverse(omega)
        with np.errstate(divide="ignore", invalid="ignore"):
            corr = yw * (e * b["S0"] + m * b["U0"]) / (inv_l + e * yw - m * uw)
        corr = np.where(np.isfinite(inv_l), corr, 0.0)  # L = 0 there: no RC action
        return b["S0"] - corr

    def baseline_sensitivity(self, omega) -> np.ndarray:
        """``S_0 = (1 - P (K_r + K_y)) / (1 - P K_y)``: the loop without RC."""
        return self.baseline_responses(omega)["S0"]

    def complementary(self, omega) -> np.ndarray:
        """``T = y/r = 1 - S`` including RC (seed 001 eq. 13)."""
        return 1.0 - self.sensitivity(omega)

    def baseline_complementary(self, omega) -> np.ndarray:
        """``T_0 = y/r = 1 - S_0``; for unity feedback ``P C / (1 + P C)``."""
        return self.baseline_responses(omega)["T0"]

    # stability -----------------------------------------------------------------------------
    def baseline_state_space(self) -> StateSpace:
        """Closed loop without RC: inputs ``[r_c, d_u]``, outputs ``[y, u_t]``.

        ``d_u`` is added at the plant input (``u_t = u + d_u``); states ``[x_P, x_K]``.
        """
        p, k = self.plant, self.controller
        ap, bp, cp = p.A, p.B, p.C
        ac, bc, cc, dc = k.A, k.B, k.C, k.D
        nc = ac.shape[0]
        bcr, bcy = bc[:, :1], bc[:, 1:]
        dr, dy = dc[0, 0], dc[0, 1]
        a = np.block([[ap + bp * dy @ cp, bp @ cc], [bcy @ cp, ac]])
        b = np.block([[bp * dr, bp], [bcr, np.zeros((nc, 1))]])
        c = np.block([[cp, np.zeros((1, nc))], [dy * cp, cc]])
        d = np.array([[0.0, 0.0], [dr, 1.0]])
        return StateSpace(a, b, c, d)

    def baseline_poles(self) -> np.ndarray:
        """Closed-loop poles of the loop without RC."""
        return self.baseline_state_space().poles()

    def poles(self) -> np.ndarray:
        """Closed-loop poles including the RC path, at the stages' final gains.

        The state dimension grows with the delays (a shift register per sample
        of delay): fine for ``N`` up to a few thousand.
        """
        if not self.has_rc:
            return self.baseline_poles()
        return self.state_space().poles()

    def state_space(self) -> StateSpace:
        """The full linear closed loop at the stages' final gains (hysteresis = identity).

        Inputs ``[r, d_in, noise]``, outputs ``[e, u_t]`` (``e = r - y``, the true
        error); states ``[x_P, x_K, x_RC]``.  Its ``e/r`` response equals
        :meth:`sensitivity`.
        """
        p, k = self.plant, self.controller
        lss = _chain_state_space(self.rc) if self.has_rc else StateSpace(
            np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[0.0]])
        ess = _chain_state_space(self.rc_input)
        mss = (None if self.rc_feedback is None else _chain_state_space(self.rc_feedback))
        if mss is None:
            mss = StateSpace(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[0.0]])
        em = _append(ess, mss)  # [e_m, u_t] -> [E e_m, M u_t]
        em = StateSpace(em.A, em.B, em.C.sum(axis=0, keepdims=True),
                        em.D.sum(axis=0, keepdims=True))
        rcb = _series(em, lss)  # RC block: [e_m, u_t] -> u_rc
        if rcb.D[0, 1] != 0.0:
            raise ValueError("rc_feedback: the RC path has a direct feedthrough from u_t")
        rho = 1.0 if self.inject == "reference" else 0.0
        np_, nk, nr = p.A.shape[0], k.A.shape[0], rcb.A.shape[0]
        n = np_ + nk + nr
        ix_p, ix_k, ix_r = slice(0, np_), slice(np_, np_ + nk), slice(np_ + nk, n)

        # every signal is (coefficients on the states, coefficients on [r, d_in, noise])
        def sig():
            return np.zeros(n), np.zeros(3)

        y_x, y_i = sig()
        y_x[ix_p] = p.C[0]
        ym_x, ym_i = y_x.copy(), y_i + np.array([0.0, 0.0, 1.0])
        em_x, em_i = -ym_x, np.array([1.0, 0.0, 0.0]) - ym_i
        e_x, e_i = -y_x, np.array([1.0, 0.0, 0.0])
        urc_x, urc_i = rcb.D[0, 0] * em_x, rcb.D[0, 0] * em_i
        urc_x[ix_r] += rcb.C[0]
        rc_x, rc_i = rho * urc_x, np.array([1.0, 0.0, 0.0]) + rho * urc_i
        dr, dy = k.D[0, 0], k.D[0, 1]
        u_x, u_i = dr * rc_x + dy * ym_x, dr * rc_i + dy * ym_i
        u_x[ix_k] += k.C[0]
        ut_x, ut_i = u_x + (1 - rho) * urc_x, u_i + (1 - rho) * urc_i
        v_x, v_i = ut_x, ut_i + np.array([0.0, 1.0, 0.0])
        a = np.zeros((n, n))
        b = np.zeros((n, 3))
        a[ix_p, ix_p] += p.A
        a[ix_p] += np.outer(p.B[:, 0], v_x)
        b[ix_p] += np.outer(p.B[:, 0], v_i)
        a[ix_k, ix_k] += k.A
        a[ix_k] += np.outer(k.B[:, 0], rc_x) + np.outer(k.B[:, 1], ym_x)
        b[ix_k] += np.outer(k.B[:, 0], rc_i) + np.outer(k.B[:, 1], ym_i)
        a[ix_r, ix_r] += rcb.A
        a[ix_r] += np.outer(rcb.B[:, 0], em_x) + np.outer(rcb.B[:, 1], ut_x)
        b[ix_r] += np.outer(rcb.B[:, 0], em_i) + np.outer(rcb.B[:, 1], ut_i)
        return StateSpace(a, b, np.vstack([e_x, ut_x]), np.vstack([e_i, ut_i]))

    def is_stable(self, *, include_rc: bool = False, tol: float = 1e-9) -> bool:
        """All closed-loop poles strictly inside the unit circle (``|z| < 1 - tol``).

        ``include_rc=False`` checks the baseline loop (the assumption of seed 000
        and seed 001 Theorem 1); ``include_rc=True`` the full loop at final gains
        (:meth:`state_space`).

        Notes
        -----
        With ``include_rc=True`` a pole on or outside the circle is ignored when
        it is a *hidden* mode (PBH test: uncontrollable from ``[r, d_in, noise]``
        or unobservable in ``[e, u_t]``).  Typical case: the controller's
        integrator and an internal model with unit DC gain both integrate the
        same error at plant-input injection, so one combination of the two sits
        at ``z = 1`` for ever without being excited or seen.
        """
        if not include_rc or not self.has_rc:
            poles = self.baseline_poles()
            return bool(poles.size == 0 or np.max(np.abs(poles)) < 1.0 - tol)
        return not self.unstable_modes(tol=tol).size

    def unstable_modes(self, *, tol: float = 1e-9) -> np.ndarray:
        """Poles of the full loop with ``|z| >= 1 - tol`` that are not hidden modes."""
        ss = self.state_space()
        poles = ss.poles()
        bad = []
        n = ss.A.shape[0]
        scale = max(1.0, np.linalg.norm(ss.A, 2))
        for lam in poles[np.abs(poles) >= 1.0 - tol]:
            ai = ss.A - lam * np.eye(n)
            s_c = np.linalg.svd(np.hstack([ai, ss.B]), compute_uv=False)[-1]
            s_o = np.linalg.svd(np.vstack([ai, ss.C]), compute_uv=False)[-1]
            if min(s_c, s_o) > 1e-8 * scale:
                bad.append(lam)
        return np.array(bad, dtype=complex)

    stable = is_stable
