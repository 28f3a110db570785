"""Discrete-time SISO transfer functions and the discrete PI controller."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import factored
from .polynomials import (
    coefficients,
    expand_factors,
    factor_roots,
    normalise_factors,
    product_factors,
)


@dataclass(frozen=True)
class DiscreteTF:
    """Discrete-time SISO transfer function ``num(z)/den(z)``.

    Parameters
    ----------
    num, den : array_like
        Coefficients in descending powers of ``z``.
    fs_hz : float
        Sampling rate.

    References
    ----------
    .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
       stage using modified repetitive control", IEEE Transactions on Automation Science and
       Engineering, 2015.

    Examples
    --------
    The PI of C.-X. Li et al. (2015) [1]_, ``C(z) = Kp + Ki Ts / (z - 1)`` with Kp = 0.1,
    Ki = 6000 at 50 kHz:

    >>> c = pi_controller(0.1, 6000.0, 50e3)
    >>> c.num, c.den
    (array([0.1 , 0.02]), array([ 1., -1.]))
    """

    num: np.ndarray
    den: np.ndarray
    fs_hz: float
    factors: tuple | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "num", coefficients(self.num, "num"))
        object.__setattr__(self, "den", coefficients(self.den, "den"))
        if not (np.isfinite(self.fs_hz) and self.fs_hz > 0):
            raise ValueError(f"fs_hz: expected a positive sampling rate, got {self.fs_hz}")

    @classmethod
    def from_zpk(cls, zeros, poles, gain, fs_hz) -> DiscreteTF:
        """``gain prod(z - z_i) / prod(z - p_i)``, kept in factored form.

        Parameters
        ----------
        zeros, poles : array_like
            Roots in the ``z`` plane (complex, conjugate-closed).
        gain : float
            Real gain ``k``.
        fs_hz : float
            Sampling rate (Hz).

        Examples
        --------
        >>> h = DiscreteTF.from_zpk([-1.0], [0.5, 0.25], 2.0, 1e3)
        >>> h.num.tolist(), h.den.tolist(), h.poles().tolist()
        ([2.0, 2.0], [1.0, -0.75, 0.125], [(0.5+0j), (0.25+0j)])
        """
        f = normalise_factors(zeros, poles, gain)
        num, den = expand_factors(f)
        return cls(num, den, fs_hz, factors=f)

    def zpk(self) -> tuple:
        """``(zeros, poles, gain)``: the stored factors, or the roots of ``num``/``den``."""
        if self.factors is not None:
            return self.factors
        return normalise_factors(self.zeros(), self.poles(), self.num[0] / self.den[0])

    @classmethod
    def from_factors(cls, gain, num_factors, den_factors, fs_hz, delay: int = 0) -> DiscreteTF:
        """Build ``gain * z^-delay * prod(num_factors) / prod(den_factors)`` (Li et al. [1]_
        eq. 26).

        Parameters
        ----------
        gain : float
            Multiplies the product of the factors.
        num_factors, den_factors : sequence of array_like
            Polynomial factors, each in descending powers of ``z``.
        fs_hz : float
            Sampling rate (Hz).
        delay : int, default 0
            Samples of pure delay (poles at ``z = 0``).

        References
        ----------
        .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
           nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
           delay filter", IEEE/ASME Transactions on Mechatronics.
        """
        zeros = [r for f in num_factors for r in factor_roots(f)]
        poles = [r for f in den_factors for r in factor_roots(f)] + [0.0] * int(delay)
        lead = np.prod([coefficients(f, "num")[0] for f in num_factors] or [1.0]) / \
            np.prod([coefficients(f, "den")[0] for f in den_factors] or [1.0])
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
        """Complex response at ``z = exp(1j*omega)``, ``omega`` in rad/sample.

        Parameters
        ----------
        omega : array_like
            Frequencies (rad/sample).
        """
        z = np.exp(1j * np.asarray(omega, dtype=float))
        if self.factors is not None:
            return factored.zpk_response(*self.factors, z)
        return np.polyval(self.num, z) / np.polyval(self.den, z)

    def dcgain(self) -> float:
        if self.factors is not None:
            return float(factored.zpk_response(*self.factors, np.array([1.0]))[0].real)
        return float(np.polyval(self.num, 1.0) / np.polyval(self.den, 1.0))

    def __mul__(self, other: DiscreteTF) -> DiscreteTF:
        check_same_rate(self, other)
        if self.factors is not None or other.factors is not None:
            return DiscreteTF.from_zpk(*product_factors(self.zpk(), other.zpk()), self.fs_hz)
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


def check_same_rate(a: DiscreteTF, b: DiscreteTF) -> None:
    """Raise ``ValueError`` unless ``a`` and ``b`` have the same sampling rate.

    Parameters
    ----------
    a, b : DiscreteTF
    """
    if not np.isclose(a.fs_hz, b.fs_hz):
        raise ValueError(f"sampling rates differ: {a.fs_hz} Hz and {b.fs_hz} Hz")


def pi_controller(kp: float, ki: float, fs_hz: float) -> DiscreteTF:
    """``C(z) = kp + ki*Ts/(z - 1)`` (Li et al. [1]_ Fig. 1 / Table I; C.-X. Li et al. (2015)
    [2]_ Sec. III-C).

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
    """
    ts = 1.0 / fs_hz
    return DiscreteTF([kp, ki * ts - kp], [1.0, -1.0], fs_hz)

