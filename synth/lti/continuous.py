"""Continuous-time SISO transfer functions and the analog Butterworth low-pass."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import factored
from .discrete import DiscreteTF
from .polynomials import coefficients, expand_factors, normalise_factors, product_factors


@dataclass(frozen=True)
class ContinuousTF:
    """Continuous-time SISO transfer function ``num(s)/den(s)`` (descending powers of s).

    References
    ----------
    .. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust repetitive
       control: application in nanopositioning".

    Examples
    --------
    The plant of Eielsen et al. [1]_ (Table 1), ``G(s) = b0 / (s^2 + a1 s + a0)``:

    >>> g = ContinuousTF([2.17e6], [1.0, 144.0, 1.96e7])
    >>> round(g.dcgain(), 4)
    0.1107
    """

    num: np.ndarray
    den: np.ndarray
    factors: tuple | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "num", coefficients(self.num, "num"))
        object.__setattr__(self, "den", coefficients(self.den, "den"))

    @classmethod
    def from_zpk(cls, zeros, poles, gain) -> ContinuousTF:
        """``gain prod(s - z_i) / prod(s - p_i)``, kept in factored form.

        Parameters
        ----------
        zeros, poles : array_like
            Roots (rad/s; complex, conjugate-closed).
        gain : float
            Real gain ``k``.
        """
        f = normalise_factors(zeros, poles, gain)
        num, den = expand_factors(f)
        return cls(num, den, factors=f)

    def zpk(self) -> tuple:
        """``(zeros, poles, gain)``: the stored factors, or the roots of ``num``/``den``."""
        if self.factors is not None:
            return self.factors
        return normalise_factors(np.roots(self.num), np.roots(self.den), self.num[0] / self.den[0])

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
        """Complex response at ``s = 1j*omega_rad_s``.

        Parameters
        ----------
        omega_rad_s : array_like
            Frequencies (rad/s).
        """
        s = 1j * np.asarray(omega_rad_s, dtype=float)
        if self.factors is not None:
            return factored.zpk_response(*self.factors, s)
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    def dcgain(self) -> float:
        return float(self.num[-1] / self.den[-1]) if self.den[-1] != 0 else float("inf")

    def __mul__(self, other: ContinuousTF) -> ContinuousTF:
        if self.factors is not None or other.factors is not None:
            return ContinuousTF.from_zpk(*product_factors(self.zpk(), other.zpk()))
        return ContinuousTF(np.polymul(self.num, other.num), np.polymul(self.den, other.den))

    def discretize(self, fs_hz: float, method: str = "zoh") -> DiscreteTF:
        """Discretise at ``fs_hz``.

        ``"zoh"`` samples the factored system exactly (:func:`synth.factored.zoh_zpk`: the
        poles ``exp(p T_s)``, the zeros from the sampled cascade's delta-operator pencil), and
        returns a factored :class:`DiscreteTF`; any other ``method`` of
        :func:`scipy.signal.cont2discrete` goes through the polynomials.

        Parameters
        ----------
        fs_hz : float
            Sampling rate (Hz).
        method : str, default "zoh"
            ``"zoh"``, or a method of :func:`scipy.signal.cont2discrete`.

        References
        ----------
        .. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
           repetitive control: application in nanopositioning".

        Examples
        --------
        The plant of Eielsen et al. [1]_ (Table 1) at 100 kHz keeps its DC gain:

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


def butterworth(order: int, cutoff_rad_s: float, *, dc_gain: float = 1.0) -> ContinuousTF:
    """Analog Butterworth low-pass of any order with a given DC gain.

    Parameters
    ----------
    order : int
        Filter order (>= 1).
    cutoff_rad_s : float
        -3 dB frequency in rad/s.
    dc_gain : float, optional
        Gain at s = 0 (Eielsen et al. [1]_ eq. 11: ``W_T`` has DC gain ``1/k_T``).

    References
    ----------
    .. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust repetitive
       control: application in nanopositioning".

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
