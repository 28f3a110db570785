"""Zero-phase-error tracking control (ZPETC): the stable causal inverse of two of the papers.

The inverse of Li et al. [1]_ and of C.-X. Li et al. (2015) [2]_: Tomizuka's ZPETC
(docs/references.md) inverts a discrete system with unstable zeros by the flipped unstable
factor, so that the phase-led product ``z^m C_i H`` is real and non-negative on the unit
circle.  It needs the system's polynomials: a plant reaches it through
:func:`synth.plant.require_model`.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
   stages for high-speed scanning using low-pass FIR variable fractional delay filter", IEEE/ASME
   Transactions on Mechatronics.
.. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning stage
   using modified repetitive control", IEEE Transactions on Automation Science and Engineering,
   2015.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..factored import causal_response
from ..lti import DiscreteTF

__all__ = ["ZPETC", "zpetc"]


@dataclass(frozen=True)
class ZPETC:
    """Zero-phase-error tracking (stable, causal) inverse of a discrete system.

    For ``H(z) = B_s(z) B_u(z) / A(z)`` with the unstable zeros in ``B_u``
    (order ``n_u``) and relative degree ``r``, the inverse is (Li et al. [1]_ eq. 18,
    C.-X. Li et al. (2015) [2]_ eq. 5)::

        C_i(z) = z^-(n_c + n_u) B_f(z) A_s(z) / (B_s(z) * scale),  A_s = A / z^r

    with ``B_f`` the coefficient-flipped ``B_u``, ``n_c = n_u`` the delays that
    make it causal, and the phase lead ``m = n_u + r`` ([1]_: ``m = n_c + r``;
    [2]_ eq. 6: ``m = d + n_u``).  Then ``z^m C_i H = B_u(z^-1) B_u(z) / scale``
    is real and non-negative on the unit circle.

    Attributes
    ----------
    b, a : ndarray
        Causal filter coefficients of ``C_i`` in powers of ``z^-1`` (``a[0] = 1``).
    n_u, n_c, r, m : int
    b_u, b_s : ndarray
        Unstable (monic) and stable factors of the numerator (``b_s`` carries the gain).
    scale : float
        ``beta^2`` with ``beta = sum |coefficients of B_u|`` (``normalisation="beta"``,
        [1]_ eq. 18) or ``B_u(1)^2`` (``"dc"``, [2]_ eq. 5).
    factors : tuple
        ``(zeros, poles, gain)`` of ``b(z^-1)/a(z^-1) = gain prod(1 - z_i z^-1) /
        prod(1 - p_i z^-1)``: the zeros are the system's poles and its flipped unstable
        zeros, the poles its stable zeros.  Responses are computed from them: the
        expanded ``b`` of a high-rate loop's inverse has its roots crowding ``z = 1``.

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
       stages for high-speed scanning using low-pass FIR variable fractional delay filter",
       IEEE/ASME Transactions on Mechatronics.
    .. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
       stage using modified repetitive control", IEEE Transactions on Automation Science and
       Engineering, 2015.
    """

    b: np.ndarray
    a: np.ndarray
    n_u: int
    n_c: int
    r: int
    m: int
    b_u: np.ndarray
    b_s: np.ndarray
    scale: float
    normalisation: str
    fs_hz: float = field(default=1.0)
    factors: tuple | None = field(default=None, compare=False, repr=False)

    @property
    def beta(self) -> float:
        """``sqrt(scale)``: the ``beta`` of Li et al. [1]_ eq. 18 (or ``|B_u(1)|``).

        References
        ----------
        .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
           nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
           delay filter", IEEE/ASME Transactions on Mechatronics.
        """
        return float(np.sqrt(self.scale))

    def frequency_response(self, omega) -> np.ndarray:
        """Response of the causal ``C_i(e^{j omega})``.

        Parameters
        ----------
        omega : array_like
            Frequencies (rad/sample).
        """
        zi = np.exp(-1j * np.asarray(omega, dtype=float))
        if self.factors is not None:
            return causal_response(*self.factors, zi)
        return np.polyval(self.b[::-1], zi) / np.polyval(self.a[::-1], zi)

    def led_response(self, omega) -> np.ndarray:
        """Response of ``z^m C_i``: the phase-led inverse used inside RC.

        Parameters
        ----------
        omega : array_like
            Frequencies (rad/sample).
        """
        return self.frequency_response(omega) * np.exp(1j * np.asarray(omega, dtype=float) * self.m)

    def product_response(self, omega) -> np.ndarray:
        """``B_u(e^{-j w}) B_u(e^{j w}) / scale``, equal to ``z^m C_i H`` on the unit circle.

        Parameters
        ----------
        omega : array_like
            Frequencies (rad/sample).
        """
        z = np.exp(1j * np.asarray(omega, dtype=float))
        return (np.polyval(self.b_u, z) * np.polyval(self.b_u, 1.0 / z)).real / self.scale


def zpetc(system: DiscreteTF, *, normalisation: str = "beta", tol: float = 1e-9) -> ZPETC:
    """Stable causal inverse of ``system`` by ZPETC (Tomizuka).

    Parameters
    ----------
    system : DiscreteTF
        The system to invert: the baseline closed loop ``T`` (Li et al. [1]_ eq. 17)
        or the plant ``P`` (C.-X. Li et al. (2015) [2]_ eq. 4).
    normalisation : {"beta", "dc"}
        ``"beta"``: divide by ``beta^2``, ``beta = sum |beta_i|`` of ``B_u`` ([1]_
        eq. 18; then ``|z^m C_i T| <= 1``).  ``"dc"``: divide by ``B_u(1)^2`` ([2]_
        eq. 5; unity DC gain of ``z^m C_i P``).
    tol : float
        Zeros with ``|z| >= 1 - tol`` count as unstable (on or outside the unit circle).

    Returns
    -------
    ZPETC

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
    The plant of [2]_, eq. (22): four unstable zeros, relative degree 1, so m = 5:

    >>> p = DiscreteTF.from_factors(0.0094, [[1, 0.5351, 2.561], [1, -4.552, 8.908]],
    ...                             [[1, -0.8756, 0.2821], [1, 0.208, 0.8655]], 50e3, delay=1)
    >>> inv = zpetc(p, normalisation="dc")
    >>> inv.n_u, inv.r, inv.m
    (4, 1, 5)
    """
    if normalisation not in ("beta", "dc"):
        raise ValueError(f"normalisation: expected 'beta' or 'dc', got {normalisation!r}")
    r = system.relative_degree
    if r < 0:
        raise ValueError(f"cannot invert an improper system (relative degree {r})")
    zeros = system.zeros() if system.num.size > 1 else np.zeros(0)
    poles = system.poles() if system.den.size > 1 else np.zeros(0)
    unstable = zeros[np.abs(zeros) >= 1.0 - tol]
    stable = zeros[np.abs(zeros) < 1.0 - tol]
    b_u = np.real_if_close(np.poly(unstable)).real if unstable.size else np.array([1.0])
    gain = system.num[0]
    b_s = gain * (np.real_if_close(np.poly(stable)).real if stable.size else np.array([1.0]))
    n_u = len(b_u) - 1
    if normalisation == "beta":
        scale = float(np.sum(np.abs(b_u))) ** 2
    else:
        dc = float(np.polyval(b_u, 1.0))
        if abs(dc) < 1e-12:
            raise ValueError("normalisation='dc' needs B_u(1) != 0 (a zero at z = 1)")
        scale = dc**2
    b_f = b_u[::-1]
    # A_s = A / z^r has deg(A) - r = deg(B_s) + n_u; C_i in powers of z^-1:
    # b = coefficients of B_f * A (descending in z read as ascending in z^-1),
    # a = B_s; the overall delay n_c + n_u is then implicit (n_c = n_u).
    b = np.polymul(b_f, system.den) / scale
    a = b_s.copy()
    lead = b[0] / a[0]
    b = b / a[0]
    a = a / a[0]
    # the same filter in factors (causal form): B_f's roots are 1/z_u, A's the poles
    flipped = 1.0 / unstable if unstable.size else np.zeros(0)
    factors = (np.concatenate([flipped, poles]), stable, float(np.real(lead)))
    return ZPETC(
        b=b, a=a, n_u=n_u, n_c=n_u, r=r, m=n_u + r, b_u=b_u, b_s=b_s,
        scale=scale, normalisation=normalisation, fs_hz=system.fs_hz, factors=factors,
    )

