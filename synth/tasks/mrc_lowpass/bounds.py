"""Frequency-domain bounds of seed 001: the stability bound L_s and the robust-stability bound.

The loop (seed 001 Fig. 2) is ``u = C e + Q (P_ZPET e + z^-m u)`` with the plant
``P``, the PI ``C`` and the ZPET inverse ``P_ZPET``.  On the unit circle
``P P_ZPET = z^-m G`` with ``G = |B_u|^2 / B_u(1)^2`` real and non-negative
(seed 001 eq. 5-6), so every bound below depends on the filter ``q`` only
through its real value ``q(omega)`` (``q`` is zero phase, eq. 10).

``z^-m Q = q w`` with ``w = (1 - beta) phi / (1 - beta phi)`` and ``phi = e^{-j omega N}``
(eq. 7, 11).  As ``phi`` runs over the unit circle, ``w`` runs over the circle of
centre ``beta/(1+beta)`` and radius ``1/(1+beta)``: the unit circle itself for
``beta = 0``, and a circle inside the unit disk for ``0 < beta < 1``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["MultiplicativeUncertainty", "LoopResponses", "worst_phase_T", "robust_bound"]


class MultiplicativeUncertainty:
    """Multiplicative uncertainty weight ``|Delta_p|`` (seed 001 Theorem 2).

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
        """``|Delta_p|`` on ``omega`` (rad/sample)."""
        s = 1j * np.asarray(omega, dtype=float) * self.fs_hz
        return np.abs((self.tau * s + self.r0) / (self.tau / self.r_inf * s + 1.0))


class LoopResponses:
    """``P C``, ``G = e^{j omega m} P P_ZPET`` and ``L_s`` on a grid.

    Parameters
    ----------
    plant, controller : synth.lti.DiscreteTF
    inverse : synth.zpetc.ZPETC
        ``P_ZPET`` (seed 001 eq. 5, ``normalisation="dc"``).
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
        """
        return np.abs(q) * np.abs(self.g - 1.0) / np.abs(1.0 + self.pc)


def worst_phase_T(pc, g, x, beta) -> np.ndarray:
    """``sup_phi |T|`` over the phase ``phi = e^{-j omega N}`` of the period delay.

    ``T = (P C + G x w) / (1 + P C + (G - 1) x w)`` (seed 001 eq. 13 with
    ``z^-m Q = x w``) is a Moebius map of ``phi``:
    ``T = (a0 + a1 phi)/(c0 + c1 phi)`` with ``a0 = PC``, ``a1 = -beta PC + (1-beta) G x``,
    ``c0 = 1 + PC``, ``c1 = -beta (1 + PC) + (1-beta)(G-1) x``.  It maps the unit circle
    onto the circle of centre ``(a0 c0* - a1 c1*)/(|c0|^2 - |c1|^2)`` and radius
    ``|a1 c0 - a0 c1| / ||c0|^2 - |c1|^2|``, so the supremum is ``|centre| + radius``:
    exact, for every period ``N`` at once.

    Parameters
    ----------
    pc : complex array
        ``P C`` on the grid.
    g : real array
        ``G`` on the grid.
    x : real array
        ``q(omega)``.
    beta : float
        The MRC parameter of eq. (7).

    Returns
    -------
    ndarray
        ``sup |T|``; ``inf`` where ``|c0| = |c1|`` (a pole on the circle).

    Examples
    --------
    With ``q = 1`` the loop tracks the harmonics exactly (``T = 1`` at ``phi = 1``):

    >>> import numpy as np
    >>> float(worst_phase_T(np.array([0.5 + 0.5j]), np.array([1.0]), np.array([1.0]), 0.9)[0]) >= 1
    True
    """
    pc = np.asarray(pc)
    g = np.asarray(g, dtype=float)
    x = np.asarray(x, dtype=float)
    a0 = pc
    a1 = -beta * pc + (1.0 - beta) * g * x
    c0 = 1.0 + pc
    c1 = -beta * (1.0 + pc) + (1.0 - beta) * (g - 1.0) * x
    den = np.abs(c0) ** 2 - np.abs(c1) ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        centre = (a0 * np.conj(c0) - a1 * np.conj(c1)) / den
        radius = np.abs(a1 * c0 - a0 * c1) / np.abs(den)
        out = np.abs(centre) + radius
    return np.where(den != 0.0, out, np.inf)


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
