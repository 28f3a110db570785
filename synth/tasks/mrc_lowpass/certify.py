"""Certificate of the MRC low-pass filter (C.-X. Li et al. (2015) [1]_ eq. 12, 18, 21;
Theorem 1).

The untightened conditions of eq. (12), (18) and the roll-off for the family optimum and the
general FIR, on a verification grid 8x denser than the design grid and proven between its
points (:mod:`.continuum`); with a measurement, the
``_measured`` checks on the measured points (worst over the members of a family); and the
closed-loop poles at the scan periods ``N <= 200``.  Works from stored values too
(:func:`q_of_values`, :func:`fir_of_values`).

References
----------
.. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE Transactions on Automation Science and
   Engineering, 2015.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ...certify.grid import check_from_values, merge_members, refine_count
from ...certify.measured_checks import small_gain_on_data
from ...filters.lowpass import family_response, fir_response
from ...result import Certificate, Check
from .bounds import MeasuredBounds, worst_phase_T
from .continuum import continuum_checks, plant_blocks
from .evaluate import mrc_loop
from .setup import Setup

__all__ = ["certificate", "q_of_values", "fir_of_values"]


def q_of_values(values: dict):
    """``(q(omega) callable, n_q)`` of the stored family design.

    Parameters
    ----------
    values : dict
        The design's values (``a``, ``i``).
    """
    a, i = values["a"], values["i"]
    return (lambda w: family_response(a, i, w)), i


def fir_of_values(values: dict):
    """``(q(omega) callable, M)`` of the stored general FIR (``None`` when absent).

    Parameters
    ----------
    values : dict
        The design's values (``fir.taps``, centred, length ``2M + 1``).
    """
    taps = (values.get("fir") or {}).get("taps")
    if taps is None:
        return None
    taps = np.asarray(taps, dtype=float)
    m_half = (taps.size - 1) // 2
    half = taps[m_half:]
    return (lambda w: fir_response(half, w)), m_half


def _rolloff_check(st: Setup, qfun, label: str) -> Check:
    sp = st.spec
    qh = abs(float(qfun(np.array([st.omega_h()]))[0]))
    return Check(name=f"{label}rolloff_eq21", value=qh, bound=sp.rolloff_lambda,
                 worst_frequency_hz=float(sp.rolloff_hz), grid_points=1,
                 description="|q(omega_h)| <= lambda: seed 001 eq. (21)")


def certificate(st: Setup, values: dict) -> Certificate:
    """Checks of eq. (12), (18) and the roll-off for the family optimum and the general FIR:
    eq. (12) and (18) on a verification grid 8x denser than the design grid (DC excluded:
    ``q(0) = 1`` and the PI integrator make ``L_s`` infinite there) and proven between its
    points, DC included (:mod:`.continuum`).

    Parameters
    ----------
    st : Setup
    values : dict
        The design's values (``a``, ``i``, ``q_taps``, ``n_q``, ``fir``; ``a`` None when the
        design failed: only ``baseline_stability`` remains).
    """
    sp = st.spec
    checks = [st.baseline_check]
    if values.get("a") is None:
        return Certificate(tuple(checks))
    has_model = sp.plant.model is not None
    omega = np.linspace(0.0, np.pi, refine_count(sp.grid_points))[1:]
    qfun, n_q = q_of_values(values)
    filters = [("", qfun, values["q_taps"], n_q)]
    fir = fir_of_values(values)
    if fir is not None:
        filters.append(("fir_", fir[0], values["fir"]["taps"], fir[1]))
    plant = plant_blocks(st) if has_model else None
    for label, q, taps, nq in filters:
        if has_model:
            checks += continuum_checks(st, taps, nq, label, omega, plant)
        checks.append(_rolloff_check(st, q, label))
        if st.members:
            checks += merge_members([_measured_checks(st, q, taps, nq, label, mb)
                                     for mb in st.members],
                                    [mb.measurement.source for mb in st.members])
    checks += _pole_checks(st, values)
    return Certificate(tuple(checks))


def _measured_checks(st: Setup, qfun, taps, n_q: int, label: str,
                     mb: MeasuredBounds) -> list[Check]:
    """Eq. (12) and (18) with the loop closed on the measured ``P`` (measured points only).

    ``stability_eq12_measured`` is :func:`synth.certify.measured_checks.small_gain_on_data` of
    the CRC loop of Fig. 2 with this filter (it covers MRC:
    ``rho_MRC <= beta + (1 - beta) rho_CRC``),
    worst over each disc; ``robust_stability_eq18_measured`` is ``dp_disc sup_N |T|`` with
    ``P-hat`` (:class:`~.bounds.MeasuredBounds`).  ``where``: the measured band, the largest
    gap between measured points, their number, whether discs were given.
    """
    f = mb.frequency_hz
    loop = mrc_loop(st.loop, st.inverse, taps, n_q, st.m + n_q, "CRC")
    rho = small_gain_on_data(loop, mb.omega, mb.H, mb.radius).worst
    q = qfun(mb.omega)
    rob = mb.dp_disc * worst_phase_T(mb.pc, mb.g, q, 0.0)
    rob = np.where(np.isfinite(rho), rob, np.inf)
    lo, hi = mb.band_hz
    span = (f"on the {mb.omega.size} measured points {lo:g}..{hi:g} Hz (largest gap "
            f"{mb.largest_gap_hz:g} Hz; nothing claimed between them or outside)")
    discs = ", worst over each uncertainty disc" if mb.radius is not None else ""
    out = [
        check_from_values(f"{label}stability_eq12_measured", rho, bound=1.0, frequency_hz=f,
                          description="small gain of the CRC loop closed on the measured P, "
                                      f"|q| |P P_ZPET - z^-m| / |1 + P C| < 1 (seed 001 eq. 12)"
                                      f"{discs}, {span}"),
        check_from_values(f"{label}robust_stability_eq18_measured", rob, bound=1.0,
                          frequency_hz=f,
                          description="|Delta_p| sup_N |T| < 1 with the measured P (seed 001 "
                                      f"eq. 18){'; |Delta_p| widened by the disc' if discs else ''}"
                                      f", {span}"),
    ]
    return [dataclasses.replace(c, where={**c.where, **mb.where()}) for c in out]


#: Periods up to which the full closed loop's poles are computed (a shift register per sample
#: of delay: the eigenvalue problem of N = 1000 takes tens of seconds; the small-gain checks
#: above already cover every N).
POLE_CHECK_MAX_PERIOD = 200


def _pole_checks(st: Setup, values: dict) -> list[Check]:
    """A-posteriori exact check: the poles of the LTI loop at the scan periods ``N <= 200``.

    MRC's loop is built with its RC path as one rational filter (``mrc_loop(merged=True)``):
    the same transfer function, and the poles of the two-stage loop are its poles and
    :func:`~.evaluate.merged_modes_at_zero` poles at exactly 0 (counted in ``grid_points``),
    from an eigenvalue problem about half the size.
    """
    from .evaluate import merged_modes_at_zero, mrc_loop

    ev = st.spec.evaluation
    if ev is None:
        return []
    out = []
    fir = values.get("fir") or {}
    filters = [("", values["q_taps"], values["n_q"])]
    if fir.get("taps") is not None:
        filters.append(("fir_", fir["taps"], fir["half_length"]))
    for scan in ev["scan_hz"]:
        n = int(round(st.fs_hz / scan))
        if n > POLE_CHECK_MAX_PERIOD:
            continue
        for label, taps, n_q in filters:
            for scheme, beta in (("CRC", 0.0), ("MRC", st.spec.beta)):
                loop = mrc_loop(st.loop, st.inverse, taps, n_q, n, scheme, beta,
                                merged=scheme == "MRC")
                poles = loop.poles()
                if scheme == "MRC":
                    poles = np.r_[poles, np.zeros(merged_modes_at_zero(len(taps), n_q, st.m,
                                                                       n))]
                out.append(Check(
                    name=f"{label}closed_loop_poles_{scheme}_N{n}",
                    value=float(np.max(np.abs(poles))), bound=1.0, worst_frequency_hz=None,
                    grid_points=int(poles.size), where={"N": n, "beta": beta},
                    description="largest pole modulus of the full LTI loop (Fig. 2) at this "
                                "period: direct confirmation of Theorem 1"))
    return out
