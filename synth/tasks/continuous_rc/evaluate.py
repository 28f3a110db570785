"""Evaluation of a ``continuous_rc`` design: Table 5 simulations and the BBD clock (eq. 27)."""

from __future__ import annotations

import numpy as np

from ...certify.grid import verification_grid
from ...errors import ProblemError
from ...filters.analog import analog_chain
from ...harness.stages import Stage
from ...lti import ContinuousTF, butterworth
from .delay import bbd_clock_hz, optimal_delta
from .digital import digital_loop, run_scan, tustin_zpk
from .grids import rc_grid
from .rcfit import jt_curve, r_tf
from .setup import SIMULATION_NEED, Setup, simulation_model

__all__ = ["evaluate", "scan_loop"]


def _simulation(setup: Setup):
    """The setup's ``(model, model_fit, why_not)`` (computed here for a setup without one)."""
    return setup.simulation if setup.simulation is not None else simulation_model(
        setup.spec.plant)


_KEYS = ("me_um", "rmse_um", "me_rel_pct", "rmse_rel_pct")


def evaluate(setup: Setup, values: dict) -> tuple[dict, dict]:
    """Simulate PI alone and PI + RC for every scan (Table 5 layout).

    Returns ``(evaluation, artifacts)``; ``evaluation["tracking"]`` is a list of
    ``{f_p_hz, linear_range_um, k_T, J_T, me_um, rmse_um, me_rel_pct, rmse_rel_pct,
    pi_only: {...}, rmse_improvement}`` -- the scans at the designed ``k_T``, then the
    ``[[evaluation.extra]]`` rows (Table 5's ``k_T = 0.35/0.45`` when given);
    ``evaluation["bbd"]`` the clock frequency an ``N``-stage BBD needs for
    ``tilde_tau_p = tau_p - delta`` (eq. 27).

    The simulation needs a model of the plant (:func:`~.setup.simulation_model`); a plant
    that is only measured is simulated on a rational fit of its data, reported as
    ``evaluation["model_fit"]`` (its certificate stays on the measured points); one whose
    data cannot be fitted gets ``{"skipped": <why>}`` instead.

    Parameters
    ----------
    setup : Setup
    values : dict
        The designed values.
    """
    spec = setup.spec
    ev = spec.evaluation
    if ev is None or values.get("k_T") is None:
        return {}, {}
    model, model_fit, why_not = _simulation(setup)
    if model is None:
        return {"skipped": f"not simulated: {why_not}"}, {}
    fs = ev["fs_hz"]
    gb = analog_chain(model, spec.filter_order, float(values["omega_c_rad_s"]))
    ki, wq = float(values["k_i"]), float(values["omega_Q_rad_s"])
    base = digital_loop(gb, spec.kp, ki, fs)
    tracking, bbd, loops = _scans(setup, values, base)
    k_design = float(values["k_T"])
    evaluation = {"implementation": ev["implementation"], "fs_hz": fs, "tracking": tracking,
                  "rich_wider_q_tracking": _rich_scans(setup, values, gb, tracking),
                  "bbd": bbd, "bbd_stages": ev["bbd_stages"],
                  "digital_rc_stability": digital_rc_stability(
                      base, butterworth(spec.q_order, wq),
                      r_tf(k_design, float(values["omega_T_rad_s"]), spec.q_order, wq), fs,
                      spec.design_points)}
    if model_fit is not None:  # a stage known only by its data: simulated on the fit
        evaluation["model_fit"] = model_fit
    return evaluation, {"loops": loops, "baseline_loop": base}


def _periods(ev: dict, f_p: float) -> int:
    """Periods of a scan: ``duration_s`` of it, at least the window and one more."""
    return max(ev["window_periods"] + 1, int(np.ceil(ev["duration_s"] * f_p)))


def _scans(setup: Setup, values: dict, base) -> tuple[list, list, dict]:
    """``(tracking, bbd, loops)``: PI + RC against PI alone (``base``) for every scan, at the
    designed ``k_T`` and at the ``[[evaluation.extra]]`` rows' (Table 5), and the BBD clock
    of each scan's delay (eq. 27)."""
    spec = setup.spec
    ev = spec.evaluation
    k_design = float(values["k_T"])
    wq = float(values["omega_Q_rad_s"])
    runs = [(f, ev["linear_range_um"], None) for f in ev["scan_hz"]]
    runs += [(x["scan_hz"], x["linear_range_um"], x["k_T"]) for x in ev["extra"]]
    grid = rc_grid(spec, float(values["k_i"]), float(values["omega_c_rad_s"]),
                   setup.design_omega_rad_s, wq)
    tracking, bbd, loops, pi_runs = [], [], {}, {}
    for f_p, lin, k_over in runs:
        k_T = k_design if k_over is None else k_over
        loop, delta = scan_loop(setup, values, f_p, lin, k_T=k_T)
        tau = 1.0 / f_p - delta
        periods = _periods(ev, f_p)
        rc = run_scan(loop, f_p, lin, ev["h"], periods=periods,
                      window_periods=ev["window_periods"])
        if (f_p, lin) not in pi_runs:  # PI alone does not depend on k_T
            pi_runs[(f_p, lin)] = run_scan(base, f_p, lin, ev["h"], periods=periods,
                                           window_periods=ev["window_periods"])
        pi = pi_runs[(f_p, lin)]
        row = {"f_p_hz": f_p, "linear_range_um": lin, "k_T": k_T,
               "k_T_source": "design" if k_over is None else "problem file (Table 5)",
               "J_T": float(jt_curve(grid, k_T, float(values["omega_T_rad_s"]))[0]),
               "f_Q_khz": wq / 2 / np.pi / 1e3, "delta_s": delta, "periods": periods,
               **{k: rc[k] for k in _KEYS}, "diverged": rc["diverged"],
               "pi_only": {k: pi[k] for k in _KEYS}}
        row["rmse_improvement"] = (pi["rmse_um"] / rc["rmse_um"]
                                   if rc["rmse_um"] and pi["rmse_um"] else None)
        tracking.append(row)
        bbd.append({"f_p_hz": f_p, "tilde_tau_p_s": tau,
                    "f_cp_hz": bbd_clock_hz(tau, ev["bbd_stages"]),
                    "f_cp_no_offset_hz": bbd_clock_hz(1.0 / f_p, ev["bbd_stages"])})
        loops[(f_p, lin, k_T)] = loop
    return tracking, bbd, loops


def _rich_scans(setup: Setup, values: dict, gb, tracking: list) -> list[dict]:
    """Beyond the seed: the rich ``R`` at the wider ``omega_Q``, same scans (27 um), same
    law, against the Butterworth design's rows of ``tracking`` (``[]`` without one)."""
    wide = values.get("rich_wider_q")
    if not (wide and wide.get("rich_R")):
        return []
    spec = setup.spec
    ev = spec.evaluation
    wq2 = 2 * np.pi * float(wide["q_cutoff_hz"])
    q2 = butterworth(spec.q_order, wq2)
    r2 = ContinuousTF(wide["rich_R"]["num"], wide["rich_R"]["den"])
    rows = []
    for f_p in ev["scan_hz"]:
        lin = ev["linear_range_um"]
        delta = optimal_delta(f_p, spec.q_order, wq2, linear_range_um=lin, h=ev["h"])
        loop = digital_loop(gb, spec.kp, float(values["k_i"]), ev["fs_hz"], q=q2, r=r2,
                            total_delay_s=1.0 / f_p - delta, thiran_order=ev["thiran_order"])
        periods = _periods(ev, f_p)
        rc = run_scan(loop, f_p, lin, ev["h"], periods=periods,
                      window_periods=ev["window_periods"])
        base_row = next(t for t in tracking if t["f_p_hz"] == f_p
                        and t["linear_range_um"] == lin and t["k_T_source"] == "design")
        rows.append({"f_p_hz": f_p, "linear_range_um": lin,
                     "f_Q_khz": wq2 / 2 / np.pi / 1e3, "delta_s": delta,
                     **{k: rc[k] for k in _KEYS}, "diverged": rc["diverged"],
                     "rmse_vs_butterworth": (base_row["rmse_um"] / rc["rmse_um"]
                                             if rc["rmse_um"] else None)})
    return rows


def scan_loop(setup: Setup, values: dict, f_p: float, linear_range_um: float, *,
              k_T: float | None = None):
    """The digital loop of one scan (Sec. 5.2) and its delay offset ``delta*`` (Table 4).

    ``Gamma = R e^{-(tau_p - delta) s}/(1 - Q e^{-(tau_p - delta) s})`` (eq. 5) at
    ``[evaluation] fs_hz`` (:func:`.digital.digital_loop`), ``R`` at ``k_T`` (default: the
    designed one).  What :func:`evaluate` simulates and ``rc_chains`` exports.

    Parameters
    ----------
    setup : Setup
    values : dict
        The designed values.
    f_p : float
        Scan frequency (Hz).
    linear_range_um : float
        Linear range of the modified triangle (um).
    k_T : float, optional
        Gain of ``R`` (default: the designed ``k_T``).

    Returns
    -------
    loop : synth.harness.PluginLoop
    delta : float
        ``delta*`` in seconds.
    """
    spec = setup.spec
    ev = spec.evaluation
    if ev is None:
        raise ValueError("evaluation: the problem has no [evaluation] section (fs_hz of the "
                         "digital implementation)")
    wq = float(values["omega_Q_rad_s"])
    k_T = float(values["k_T"]) if k_T is None else float(k_T)
    q = butterworth(spec.q_order, wq)
    r = r_tf(k_T, float(values["omega_T_rad_s"]), spec.q_order, wq)
    delta = optimal_delta(f_p, spec.q_order, wq, linear_range_um=linear_range_um, h=ev["h"])
    model, _, why_not = _simulation(setup)
    if model is None:
        raise ProblemError(f"{SIMULATION_NEED}: {why_not}", key="plant")
    gb = analog_chain(model, spec.filter_order, float(values["omega_c_rad_s"]))
    loop = digital_loop(gb, spec.kp,
                        float(values["k_i"]), ev["fs_hz"], q=q, r=r,
                        total_delay_s=1.0 / f_p - delta, thiran_order=ev["thiran_order"])
    return loop, delta


def digital_rc_stability(base, q, r, fs_hz: float, n_design: int) -> dict:
    """Eq. (10) for the sampled loop: ``max |Q_d - T0 R_d|`` on ``[0, pi]`` (8x the design grid).

    ``T0`` is the harness's baseline complementary sensitivity of the ZOH loop and
    ``Q_d``, ``R_d`` the Tustin filters; the Thiran all-pass has unit modulus and
    drops out.  Worst value and where, as a certificate check reports it.
    """
    w = verification_grid(n_design)
    t0 = base.baseline_complementary(w)
    qd, rd = (Stage.from_factors("filter", *tustin_zpk(tf, fs_hz)).frequency_response(w)
              for tf in (q, r))
    val = np.abs(qd - t0 * rd)
    i = int(np.argmax(val))
    return {"value": float(val[i]), "bound": 1.0, "worst_frequency_hz": float(w[i] * fs_hz / 2
                                                                              / np.pi),
            "grid_points": int(w.size)}
