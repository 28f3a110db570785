"""Eielsen et al. [1]_'s loop closed on a measured stage: grids, the Nyquist count, data checks.

A ``continuous_rc`` plant may be measured (``[plant] kind = "frd"``, continuous time) or a
model with its measurement beside it (``[plant.measured]``).  What this module gives the
task (docs/tasks/continuous_rc.md, "From measurements"):

* :func:`.datagrid.on_grid` -- the plant restricted to a subset of its measured points (a
  :class:`~synth.measured.response.MeasuredResponse` is known only on its own grid), so
  that the task's loop formulas (:func:`~.damping.loop_responses`) run on the data;
* :func:`.damping.rhp_count` -- the stand-in for the closed-loop pole check of eq. (20) on data:
  the number of closed-loop right-half-plane poles that the winding of ``1 + L`` over the
  measured points implies (argument principle, plant assumed stable).  A count on samples,
  **not a proof between them**;
* :func:`measured_checks` -- the certificate's checks (eq. 21, 10, 14 and the rich ``R``
  ones) on the measured points, named ``<check>_measured``, worst over each point's
  uncertainty disc where radii are given (:mod:`synth.measured.uncertainty`).

Worst case over a disc ``G = G_hat + r Delta``.  With ``K = C W_r W_a`` the closed loop
``T-bar = K G/(1 + K G)`` is a Moebius map of ``G``: the disc maps onto the disc
``(c_T, r_T)`` (:func:`~synth.measured.uncertainty.loop_discs`) and ``S-bar = 1 - T-bar``
onto ``(1 - c_T, r_T)``.  Hence, exactly, ``max |w_G T-bar| = |w_G| (|c_T| + r_T)``
(eq. 21) and ``max |Q - T-bar R| = |Q - c_T R| + |R| r_T`` (eq. 10).  Eq. (14) has ``T-bar``
in both terms (``|T-bar w_T R|`` with ``w_T = |S-bar w_G|``, eq. 16); its reported value is
the sum of the two terms' maxima, ``|Q - c_T R| + |R| r_T + |R w_G| (|c_T| + r_T)
(|1 - c_T| + r_T)`` -- an upper bound of the worst case (each term attains its own maximum,
not necessarily at the same ``Delta``), so a pass is a proof at that point.

References
----------
.. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning" (docs/references.md).
"""

from __future__ import annotations

import numpy as np

from ...certify.grid import check_from_values
from ...lti import ContinuousTF, butterworth
from ...measured import MeasuredResponse, mobius_disc
from ...result import Check
from .damping import controller_chain, loop_responses, rhp_count
from .datagrid import band_note
from .rcfit import RCGrid, r_tf

__all__ = ["disc_rc_grid", "measured_checks", "t_bar_disc"]


def t_bar_disc(spec, ki: float, omega_c_rad_s: float, m: MeasuredResponse):
    """``(c_T, r_T)``: ``T-bar`` on the measured points, the image of each point's disc (the
    module docstring; ``r_T = 0`` without radii, ``nan``/``inf`` where a disc reaches
    ``G = -1/K``).

    Parameters
    ----------
    spec : CRCSpec
    ki : float
        The law's integral gain.
    omega_c_rad_s : float
        The filters' cutoff (rad/s).
    m : MeasuredResponse
    """
    w = m.omega
    t_hat, _ = loop_responses(m, spec.law, spec.kp, ki, spec.filter_order, omega_c_rad_s, w)
    if m.radius is None:
        return t_hat, np.zeros(w.size)
    k = controller_chain(spec.law, spec.kp, ki, spec.filter_order, omega_c_rad_s, w)
    # T-bar = K G/(1 + K G)
    return mobius_disc(m.H, m.radius, k, 0.0, k, 1.0, strict=False)


def disc_rc_grid(spec, ki: float, omega_c_rad_s: float, m: MeasuredResponse,
                 omega_Q_rad_s: float) -> RCGrid:
    """The responses of eq. (22) on a member's measured points, worst over each disc.

    ``T = c_T`` and the robustness weight ``w_T = (r_T + |w_G| (|c_T| + r_T) (|1 - c_T| +
    r_T))/|c_T|``, so that ``RCGrid.terms`` sum to ``|Q - c_T R| + |R| r_T + |R w_G| (|c_T| +
    r_T)(|1 - c_T| + r_T)``: the value of ``rc_robust_stability_measured`` (the disc term
    ``|R| r_T`` of eq. 10 moved into the second term).  A fit on it is one constraint per
    member and point, linear in ``k_T`` as on the model (:mod:`.rcfit`).

    Parameters
    ----------
    spec : CRCSpec
    ki : float
        The law's integral gain.
    omega_c_rad_s : float
        The filters' cutoff (rad/s).
    m : MeasuredResponse
        A member's measurement.
    omega_Q_rad_s : float
        Cutoff of ``Q`` (rad/s).
    """
    c_t, r_t = t_bar_disc(spec, ki, omega_c_rad_s, m)
    w_g = np.abs(spec.uncertainty.response(m.omega))
    w_t = (r_t + w_g * (np.abs(c_t) + r_t) * (np.abs(1.0 - c_t) + r_t)) / np.maximum(
        np.abs(c_t), 1e-300)
    q = butterworth(spec.q_order, omega_Q_rad_s).frequency_response(m.omega)
    return RCGrid(m.omega, c_t, 1.0 - c_t, w_g, w_t, q, spec.q_order, float(omega_Q_rad_s))


def measured_checks(spec, values: dict, m: MeasuredResponse) -> list[Check]:
    """The plant-dependent checks of the certificate on the measured points ``m``.

    Parameters
    ----------
    spec : CRCSpec
    values : dict
        The design values (as :func:`~.certify.certificate` reads them).
    m : MeasuredResponse
        Continuous-time data within the task's band (:func:`in_band`).

    Returns
    -------
    list of Check
        ``damping_nyquist_measured`` (:func:`rhp_count`, bound 0.5: no closed-loop RHP pole
        counted; stands in for the pole check of eq. 20, which needs a model), then
        ``damping_robust_stability_measured`` (eq. 21), ``rc_stability_measured`` (eq. 10),
        ``rc_robust_stability_measured`` (eq. 14), ``rich_rc_robust_stability_measured``
        and ``rich_wide_q_rc_robust_stability_measured`` when those designs exist.  Each
        description reports the measured band and the largest gap (:func:`.band_note`;
        not in ``where``, which the certificate panel prints per check).
    """
    w = m.omega
    f = m.frequency_hz
    note = band_note(m, spec.band_hz)
    ki, wc = float(values["k_i"]), float(values["omega_c_rad_s"])
    wq = float(values["omega_Q_rad_s"])
    c_t, r_t = t_bar_disc(spec, ki, wc, m)
    disc = "" if m.radius is None else "; worst over each point's uncertainty disc"
    w_g = spec.uncertainty.response(w)
    q_resp = butterworth(spec.q_order, wq).frequency_response(w)
    nyq = rhp_count(m, spec.law, spec.kp, ki, spec.filter_order, wc)
    checks = [
        Check("damping_nyquist_measured", nyq, 0.5, None, int(w.size),
              "closed-loop RHP poles of T-bar counted by the winding of 1 + L (argument "
              "principle, stable plant assumed; stands in for the pole check of seed 003 "
              f"eq. 20, which needs a model), {note}"),
        check_from_values("damping_robust_stability_measured",
                          np.abs(w_g) * (np.abs(c_t) + r_t), bound=1.0, frequency_hz=f,
                          description=f"|w_G T-bar| < 1 (seed 003 eq. 21) {note}{disc}"),
    ]

    def rc_pair(r_resp, q=q_resp):
        a = np.abs(q - c_t * r_resp) + np.abs(r_resp) * r_t
        b = np.abs(r_resp * w_g) * (np.abs(c_t) + r_t) * (np.abs(1.0 - c_t) + r_t)
        return a, b

    if values.get("k_T") is not None:
        r = r_tf(float(values["k_T"]), float(values["omega_T_rad_s"]), spec.q_order,
                 wq).frequency_response(w)
        a, b = rc_pair(r)
        checks += [
            check_from_values("rc_stability_measured", a, bound=1.0, frequency_hz=f,
                              description=f"|Q - T-bar R| < 1 (seed 003 eq. 10) {note}{disc}"),
            check_from_values("rc_robust_stability_measured", a + b, bound=1.0, frequency_hz=f,
                              description=f"|Q - T-bar R| + |T-bar w_T R| < 1 (seed 003 eq. 14,"
                                          f" w_T = |S-bar w_G| by eq. 16) {note}{disc}"
                                          + (" (sum of the terms' maxima: an upper bound)"
                                             if disc else "")),
        ]
    rich = values.get("rich_R")
    if rich:
        a, b = rc_pair(ContinuousTF(rich["num"], rich["den"]).frequency_response(w))
        checks.append(check_from_values(
            "rich_rc_robust_stability_measured", a + b, bound=1.0, frequency_hz=f,
            description=f"eq. (14) for the richer R(s) {note}{disc}"))
    wide = values.get("rich_wider_q")
    if wide and wide.get("rich_R"):
        fq = float(wide["q_cutoff_hz"])
        q2 = butterworth(spec.q_order, 2 * np.pi * fq).frequency_response(w)
        rr = ContinuousTF(wide["rich_R"]["num"], wide["rich_R"]["den"]).frequency_response(w)
        a, b = rc_pair(rr, q2)
        checks.append(check_from_values(
            "rich_wide_q_rc_robust_stability_measured", a + b, bound=1.0, frequency_hz=f,
            description=f"eq. (14) for the richer R(s) with omega_Q = 2 pi {fq:g} rad/s "
                        f"{note}{disc}"))
    return checks
