"""Eq. (12) and (18) of C.-X. Li et al. (2015) [1]_ proven over the whole band
``0 <= omega <= pi``.

Both conditions are functions of five rational blocks on the unit circle: the baseline loop's
sensitivity ``S0 = 1/(1 + P C)`` and complementary sensitivity ``T0 = P C/(1 + P C)`` (finite
at DC, where the PI's integrator makes ``P C`` infinite), ``G = B_u(z) B_u(1/z) / B_u(1)^2``
(``e^{j omega m} P P_ZPET``, a Laurent polynomial), the zero-phase ``q`` and the uncertainty
weight ``|Delta_p|`` (a first-order function of ``s = j omega fs``):

* eq. (12): ``|q| |G - 1| |S0|``;
* eq. (18) at ``beta = 0``: ``|Delta_p| sup_N |T|`` with ``T`` the Moebius map of
  :func:`~.bounds.worst_phase_T`, its coefficients divided by ``1 + P C`` (the supremum is
  unchanged): ``a0 = T0``, ``a1 = G q S0``, ``c0 = 1``, ``c1 = (G - 1) q S0``.

:func:`synth.certify.enclosure.enclosure_check` evaluates each on the verification grid
(the grid value), refines the worst, and encloses it on every cell by disc arithmetic, so the
check passes only when the condition holds between the grid points too, DC included.

References
----------
.. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE Transactions on Automation Science and
   Engineering, 2015.
"""

from __future__ import annotations

import numpy as np

from ...certify.discs import SBlock, ZBlock
from ...certify.enclosure import enclosure_check
from .bounds import moebius_sup

__all__ = ["blocks", "plant_blocks", "eq12", "eq18", "continuum_checks"]


class _Reused:
    """A block whose grid values and cell discs are computed once per grid (the same
    arrays, the same numbers): the plant's blocks are shared by eq. (12) and (18) and by every
    filter of one certificate, a filter's by its eq. (12) and (18)."""

    def __init__(self, block):
        self.block, self._memo = block, {}

    def _get(self, what, *xs):
        if np.size(xs[0]) < 64:  # the refinement's single points: not worth keeping
            return getattr(self.block, what)(*xs)
        key = (what, *(np.asarray(x, dtype=float).tobytes() for x in xs))
        if key not in self._memo:
            self._memo[key] = getattr(self.block, what)(*xs)
        return self._memo[key]

    def values(self, omega):
        return self._get("values", omega)

    def cells(self, a, b):
        return self._get("cells", a, b)


def plant_blocks(st) -> dict:
    """The filter-independent blocks ``dp, t0, s0, g`` of the model of ``st`` (a
    :class:`~.setup.Setup`), each computed once per grid (pass them to :func:`blocks`).

    Parameters
    ----------
    st : Setup
        Its ``model``, ``controller``, ``inverse``, ``uncertainty`` and ``fs_hz``.
    """
    p, c, inv, unc = st.model, st.controller, st.inverse, st.uncertainty
    pc_num, pc_den = np.polymul(p.num, c.num), np.polymul(p.den, c.den)
    closed = np.polyadd(pc_den, pc_num)
    deg = np.asarray(inv.b_u).size - 1
    return {
        "dp": _Reused(SBlock(np.array([unc.tau, unc.r0]), np.array([unc.tau / unc.r_inf, 1.0]),
                             st.fs_hz)),
        "t0": _Reused(ZBlock(pc_num, closed)),
        "s0": _Reused(ZBlock(pc_den, closed)),
        "g": _Reused(ZBlock(np.polymul(inv.b_u, np.asarray(inv.b_u)[::-1]) / inv.scale,
                            shift=-deg)),
    }


def blocks(st, taps, n_q: int, plant: dict | None = None) -> dict:
    """The rational blocks of eq. (12) and (18) for the filter ``taps`` (centred, length
    ``2 n_q + 1``) on the model of ``st`` (a :class:`~.setup.Setup`); ``plant``: the
    :func:`plant_blocks` of ``st`` (built here when not given).

    Parameters
    ----------
    st : Setup
    taps : array_like
        The zero-phase filter's taps, centred.
    n_q : int
        Half length.
    plant : dict, optional
        :func:`plant_blocks` of ``st``.
    """
    return {**(plant_blocks(st) if plant is None else plant),
            "q": _Reused(ZBlock(np.asarray(taps, dtype=float), shift=-int(n_q)))}


def eq12(s0, g, q):
    """``|q| |G - 1| |S0|`` (C.-X. Li et al. (2015) [1]_ eq. 12, 15-17).

    Parameters
    ----------
    s0, g, q : ndarray or synth.certify.discs.Disc
        ``S0``, ``G`` and ``q`` on grid points (arrays) or on cells (discs).

    References
    ----------
    .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a
       nanopositioning stage using modified repetitive control", IEEE Transactions on
       Automation Science and Engineering, 2015.
    """
    return abs(q) * abs(g - 1.0) * abs(s0)


def eq18(dp, t0, s0, g, q):
    """``|Delta_p| sup_N |T|`` at ``beta = 0`` (C.-X. Li et al. (2015) [1]_ eq. 13, 18).

    Parameters
    ----------
    dp, t0, s0, g, q : ndarray or synth.certify.discs.Disc
        ``|Delta_p|``, ``T0``, ``S0``, ``G`` and ``q`` on grid points or on cells.

    References
    ----------
    .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a
       nanopositioning stage using modified repetitive control", IEEE Transactions on
       Automation Science and Engineering, 2015.
    """
    one = t0 * 0.0 + 1.0
    return abs(dp) * moebius_sup(t0, g * q * s0, one, (g - 1.0) * q * s0)


def continuum_checks(st, taps, n_q: int, label: str, omega, plant: dict | None = None) -> list:
    """``{label}stability_eq12`` and ``{label}robust_stability_eq18`` over ``[0, pi]``
    (``plant``: :func:`plant_blocks`, shared by the filters of one certificate).

    Parameters
    ----------
    st : Setup
    taps : array_like
        The zero-phase filter's taps, centred.
    n_q : int
        Half length.
    label : str
        Prefix of the check names (``""`` or ``"fir_"``).
    omega : ndarray
        Verification grid (rad/sample).
    plant : dict, optional
        :func:`plant_blocks` of ``st``.
    """
    b = blocks(st, taps, n_q, plant)
    common = {"bound": 1.0, "omega": omega, "band": (0.0, np.pi), "fs_hz": st.fs_hz}
    return [
        enclosure_check(f"{label}stability_eq12", eq12, [b["s0"], b["g"], b["q"]], **common,
                        description="|q| |P P_ZPET - z^-m| / |1 + P C| < 1: seed 001 eq. (12), "
                                    "(15)-(17), over 0..fs/2"),
        enclosure_check(f"{label}robust_stability_eq18", eq18,
                        [b["dp"], b["t0"], b["s0"], b["g"], b["q"]], **common,
                        description="|Delta_p| sup_N |T| < 1 at beta = 0 (covers every beta in "
                                    "[0, 1)): seed 001 eq. (13), (18), over 0..fs/2"),
    ]
