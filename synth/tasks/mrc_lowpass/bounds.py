"""Frequency-domain bounds of C.-X. Li et al. (2015) [1]_: the stability bound L_s and the
robust-stability bound.

The loop ([1]_ Fig. 2) is ``u = C e + Q (P_ZPET e + z^-m u)`` with the plant
``P``, the PI ``C`` and the ZPET inverse ``P_ZPET``.  On the unit circle
``P P_ZPET = z^-m G`` with ``G = |B_u|^2 / B_u(1)^2`` real and non-negative
([1]_ eq. 5-6), so every bound below depends on the filter ``q`` only
through its real value ``q(omega)`` (``q`` is zero phase, eq. 10).

``z^-m Q = q w`` with ``w = (1 - beta) phi / (1 - beta phi)`` and ``phi = e^{-j omega N}``
(eq. 7, 11).  As ``phi`` runs over the unit circle, ``w`` runs over the circle of
centre ``beta/(1+beta)`` and radius ``1/(1+beta)``: the unit circle itself for
``beta = 0``, and a circle inside the unit disk for ``0 < beta < 1``.

References
----------
.. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE Transactions on Automation Science and
   Engineering, 2015.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...certify.measured_checks import small_gain_on_data

__all__ = ["moebius_sup", "MultiplicativeUncertainty", "LoopResponses", "MeasuredBounds",
           "worst_phase_T", "robust_bound"]


class MultiplicativeUncertainty:
    """Multiplicative uncertainty weight ``|Delta_p|`` (Theorem 2 of C.-X. Li et al. (2015)
    [1]_).

    ``|Delta_p(e^{j omega})| = |W(j omega fs)|`` with the first-order weight
    ``W(s) = (tau s + r0) / ((tau / r_inf) s + 1)`` (Skogestad & Postlethwaite,
    *Multivariable Feedback Control*, 2nd ed., eq. 7.38): relative uncertainty
    ``r0`` at DC, ``r_inf`` at high frequency, and 100 % at ``unity_hz``.

    The seed publishes no ``Delta_p``; the problem file documents the choice.

    Parameters
    ----------
    r0, r_inf : float
        Low- and high-frequency relative uncertainty (``0 <= r0 < 1 < r_inf``).
    unity_hz : float
        Frequency where ``|Delta_p| = 1``.
    fs_hz : float
        Sampling rate that maps ``omega`` (rad/sample) to rad/s.

    References
    ----------
    .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a
       nanopositioning stage using modified repetitive control", IEEE Transactions on
       Automation Science and Engineering, 2015.

    Examples
    --------
    >>> w = MultiplicativeUncertainty(0.1, 2.0, 13600.0, 50e3)
    >>> round(float(w.magnitude(np.array([2 * np.pi * 13600.0 / 50e3]))[0]), 12)
    1.0
    """

    def __init__(self, r0: float, r_inf: float, unity_hz: float, fs_hz: float):
        if not 0.0 <= r0 < 1.0 < r_inf:
            raise ValueError(f"uncertainty: expected 0 <= r0 < 1 < r_inf, got r0={r0}, "
                             f"r_inf={r_inf}")
        if not 0.0 < unity_hz:
            raise ValueError(f"uncertainty unity_hz: expected a positive frequency, got {unity_hz}")
        self.r0, self.r_inf, self.unity_hz, self.fs_hz = r0, r_inf, unity_hz, fs_hz
        w1 = 2.0 * np.pi * unity_hz
        self.tau = np.sqrt((1.0 - r0**2) / (1.0 - 1.0 / r_inf**2)) / w1

    def magnitude(self, omega) -> np.ndarray:
        """``|Delta_p|`` on ``omega`` (rad/sample).

        Parameters
        ----------
        omega : array_like
            Frequencies (rad/sample).
        """
        s = 1j * np.asarray(omega, dtype=float) * self.fs_hz
        return np.abs((self.tau * s + self.r0) / (self.tau / self.r_inf * s + 1.0))


class LoopResponses:
    """``P C``, ``G = e^{j omega m} P P_ZPET`` and ``L_s`` on a grid.

    Parameters
    ----------
    plant, controller : synth.lti.DiscreteTF
    inverse : synth.filters.zpetc.ZPETC
        ``P_ZPET`` (C.-X. Li et al. (2015) [1]_ eq. 5, ``normalisation="dc"``).
    omega : array_like
        Grid in rad/sample.

    Attributes
    ----------
    pc : ndarray (complex)
        ``P C``.
    g : ndarray (real)
        ``G = |B_u|^2 / B_u(1)^2`` (``P P_ZPET = z^-m G``).
    ls : ndarray
        ``|L_s| = |1 + P C| / |P P_ZPET - z^-m| = |1 + P C| / |G - 1|`` (eq. 12); ``inf``
        where ``G = 1`` (at DC).

    Notes
    -----
    ``L_s`` and :meth:`stability_ratio` are the closed forms of the small-gain function
    :func:`synth.harness.small_gain` of the CRC loop of Fig. 2 (plant-input injection,
    ``h = 0``, ``N_f = z^-(N-m) q``, ``Gamma = (P P_ZPET - z^-m)/(1 + P C)``):
    ``rho = |q| |G - 1| / |1 + P C| = |q| / |L_s|``, independent of ``N``, so eq. (12) is
    the bound ``|q| < |L_s|`` on the real ``q(omega)`` that the LPs of eq. (21) need.  The
    MRC loop (``h = beta z^-N``, ``N_f = (1 - beta) z^-(N-m) q``) has
    ``rho = |beta - (1 - beta) z^m q Gamma| <= beta + (1 - beta) |q| / |L_s|``, below 1
    whenever eq. (12) holds: the one check covers every ``beta`` in ``[0, 1)`` (eq. 17).
    tests/test_harness_small_gain.py proves both special cases.

    References
    ----------
    .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a
       nanopositioning stage using modified repetitive control", IEEE Transactions on
       Automation Science and Engineering, 2015.
    """

    def __init__(self, plant, controller, inverse, omega):
        self.omega = np.asarray(omega, dtype=float)
        self.pc = plant.frequency_response(self.omega) * controller.frequency_response(self.omega)
        self.g = inverse.product_response(self.omega)
        with np.errstate(divide="ignore"):
            self.ls = np.abs(1.0 + self.pc) / np.abs(self.g - 1.0)

    def stability_ratio(self, q) -> np.ndarray:
        """``|q| |P P_ZPET - z^-m| / |1 + P C|``: eq. (15) with ``|Q| <= |q|`` (eq. 17); < 1.

        The small gain of the CRC loop, :func:`synth.harness.small_gain` in closed form
        (class Notes).

        Parameters
        ----------
        q : array_like
            ``q(omega)`` on the grid (real, zero phase).
        """
        return np.abs(q) * np.abs(self.g - 1.0) / np.abs(1.0 + self.pc)


def worst_phase_T(pc, g, x, beta) -> np.ndarray:
    """``sup_phi |T|`` over the phase ``phi = e^{-j omega N}`` of the period delay.

    ``T = (P C + G x w) / (1 + P C + (G - 1) x w)`` (C.-X. Li et al. (2015) [1]_ eq. 13
    with ``z^-m Q = x w``) is a Moebius map of ``phi``:
    ``T = (a0 + a1 phi)/(c0 + c1 phi)`` with ``a0 = PC``, ``a1 = -beta PC + (1-beta) G x``,
    ``c0 = 1 + PC``, ``c1 = -beta (1 + PC) + (1-beta)(G-1) x``.  It maps the unit circle
    onto the circle of centre ``(a0 c0* - a1 c1*)/(|c0|^2 - |c1|^2)`` and radius
    ``|a1 c0 - a0 c1| / ||c0|^2 - |c1|^2|``, so the supremum is ``|centre| + radius``:
    exact, for every period ``N`` at once.

    Parameters
    ----------
    pc : complex array
        ``P C`` on the grid.
    g : real or complex array
        ``G`` on the grid (complex for a measured ``P``: ``e^{j omega m} P P_ZPET`` is real
        only on the model the ZPETC inverts; the formulas hold for complex ``G``).
    x : real array
        ``q(omega)``.
    beta : float
        The MRC parameter of eq. (7).

    Returns
    -------
    ndarray
        ``sup |T|``; ``inf`` where ``|c0| = |c1|`` (a pole on the circle).

    References
    ----------
    .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a
       nanopositioning stage using modified repetitive control", IEEE Transactions on
       Automation Science and Engineering, 2015.

    Examples
    --------
    With ``q = 1`` the loop tracks the harmonics exactly (``T = 1`` at ``phi = 1``):

    >>> import numpy as np
    >>> float(worst_phase_T(np.array([0.5 + 0.5j]), np.array([1.0]), np.array([1.0]), 0.9)[0]) >= 1
    True
    """
    pc = np.asarray(pc)
    g = np.asarray(g)  # real on a model; complex when P is measured (MeasuredBounds)
    g = g if np.iscomplexobj(g) else g.astype(float)
    x = np.asarray(x, dtype=float)
    a0 = pc
    a1 = -beta * pc + (1.0 - beta) * g * x
    c0 = 1.0 + pc
    c1 = -beta * (1.0 + pc) + (1.0 - beta) * (g - 1.0) * x
    den = np.abs(c0) ** 2 - np.abs(c1) ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        out = moebius_sup(a0, a1, np.asarray(c0, dtype=complex), c1)
    return np.where(den != 0.0, out, np.inf)


def moebius_sup(a0, a1, c0, c1):
    """``sup |(a0 + a1 phi)/(c0 + c1 phi)|`` over ``|phi| = 1``: ``|centre| + radius`` of the
    image circle (:func:`worst_phase_T`).  Written with operators, ``abs`` and ``.conj()``
    only, so it evaluates arrays and the discs of :mod:`synth.certify.enclosure` alike.

    Parameters
    ----------
    a0, a1 : array_like or synth.certify.discs.Disc
        Numerator ``a0 + a1 phi``.
    c0, c1 : array_like or synth.certify.discs.Disc
        Denominator ``c0 + c1 phi`` (arrays with ``.conj()``, or discs).

    Examples
    --------
    >>> import numpy as np
    >>> float(moebius_sup(np.array([1.0]), np.array([0.5]), np.array([1.0 + 0j]),
    ...                   np.array([0.0]))[0])  # |1 + phi/2| <= 1.5
    1.5
    """
    den = abs(c0) * abs(c0) - abs(c1) * abs(c1)
    centre = (a0 * c0.conj() - a1 * c1.conj()) / den
    radius = abs(a1 * c0 - a0 * c1) / abs(den)
    return abs(centre) + radius


def robust_bound(resp: LoopResponses, dp, *, iterations: int = 60) -> np.ndarray:
    """Largest ``R(omega)`` with ``|q(omega)| < R`` implying eq. (18) for every ``N`` and ``beta``.

    For each frequency the admissible values of ``u = z^-m Q`` form an
    Apollonius region ``{|Delta_p| |PC + G u| < |1 + PC + (G - 1) u|}`` that contains
    ``u = 0`` (the baseline is robustly stable) and, under eq. (12), never has its
    excluded disk inside ``|u| <= |q|``.  At ``beta = 0``, ``u`` fills the circle
    ``|u| = |q|``; containment of that circle is monotone in ``|q|`` (nested disks),
    so the admissible set of ``q(omega)`` is the interval ``(-R, R)`` found here by
    bisection on ``|Delta_p| sup_phi |T| < 1`` (:func:`worst_phase_T`).  For
    ``0 < beta < 1`` the circle of ``u`` lies inside ``|u| <= |q|``, so the same ``R``
    covers the whole beta schedule.  ``R`` is capped at ``L_s`` (eq. 12).

    Parameters
    ----------
    resp : LoopResponses
    dp : array_like
        ``|Delta_p|`` on the same grid.
    iterations : int
        Bisection steps (60 reach double precision relative to ``L_s``).

    Returns
    -------
    ndarray
        ``R(omega) <= L_s(omega)``.
    """
    dp = np.asarray(dp, dtype=float)
    ls = np.where(np.isfinite(resp.ls), resp.ls, 1e12)
    hi = ls * (1.0 - 1e-12)

    def ok(x):
        return dp * worst_phase_T(resp.pc, resp.g, x, 0.0) < 1.0

    lo = np.where(ok(hi), hi, 0.0)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        good = ok(mid)
        lo = np.where(good, mid, lo)
        hi = np.where(good, hi, mid)
    return lo


@dataclass(frozen=True, eq=False)
class MeasuredBounds:
    """``L_s`` (eq. 12) and ``R`` (eq. 18) on a plant's measured frequencies, worst over discs.

    The loop is closed on the data: ``P`` is the measured ``P-hat`` at each measured
    frequency (0 Hz dropped: the PI integrator has its pole there), ``P_ZPET`` is the
    model's (eq. 5).  Nothing is claimed between the measured points.

    * ``L_s``: eq. (12)'s ratio ``|q| |P P_ZPET - z^-m| / |1 + P C|`` is the small gain
      of the CRC loop (:class:`LoopResponses` Notes), linear in ``|q|``, so
      ``1/|L_s|`` is :func:`synth.certify.measured_checks.small_gain_on_data` of the CRC loop with
      ``q = 1``, worst over each disc ``|P - P-hat| <= r`` (exact: ``Gamma`` is a Moebius
      map of ``P``).  ``L_s = 0`` where a disc reaches ``1 + P C = 0``.
    * ``R``: :func:`robust_bound` on ``P-hat`` with the weight ``|Delta_p|`` widened to
      ``dp_disc = (1 + |Delta_p|)(1 + r/|P-hat|) - 1``: every plant ``P (1 + Delta)``
      with ``P`` in the disc and ``|Delta| <= |Delta_p|`` lies in the disc
      ``P-hat (1 + dp_disc Delta')`` (``|P(1 + Delta) - P-hat| <= r + (|P-hat| + r)
      |Delta_p|``), so eq. (18) with ``dp_disc`` covers the measured disc and the
      modelled uncertainty together (sufficient; exact when ``r = 0``; conservative by
      the product ``|Delta_p| r / |P-hat|`` otherwise).  ``G = e^{j omega m} P P_ZPET``
      is complex on data; :func:`worst_phase_T` takes it as is.

    Parameters
    ----------
    measurement : synth.measured.MeasuredResponse
    controller : synth.lti.DiscreteTF
    inverse : synth.filters.zpetc.ZPETC
    uncertainty : MultiplicativeUncertainty
    unit_crc_loop : synth.harness.PluginLoop
        The CRC loop of Fig. 2 with ``q = 1`` (:func:`~.evaluate.mrc_loop`); its plant is
        not used.

    Attributes
    ----------
    omega, frequency_hz, H, radius
        The measured points kept (``radius`` ``None`` without discs).
    pc, g : complex arrays
        ``P-hat C`` and ``e^{j omega m} P-hat P_ZPET``.
    ls : ndarray
        ``|L_s|``, worst over the discs.
    dp, dp_disc : ndarray
        ``|Delta_p|`` and the widened weight.
    r : ndarray
        ``R <= L_s``.
    band_hz, largest_gap_hz
        Of the points kept (reported by every ``_measured`` check).
    """

    measurement: object
    omega: np.ndarray
    frequency_hz: np.ndarray
    H: np.ndarray
    radius: np.ndarray | None
    pc: np.ndarray
    g: np.ndarray
    ls: np.ndarray
    dp: np.ndarray
    dp_disc: np.ndarray
    r: np.ndarray

    @classmethod
    def build(cls, measurement, controller, inverse, uncertainty, unit_crc_loop):
        """The bounds on the measured points of ``measurement`` (class docstring).

        Parameters
        ----------
        measurement : synth.measured.MeasuredResponse
        controller : synth.lti.DiscreteTF
            The PI ``C``.
        inverse : synth.filters.zpetc.ZPETC
            ``P_ZPET`` of the model.
        uncertainty : MultiplicativeUncertainty
        unit_crc_loop : synth.harness.PluginLoop
            The CRC loop with ``q = 1``.
        """
        keep = measurement.frequency_hz > 0.0
        if np.count_nonzero(keep) < 2:
            raise ValueError(f"{measurement.source}: expected at least 2 measured frequencies "
                             "above 0 Hz")
        omega = measurement.omega[keep]
        H = measurement.H[keep]
        radius = None if measurement.radius is None else measurement.radius[keep]
        pc = H * controller.frequency_response(omega)
        g = np.exp(1j * omega * inverse.m) * H * inverse.frequency_response(omega)
        unit = small_gain_on_data(unit_crc_loop, omega, H, radius).worst
        with np.errstate(divide="ignore"):
            ls = np.where(np.isfinite(unit), 1.0 / unit, 0.0)
        dp = uncertainty.magnitude(omega)
        if radius is None:
            dp_disc = dp
        else:
            with np.errstate(divide="ignore"):
                dp_disc = (1.0 + dp) * (1.0 + radius / np.abs(H)) - 1.0
        self = cls(measurement, omega, measurement.frequency_hz[keep], H, radius, pc, g, ls,
                   dp, dp_disc, np.zeros(omega.shape))
        object.__setattr__(self, "r", np.where(ls > 0, robust_bound(self, dp_disc), 0.0))
        return self

    @property
    def band_hz(self) -> tuple[float, float]:
        return float(self.frequency_hz[0]), float(self.frequency_hz[-1])

    @property
    def largest_gap_hz(self) -> float:
        return float(np.max(np.diff(self.frequency_hz)))

    def where(self) -> dict:
        """What every ``_measured`` check reports: the band, the largest gap, the points."""
        lo, hi = self.band_hz
        return {"band_lo_hz": lo, "band_hi_hz": hi, "largest_gap_hz": self.largest_gap_hz,
                "points": int(self.omega.size), "discs": self.radius is not None}
