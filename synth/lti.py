"""Linear time-invariant building blocks: plants, frequency responses, Butterworth.

Discrete-time systems are rational functions of ``z`` with polynomial
coefficients in *descending* powers of ``z`` (the convention of
:func:`numpy.polyval`, :func:`scipy.signal.freqz_zpk` and python-control).
Frequency responses are evaluated on grids: ``omega`` in rad/sample for
discrete time, ``omega_rad_s`` for continuous time.

A system built from factors (:meth:`DiscreteTF.from_zpk`, :meth:`DiscreteTF.from_factors`,
:func:`butterworth`, a product or closed loop of factored systems, a ZOH sampling) keeps
its zeros, poles and gain (``factors``) and computes its poles, zeros, responses and
realisations from them (:mod:`synth.factored`); ``num``/``den`` are then derived, for
display and export.  High-rate loops need this: their poles crowd ``z = 1``.

Long delays never appear here as polynomials (python-control issue #344:
``z^-N`` transfer functions with large ``N`` hang or lose accuracy).  On a
grid a delay of ``N`` samples is the factor ``exp(-1j * omega * N)``, see
:func:`delay_response`; in time it is a ring buffer (:mod:`synth.harness`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import factored
from .errors import ProblemError

__all__ = [
    "DiscreteTF",
    "ContinuousTF",
    "as_system",
    "butterworth",
    "delay_response",
    "feedback",
    "fir_response",
    "pi_controller",
    "require_stable_loop",
    "zero_phase_taps",
]


def _poly(c, name: str) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(c, dtype=float))
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name}: expected a non-empty 1-D coefficient list, "
                         f"got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite coefficients, got {arr.tolist()}")
    nz = np.flatnonzero(arr)
    if nz.size == 0:
        if name == "den":
            raise ValueError("den: expected a non-zero polynomial, got all zeros")
        return np.zeros(1)
    return arr[nz[0]:]


def delay_response(omega, n) -> np.ndarray:
    """Frequency response of a delay of ``n`` samples, ``exp(-1j*omega*n)``.

    ``n`` may be fractional (the ideal fractional delay of seed 000 eq. 1).

    Examples
    --------
    >>> import numpy as np
    >>> np.round(delay_response(np.array([0.0, np.pi]), 3), 12)
    array([ 1.+0.j, -1.-0.j])
    """
    return np.exp(-1j * np.asarray(omega, dtype=float) * n)


def fir_response(taps, omega, *, first_index: int = 0) -> np.ndarray:
    """Frequency response of FIR taps, ``H(w) = sum_k taps[..., k] e^{-j w (k + first_index)}``.

    The one FIR response of the toolkit: a causal filter (``first_index = 0``), a
    non-causal one whose first tap multiplies ``z^-first_index`` (seed 000's ``F(z)``
    with ``n = n1 ..``), a symmetric zero-phase filter (:func:`zero_phase_taps`,
    ``first_index = -M``), or a MIMO FIR (taps ``[out][in][k]``).  Computed as one
    matrix product of the ``(len(omega), n_taps)`` exponential matrix with the taps.

    Parameters
    ----------
    taps : array_like
        Real or complex taps of any shape; the last axis is the tap index ``k``.
    omega : array_like
        Frequencies in rad/sample (a scalar counts as one frequency).
    first_index : int, default 0
        Power of ``z^-1`` that multiplies ``taps[..., 0]``.

    Returns
    -------
    ndarray (complex)
        Shape ``(len(omega), *taps.shape[:-1])``.

    Raises
    ------
    ValueError
        Empty or non-finite taps, ``omega`` not 1-D and finite, non-integer ``first_index``.

    Notes
    -----
    A symmetric FIR ``taps[k] = taps[2M - k]`` with ``first_index = -M`` has the real
    response ``h_M + 2 sum_{k>=1} h_{M+k} cos(k w)``; the imaginary part of the result is
    rounding only (~1e-16 times the taps' sum of moduli).

    Examples
    --------
    A two-tap average, causal:

    >>> import numpy as np
    >>> np.round(fir_response([0.5, 0.5], [0.0, np.pi / 2, np.pi]), 12) + 0.0  # no -0
    array([1. +0.j , 0.5-0.5j, 0. +0.j ])

    With ``first_index=-1`` the same taps are ``(z + 1)/2``, ``e^{jw}`` times the causal
    response:

    >>> np.round(fir_response([0.5, 0.5], [np.pi / 2], first_index=-1), 12)
    array([0.5+0.5j])

    MIMO taps ``[out][in][k]``:

    >>> fir_response(np.ones((2, 3, 4)), np.linspace(0, np.pi, 5)).shape
    (5, 2, 3)
    """
    t = np.asarray(taps)
    if not np.issubdtype(t.dtype, np.number) or t.dtype == np.bool_:
        raise ValueError(f"taps: expected numeric taps, got dtype {t.dtype}")
    if t.ndim == 0 or t.shape[-1] == 0:
        raise ValueError(f"taps: expected at least one tap along the last axis, got shape "
                         f"{t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError("taps: expected finite values")
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    if w.ndim != 1 or not np.all(np.isfinite(w)):
        raise ValueError(f"omega: expected a finite 1-D grid (rad/sample), got shape {w.shape}")
    if isinstance(first_index, bool) or not isinstance(first_index, int | np.integer):
        raise ValueError(f"first_index: expected an integer, got {first_index!r}")
    n = t.shape[-1]
    k = np.arange(n, dtype=float) + float(first_index)
    e = np.exp(-1j * np.outer(w, k))
    return (e @ t.reshape(-1, n).T).reshape((w.size, *t.shape[:-1]))


def zero_phase_taps(half_taps) -> np.ndarray:
    """Full symmetric taps ``[h_M, .., h_1, h_0, h_1, .., h_M]`` from ``[h_0, .., h_M]``.

    The half representation is the zero-phase filter
    ``q(e^{jw}) = h_0 + 2 sum_{k=1}^{M} h_k cos(k w)`` (seed 001 eq. 10), i.e.
    ``fir_response(zero_phase_taps(h), omega, first_index=-M)`` with
    ``M = len(h) - 1``; that response is real (:func:`fir_response`, Notes).  The
    causal version ``z^-M q`` is the same taps with ``first_index = 0``.

    Parameters
    ----------
    half_taps : array_like
        ``[h_0, h_1, .., h_M]`` along the last axis (leading axes are kept).

    Returns
    -------
    ndarray
        ``2M + 1`` taps along the last axis.

    Examples
    --------
    The low-pass ``(z^-1 + 2 + z)/4`` (seed 001 Sec. III-C), unity DC gain and a zero at
    Nyquist:

    >>> import numpy as np
    >>> h = zero_phase_taps([0.5, 0.25])
    >>> h.tolist()
    [0.25, 0.5, 0.25]
    >>> np.round(fir_response(h, [0.0, np.pi], first_index=-1).real, 12).tolist()
    [1.0, 0.0]
    """
    h = np.asarray(half_taps, dtype=float)
    if h.ndim == 0 or h.shape[-1] == 0:
        raise ValueError(f"half_taps: expected at least one tap [h_0, ...] along the last axis, "
                         f"got shape {h.shape}")
    return np.concatenate([h[..., :0:-1], h], axis=-1)


@dataclass(frozen=True)
class DiscreteTF:
    """Discrete-time SISO transfer function ``num(z)/den(z)``.

    Parameters
    ----------
    num, den : array_like
        Coefficients in descending powers of ``z``.
    fs_hz : float
        Sampling rate.

    Examples
    --------
    Seed 001's PI, ``C(z) = Kp + Ki Ts / (z - 1)`` with Kp = 0.1, Ki = 6000 at 50 kHz:

    >>> c = pi_controller(0.1, 6000.0, 50e3)
    >>> c.num, c.den
    (array([0.1 , 0.02]), array([ 1., -1.]))
    """

    num: np.ndarray
    den: np.ndarray
    fs_hz: float
    factors: tuple | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "num", _poly(self.num, "num"))
        object.__setattr__(self, "den", _poly(self.den, "den"))
        if not (np.isfinite(self.fs_hz) and self.fs_hz > 0):
            raise ValueError(f"fs_hz: expected a positive sampling rate, got {self.fs_hz}")

    @classmethod
    def from_zpk(cls, zeros, poles, gain, fs_hz) -> DiscreteTF:
        """``gain prod(z - z_i) / prod(z - p_i)``, kept in factored form.

        Examples
        --------
        >>> h = DiscreteTF.from_zpk([-1.0], [0.5, 0.25], 2.0, 1e3)
        >>> h.num.tolist(), h.den.tolist(), h.poles().tolist()
        ([2.0, 2.0], [1.0, -0.75, 0.125], [(0.5+0j), (0.25+0j)])
        """
        f = _factors(zeros, poles, gain)
        num, den = _expand(f)
        return cls(num, den, fs_hz, factors=f)

    def zpk(self) -> tuple:
        """``(zeros, poles, gain)``: the stored factors, or the roots of ``num``/``den``."""
        if self.factors is not None:
            return self.factors
        return _factors(self.zeros(), self.poles(), self.num[0] / self.den[0])

    @classmethod
    def from_factors(cls, gain, num_factors, den_factors, fs_hz, delay: int = 0) -> DiscreteTF:
        """Build ``gain * z^-delay * prod(num_factors) / prod(den_factors)`` (seed 000 eq. 26)."""
        zeros = [r for f in num_factors for r in _roots(f)]
        poles = [r for f in den_factors for r in _roots(f)] + [0.0] * int(delay)
        lead = np.prod([_poly(f, "num")[0] for f in num_factors] or [1.0]) / \
            np.prod([_poly(f, "den")[0] for f in den_factors] or [1.0])
        return cls.from_zpk(zeros, poles, float(gain) * lead, fs_hz)

    @property
    def ts(self) -> float:
        """Sampling period in seconds."""
        return 1.0 / self.fs_hz

    @property
    def relative_degree(self) -> int:
        """``deg(den) - deg(num)``; >= 0 for a causal system."""
        return len(self.den) - len(self.num)

    def poles(self) -> np.ndarray:
        if self.factors is not None:
            return self.factors[1].copy()
        return np.roots(self.den)

    def zeros(self) -> np.ndarray:
        if self.factors is not None:
            return self.factors[0].copy()
        return np.roots(self.num)

    def is_stable(self) -> bool:
        """All poles strictly inside the unit circle."""
        p = self.poles()
        return bool(p.size == 0 or np.max(np.abs(p)) < 1.0)

    @property
    def model(self) -> DiscreteTF:
        """The parametric model of this plant: itself (:class:`synth.plant.Plant`)."""
        return self

    @property
    def measurement(self) -> None:
        """``None``: a model, not measured data (:class:`synth.plant.Plant`)."""
        return None

    def frequency_response(self, omega) -> np.ndarray:
        """Complex response at ``z = exp(1j*omega)``, ``omega`` in rad/sample."""
        z = np.exp(1j * np.asarray(omega, dtype=float))
        if self.factors is not None:
            return factored.zpk_response(*self.factors, z)
        return np.polyval(self.num, z) / np.polyval(self.den, z)

    def dcgain(self) -> float:
        if self.factors is not None:
            return float(factored.zpk_response(*self.factors, np.array([1.0]))[0].real)
        return float(np.polyval(self.num, 1.0) / np.polyval(self.den, 1.0))

    def __mul__(self, other: DiscreteTF) -> DiscreteTF:
        _same_rate(self, other)
        if self.factors is not None or other.factors is not None:
            return DiscreteTF.from_zpk(*_product(self.zpk(), other.zpk()), self.fs_hz)
        return DiscreteTF(np.polymul(self.num, other.num), np.polymul(self.den, other.den),
                          self.fs_hz)

    def filter_coefficients(self) -> tuple[np.ndarray, np.ndarray, int]:
        """Causal ``(b, a, delay)`` in powers of ``z^-1`` with ``a[0] = 1``.

        ``H(z) = z^-delay * (b0 + b1 z^-1 + ...) / (1 + a1 z^-1 + ...)``; ``delay``
        is the relative degree.  Raises ``ValueError`` for an improper system.
        """
        if self.relative_degree < 0:
            raise ValueError(f"system is improper (relative degree {self.relative_degree})")
        a0 = self.den[0]
        return self.num / a0, self.den / a0, self.relative_degree

    def to_ss(self):
        """State-space matrices ``(A, B, C, D)``: a cascade of balanced sections for a factored
        system (:func:`synth.factored.cascade_state_space`), else controllable canonical form."""
        if self.factors is not None:
            if self.relative_degree < 0:
                raise ValueError(f"system is improper (relative degree {self.relative_degree})")
            return factored.cascade_state_space(*self.factors)
        b, a, d = self.filter_coefficients()
        num = np.concatenate([np.zeros(d), b])
        from scipy import signal  # lazy: scipy.signal costs ~0.8 s to import

        return signal.tf2ss(num, a)

    def to_control(self):
        """The python-control ``TransferFunction`` (for plotting and interop only)."""
        import control

        return control.tf(self.num, self.den, self.ts)


@dataclass(frozen=True)
class ContinuousTF:
    """Continuous-time SISO transfer function ``num(s)/den(s)`` (descending powers of s).

    Examples
    --------
    Seed 003's plant (Table 1), ``G(s) = b0 / (s^2 + a1 s + a0)``:

    >>> g = ContinuousTF([2.17e6], [1.0, 144.0, 1.96e7])
    >>> round(g.dcgain(), 4)
    0.1107
    """

    num: np.ndarray
    den: np.ndarray
    factors: tuple | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "num", _poly(self.num, "num"))
        object.__setattr__(self, "den", _poly(self.den, "den"))

    @classmethod
    def from_zpk(cls, zeros, poles, gain) -> ContinuousTF:
        """``gain prod(s - z_i) / prod(s - p_i)``, kept in factored form."""
        f = _factors(zeros, poles, gain)
        num, den = _expand(f)
        return cls(num, den, factors=f)

    def zpk(self) -> tuple:
        """``(zeros, poles, gain)``: the stored factors, or the roots of ``num``/``den``."""
        if self.factors is not None:
            return self.factors
        return _factors(np.roots(self.num), np.roots(self.den), self.num[0] / self.den[0])

    @property
    def relative_degree(self) -> int:
        return len(self.den) - len(self.num)

    def poles(self) -> np.ndarray:
        if self.factors is not None:
            return self.factors[1].copy()
        return np.roots(self.den)

    def is_stable(self) -> bool:
        p = self.poles()
        return bool(p.size == 0 or np.max(p.real) < 0.0)

    @property
    def fs_hz(self) -> None:
        """``None``: a continuous-time system (:class:`synth.plant.Plant`)."""
        return None

    @property
    def model(self) -> ContinuousTF:
        """The parametric model of this plant: itself (:class:`synth.plant.Plant`)."""
        return self

    @property
    def measurement(self) -> None:
        """``None``: a model, not measured data (:class:`synth.plant.Plant`)."""
        return None

    def frequency_response(self, omega_rad_s) -> np.ndarray:
        """Complex response at ``s = 1j*omega_rad_s``."""
        s = 1j * np.asarray(omega_rad_s, dtype=float)
        if self.factors is not None:
            return factored.zpk_response(*self.factors, s)
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    def dcgain(self) -> float:
        return float(self.num[-1] / self.den[-1]) if self.den[-1] != 0 else float("inf")

    def __mul__(self, other: ContinuousTF) -> ContinuousTF:
        if self.factors is not None or other.factors is not None:
            return ContinuousTF.from_zpk(*_product(self.zpk(), other.zpk()))
        return ContinuousTF(np.polymul(self.num, other.num), np.polymul(self.den, other.den))

    def discretize(self, fs_hz: float, method: str = "zoh") -> DiscreteTF:
        """Discretise at ``fs_hz``.

        ``"zoh"`` samples the factored system exactly (:func:`synth.factored.zoh_zpk`: the
        poles ``exp(p T_s)``, the zeros from the sampled cascade's delta-operator pencil), and
        returns a factored :class:`DiscreteTF`; any other ``method`` of
        :func:`scipy.signal.cont2discrete` goes through the polynomials.

        Examples
        --------
        Seed 003's plant (Table 1) at 100 kHz keeps its DC gain:

        >>> g = ContinuousTF([2.17e6], [1.0, 144.0, 1.96e7])
        >>> round(g.discretize(1e5).dcgain() / g.dcgain(), 12)
        1.0
        """
        if method == "zoh":
            return DiscreteTF.from_zpk(*factored.zoh_zpk(*self.zpk(), 1.0 / fs_hz), fs_hz)
        from scipy import signal  # lazy: scipy.signal costs ~0.8 s to import

        num, den, _ = signal.cont2discrete((self.num, self.den), 1.0 / fs_hz, method=method)
        return DiscreteTF(np.ravel(num), np.ravel(den), fs_hz)

    def to_control(self):
        import control

        return control.tf(self.num, self.den)


def _roots(f) -> np.ndarray:
    f = _poly(f, "factor")
    return np.roots(f) if f.size > 1 else np.zeros(0)


def _factors(zeros, poles, gain) -> tuple:
    """Normalised factors: conjugate-closed complex arrays (read-only) and a real gain."""
    z = factored.conjugate_closed(zeros)
    p = factored.conjugate_closed(poles)
    for a in (z, p):
        a.flags.writeable = False
    g = complex(gain)
    if abs(g.imag) > 1e-9 * max(abs(g), 1e-300):
        raise ValueError(f"gain: expected a real gain, got {gain}")
    return z, p, float(g.real)


def _expand(f) -> tuple[np.ndarray, np.ndarray]:
    """``num``/``den`` (descending) of factors: for display, export and polynomial users."""
    z, p, k = f
    num = k * (np.real(np.poly(z)) if z.size else np.ones(1))
    den = np.real(np.poly(p)) if p.size else np.ones(1)
    if k == 0.0:
        num = np.zeros(1)
    return num, den


def _product(a, b) -> tuple:
    return np.concatenate([a[0], b[0]]), np.concatenate([a[1], b[1]]), a[2] * b[2]


def _same_rate(a: DiscreteTF, b: DiscreteTF) -> None:
    if not np.isclose(a.fs_hz, b.fs_hz):
        raise ValueError(f"sampling rates differ: {a.fs_hz} Hz and {b.fs_hz} Hz")


def as_system(obj, *, fs_hz: float | None = None) -> DiscreteTF | ContinuousTF:
    """Accept a synth system or a python-control ``TransferFunction``.

    Examples
    --------
    >>> import control
    >>> as_system(control.tf([1.0], [1.0, -0.5], 1e-3)).fs_hz
    1000.0
    """
    if isinstance(obj, DiscreteTF | ContinuousTF):
        return obj
    try:
        import control
    except ImportError:  # pragma: no cover - control is a dependency
        control = None
    if control is not None and isinstance(obj, control.TransferFunction):
        if obj.ninputs != 1 or obj.noutputs != 1:
            raise ValueError(f"expected a SISO system, got {obj.noutputs}x{obj.ninputs}")
        num = np.asarray(obj.num[0][0], dtype=float)
        den = np.asarray(obj.den[0][0], dtype=float)
        if obj.dt in (None, 0):
            return ContinuousTF(num, den)
        dt = float(obj.dt) if obj.dt is not True else None
        if dt is None:
            if fs_hz is None:
                raise ValueError("a discrete TransferFunction with dt=True needs fs_hz")
            return DiscreteTF(num, den, fs_hz)
        return DiscreteTF(num, den, 1.0 / dt)
    raise TypeError(
        f"expected a DiscreteTF, ContinuousTF or control.TransferFunction, got {type(obj).__name__}"
    )


def pi_controller(kp: float, ki: float, fs_hz: float) -> DiscreteTF:
    """``C(z) = kp + ki*Ts/(z - 1)`` (seed 000 Fig. 1 / Table I; seed 001 Sec. III-C)."""
    ts = 1.0 / fs_hz
    return DiscreteTF([kp, ki * ts - kp], [1.0, -1.0], fs_hz)


def feedback(plant: DiscreteTF, controller: DiscreteTF) -> DiscreteTF:
    """Closed loop ``T = P C / (1 + P C)`` of a unity-feedback loop.

    Examples
    --------
    >>> p = DiscreteTF([0.5], [1.0, 0.0], 1.0)
    >>> feedback(p, DiscreteTF([1.0], [1.0], 1.0)).den
    array([1. , 0.5])
    """
    _same_rate(plant, controller)
    if plant.factors is not None or controller.factors is not None:
        # the closed loop's poles from its state space (the cascades of P and C), never as
        # the roots of den_P den_C + num_P num_C: at high rates those lose their digits
        zp, zc = plant.zpk(), controller.zpk()
        poles = factored.closed_loop_poles(zp, zc)
        zeros, _, gain = _product(zp, zc)
        rel = plant.relative_degree + controller.relative_degree
        if rel == 0:  # feedthrough: the leading coefficient is k/(1 + k)
            gain = gain / (1.0 + gain)
        return DiscreteTF.from_zpk(zeros, poles, gain, plant.fs_hz)
    num = np.polymul(plant.num, controller.num)
    den = np.polyadd(np.polymul(plant.den, controller.den), num)
    return DiscreteTF(num, den, plant.fs_hz)


def require_stable_loop(plant: DiscreteTF, controller: DiscreteTF, *, what: str = "baseline loop",
                        key: str | None = None):
    """Raise :class:`ProblemError` (naming ``key``) unless the unity-feedback loop is stable.

    Theorem 1 of seeds 000 and 001 assumes a stable baseline loop before any
    RC is plugged in; this is checked before every design.

    Returns
    -------
    float
        The largest closed-loop pole modulus (< 1).
    """
    t = feedback(plant, controller)
    rho = float(np.max(np.abs(t.poles())))
    if not rho < 1.0:
        raise ProblemError(
            f"the {what} is unstable: largest closed-loop pole modulus {rho:.6g} >= 1; "
            "RC can only be plugged into a stable loop (seed 000/001 Theorem 1)", key=key
        )
    return rho


def butterworth(order: int, cutoff_rad_s: float, *, dc_gain: float = 1.0) -> ContinuousTF:
    """Analog Butterworth low-pass of any order with a given DC gain.

    Parameters
    ----------
    order : int
        Filter order (>= 1).
    cutoff_rad_s : float
        -3 dB frequency in rad/s.
    dc_gain : float, optional
        Gain at s = 0 (seed 003 eq. 11: ``W_T`` has DC gain ``1/k_T``).

    Examples
    --------
    >>> import numpy as np
    >>> w = butterworth(2, 2 * np.pi * 1000)
    >>> round(float(abs(w.frequency_response([2 * np.pi * 1000])[0])), 4)
    0.7071
    """
    if int(order) != order or order < 1:
        raise ValueError(f"order: expected an integer >= 1, got {order!r}")
    if not (np.isfinite(cutoff_rad_s) and cutoff_rad_s > 0):
        raise ValueError(f"cutoff_rad_s: expected a positive frequency, got {cutoff_rad_s!r}")
    from scipy import signal  # lazy: scipy.signal costs ~0.8 s to import

    _, p, _ = signal.buttap(int(order))
    p = p * cutoff_rad_s
    return ContinuousTF.from_zpk([], p, dc_gain * float(np.prod(-p).real))
