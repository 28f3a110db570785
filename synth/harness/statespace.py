"""Discrete state-space algebra for the closed-loop harness.

:class:`StateSpace` (``x(k+1) = A x + B u``, ``y = C x + D u``), the conversion
:func:`as_state_space` from the system descriptions the harness accepts, the PI
controller :func:`pi_state_space`, and the two-input controllers ``[r_c, y] -> u``
of a :class:`~synth.harness.plugin_loop.PluginLoop` (:func:`unity_feedback`,
:func:`two_degree_of_freedom`).  Frequencies are ``omega`` in rad/sample.
"""

from __future__ import annotations

import importlib
import sys as _sys
from dataclasses import dataclass

import numpy as np

__all__ = [
    "StateSpace",
    "as_state_space",
    "pi_state_space",
    "two_degree_of_freedom",
    "unity_feedback",
]

_CHUNK = 2048  # frequency points per batched solve in StateSpace.frequency_response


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
    >>> ss = StateSpace.from_tf([0.1, 0.02], [1.0, -1.0])   # PI of C.-X. Li et al. (2015), 50 kHz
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
        """SISO realisation of ``num(z)/den(z)`` (descending powers of ``z``, causal).

        Parameters
        ----------
        num, den : array_like
            Coefficients in descending powers of ``z`` (``deg num <= deg den``).
        """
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
        from scipy import signal  # lazy: scipy.signal costs ~0.8 s to import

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

        Parameters
        ----------
        omega : array_like
            Frequencies (rad/sample).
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


def _imported(name: str):
    """The module ``name`` if it has been imported, else None (without importing it).

    ``sys.modules`` holds a module from the moment its import starts: while another thread
    still runs its body it is half initialised (``partially initialized module 'scipy.signal'
    has no attribute 'dlti'``).  ``importlib.import_module`` of a module in ``sys.modules``
    waits for that import to finish (the module's import lock) and then returns it whole.
    """
    if name not in _sys.modules:
        return None
    return importlib.import_module(name)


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
    # a python-control or scipy.signal object exists only once its module is imported:
    # look them up rather than import them (~0.8 s for scipy.signal)
    control = _imported("control")
    if control is not None:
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
    signal = _imported("scipy.signal")
    if signal is not None:
        if isinstance(sys, signal.dlti):
            s = sys.to_ss()
            return StateSpace(s.A, s.B, s.C, s.D)
        if isinstance(sys, signal.lti):
            raise ValueError(f"{name}: expected a discrete-time system, got a continuous scipy "
                             "lti")
    if hasattr(sys, "num") and hasattr(sys, "den") and not isinstance(sys, tuple | list):
        if getattr(sys, "fs_hz", 1.0) is None:
            raise ValueError(f"{name}: expected a discrete-time system")
        if type(sys).__name__.startswith("Continuous"):
            raise ValueError(f"{name}: expected a discrete-time system, got {type(sys).__name__}")
        if getattr(sys, "factors", None) is not None:  # a cascade of sections, not companion
            return StateSpace(*sys.to_ss())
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
    """``C(z) = kp + ki Ts / (z - 1)`` (Li et al. [1]_ Sec. II-B, C.-X. Li et al. (2015) [2]_
    Sec. II-C).

    Parameters
    ----------
    kp : float
        Proportional gain.
    ki : float
        Integral gain (1/s).
    fs_hz : float
        Sampling rate (Hz), ``Ts = 1/fs_hz``.

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
       stages for high-speed scanning using low-pass FIR variable fractional delay filter",
       IEEE/ASME Transactions on Mechatronics.
    .. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
       stage using modified repetitive control", IEEE Transactions on Automation Science and
       Engineering, 2015.

    Examples
    --------
    >>> c = pi_state_space(0.1, 6000.0, 50e3)
    >>> round(float(c.C[0, 0] * c.B[0, 0]), 12), float(c.D[0, 0])
    (0.12, 0.1)
    """
    ts = 1.0 / fs_hz
    return StateSpace([[1.0]], [[1.0]], [[ki * ts]], [[kp]])


def series(first: StateSpace, second: StateSpace) -> StateSpace:
    """``second ∘ first`` (SISO or conformable)."""
    n1, n2 = first.A.shape[0], second.A.shape[0]
    a = np.block([[first.A, np.zeros((n1, n2))], [second.B @ first.C, second.A]])
    b = np.vstack([first.B, second.B @ first.D])
    c = np.hstack([second.D @ first.C, second.C])
    d = second.D @ first.D
    return StateSpace(a, b, c, d)


def append_blocks(s1: StateSpace, s2: StateSpace) -> StateSpace:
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

    Parameters
    ----------
    controller : system
        SISO ``C`` (any form :func:`as_state_space` reads).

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
        SISO ``F_r`` and ``F_y`` (identity when omitted) -- e.g. the
        anti-aliasing/reconstruction filters of Eielsen et al. [1]_ in the feedback path.

    Returns
    -------
    StateSpace
        Inputs ``[r_c, y]``, output ``u``.

    References
    ----------
    .. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust repetitive
       control: application in nanopositioning".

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
    both = append_blocks(fr, neg)  # [r_c, y] -> [F_r r_c, -F_y y]
    summed = StateSpace(both.A, both.B, both.C.sum(axis=0, keepdims=True),
                        both.D.sum(axis=0, keepdims=True))
    return series(summed, c)
