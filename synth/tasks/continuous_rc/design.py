"""The design of a ``continuous_rc`` problem: steps 1-4 of :mod:`synth.tasks.continuous_rc`.

The law tuned by ``J_C`` (eq. 20, :func:`.damping.tune_law`), the ``W_T`` fit of eq. (22)
(:func:`.rcfit.fit_wt`), the richer ``R(s)`` and its ``omega_Q`` sweep
(:func:`.rcfit.rich_r_socp`), the delay offsets ``delta*`` (Sec. 4.2.2,
:func:`.delay.optimal_delta`), and where the design was made for a measured plant or a
family of measurements.
"""

from __future__ import annotations

import numpy as np

from ...lti import ContinuousTF, butterworth
from ..contract import Solution
from .damping import tune_law
from .datagrid import in_band, nominal_measurement
from .delay import optimal_delta
from .grids import fit_grid
from .rcfit import dense_scalar_kT, fit_wt, r_tf, rich_r_socp
from .setup import Setup

__all__ = ["DATA_FAMILY_NOTE", "FAMILY_NOTE", "NO_FIT", "design", "inaccurate_message"]

#: ``designed_on_members["note"]`` of a family under a model and of one known only by its data.
FAMILY_NOTE = ("J_C (eq. 20): the worst over the model and every member, each one's "
               "stability constraint (poles of the model, Nyquist count on each member); the "
               "J_T fit (eq. 22): the model's design grid and every member's measured points "
               "in band_hz, worst over each point's disc (a constraint per member and point)")
DATA_FAMILY_NOTE = ("J_C (eq. 20): the worst over every member, each one's stability "
                    "constraint by the Nyquist count on its measured points (not a proof "
                    "between points); the J_T fit (eq. 22): every member's measured points "
                    "in band_hz, worst over each point's disc (a constraint per member and "
                    "point), beside the nominal member's points (the design grid)")

#: :attr:`Solution.message` when the J_T fit fails.
NO_FIT = "the J_T fit (eq. 22) found no solution"


def _tf_dict(tf: ContinuousTF) -> dict:
    return {"num": tf.num, "den": tf.den}


def design(setup: Setup, *, method: str = "cvxpy", solver: str = "CLARABEL",
           solver_options=None) -> Solution:
    """Run every design step of the module docstring of :mod:`synth.tasks.continuous_rc`.

    Parameters
    ----------
    setup : Setup
    method : {"cvxpy", "closed_form"}
        The inner problem of the ``W_T`` fit (eq. 22): SOCP or dense search.
    solver : str
    solver_options : dict, optional

    Returns
    -------
    Solution
        ``values`` holds ``k_i, omega_c_rad_s, k_T, omega_T_rad_s, J_T, Q, R, W_T,
        delta_s, ...`` (``k_T`` and the filters ``None`` when the fit failed); the
        objective is ``J_T``; ``artifacts`` ``tuning``, ``fit``, ``grid``.
    """
    spec = setup.spec
    family = setup.members if len(setup.members) > 1 else ()
    tun = _tune(setup, family)
    w = setup.design_omega_rad_s
    grid = fit_grid(setup, tun.ki, tun.omega_c_rad_s, w)
    fit = fit_wt(grid, omega_T_range_hz=spec.omega_T_range_hz, k_T_range=spec.k_T_range,
                 omega_T_points=spec.omega_T_grid, method=method, k_T_points=spec.k_T_grid,
                 solver=solver, solver_options=solver_options)
    values = _law_and_fit_values(spec, tun, fit)
    artifacts = {"tuning": tun, "fit": fit, "grid": grid}
    status = fit.status if fit.k_T is None or fit.status != "optimal" else "optimal"
    if fit.k_T is not None:
        values.update(_butterworth_values(spec, grid, fit, values["omega_Q_rad_s"]))
    values["rich_R"] = None
    values["q_cutoff_sweep"] = []
    values["rich_wider_q"] = None
    if spec.rich_R and fit.k_T is not None:
        values.update(_rich_values(setup, tun, grid, fit, solver, solver_options))
    values["delta_s"] = _delta_values(spec, values["omega_Q_rad_s"])
    values["design_grid_points"] = int(w.size)
    values.update(_designed_on(setup, family))
    values["fit"]["inaccurate_near_optimum_hz"] = [
        x / (2 * np.pi) for x in fit.inaccurate_near_optimum_rad_s]
    message = NO_FIT if values.get("k_T") is None else inaccurate_message(fit, solver)
    return Solution(values=values, status=status, objective=values.get("J_T"),
                    message=message, artifacts=artifacts)


def _tune(setup: Setup, family: tuple):
    """Step 1: the law tuned by ``J_C`` (eq. 20), :func:`.damping.tune_law`.

    A family under a model is tuned on the model and its members; else on the plant (a
    data-only family stands for its members in ``tune_law``).
    """
    spec = setup.spec
    plants = (spec.plant,) + family if family and setup.has_model else spec.plant
    return tune_law(plants, spec.law, spec.kp,
                    spec.filter_order, ki_range=spec.ki_range,
                    cutoff_range_hz=spec.cutoff_range_hz, grid=spec.tuning_grid,
                    l2_max_hz=spec.l2_max_hz, l2_points=spec.l2_points)


def _law_and_fit_values(spec, tun, fit) -> dict:
    """The values of steps 1-2: the tuned law, ``Q``'s order and cutoff, the ``W_T`` fit."""
    wq = 2 * np.pi * spec.q_cutoff_hz
    return {
        "law": spec.law, "filter_order": spec.filter_order, "kp": spec.kp,
        "k_i": tun.ki, "omega_c_rad_s": tun.omega_c_rad_s, "J_C": tun.J_C,
        "tuning_grid_optimum": {"k_i": tun.grid_ki, "omega_c_rad_s": tun.grid_omega_c_rad_s,
                                "J_C": tun.grid_J_C},
        "closed_loop_max_pole_real": tun.max_pole_real,
        **({} if tun.rhp_count is None else {"closed_loop_rhp_count": tun.rhp_count}),
        "n_r": spec.q_order, "omega_Q_rad_s": wq,
        "k_T": fit.k_T, "omega_T_rad_s": fit.omega_T_rad_s, "J_T": fit.J_T,
        "fit": {"n_solves": fit.n_solves, "n_inaccurate_scan_solves": fit.n_inaccurate,
                "solver_seconds": fit.solve_seconds,
                "omega_T_scan_rad_s": fit.omega_T_axis_rad_s, "J_T_scan": fit.J_T_profile,
                "k_T_scan": fit.k_T_profile},
        "w_G": _tf_dict(spec.uncertainty.transfer_function()),
    }


def _butterworth_values(spec, grid, fit, wq: float) -> dict:
    """Step 2's filters ``Q``, ``R``, ``W_T`` (eq. 11), and the other inner method at the
    same ``omega_T`` (CVXPY vs dense search, a cross-check)."""
    other_k, other_j = dense_scalar_kT(grid, fit.omega_T_rad_s, spec.k_T_range,
                                       points=spec.k_T_grid)
    q = butterworth(spec.q_order, wq)
    r = r_tf(fit.k_T, fit.omega_T_rad_s, spec.q_order, wq)
    wt = butterworth(spec.q_order, fit.omega_T_rad_s, dc_gain=1.0 / fit.k_T)
    return {"dense_search_at_omega_T": {"k_T": other_k, "J_T": other_j},
            "Q": _tf_dict(q), "R": _tf_dict(r), "W_T": _tf_dict(wt)}


def _rich_values(setup: Setup, tun, grid, fit, solver, solver_options) -> dict:
    """Step 3 (beyond the seed): the richer ``R(s)``, its ``omega_Q`` sweep against the
    Butterworth design, and the widest ``omega_Q`` at which it keeps ``J_T*``."""
    spec = setup.spec
    rich, j_rich, res = rich_r_socp(grid, solver=solver, solver_options=solver_options)
    out = {"rich_R": None if rich is None else {**_tf_dict(rich), "J_T": j_rich,
                                                "status": res.status},
           "q_cutoff_sweep": []}
    for fq in spec.q_cutoff_sweep_hz:
        g2 = fit_grid(setup, tun.ki, tun.omega_c_rad_s, setup.design_omega_rad_s,
                      2 * np.pi * fq)
        # the Butterworth side of the sweep by the dense search (it agrees with the
        # SOCP to ~1e-9 in k_T, see the tests) to keep the sweep cheap
        f2 = fit_wt(g2, omega_T_range_hz=spec.omega_T_range_hz, k_T_range=spec.k_T_range,
                    omega_T_points=spec.omega_T_grid, method="closed_form",
                    k_T_points=spec.k_T_grid)
        r2, j2, _ = rich_r_socp(g2, solver=solver, solver_options=solver_options)
        out["q_cutoff_sweep"].append({"q_cutoff_hz": fq, "J_T_butterworth": f2.J_T,
                                      "k_T": f2.k_T, "omega_T_rad_s": f2.omega_T_rad_s,
                                      "J_T_rich": j2,
                                      "rich_R": None if r2 is None else _tf_dict(r2)})
    # the widest omega_Q at which the rich R keeps the Butterworth design's J_T*
    ok = [x for x in out["q_cutoff_sweep"]
          if x["J_T_rich"] is not None and x["J_T_rich"] <= fit.J_T]
    out["rich_wider_q"] = max(ok, key=lambda x: x["q_cutoff_hz"]) if ok else None
    return out


def _delta_values(spec, wq: float) -> list[dict]:
    """Step 4: the delay offset ``delta*`` of every ``[delay] scan_hz`` (Sec. 4.2.2)."""
    return [{"f_p_hz": f, "delta_s": optimal_delta(f, spec.q_order, wq,
                                                   linear_range_um=spec.delay_linear_range_um,
                                                   h=spec.delay_h)}
            for f in spec.delay_scan_hz]


def _designed_on(setup: Setup, family: tuple) -> dict:
    """Where a design for a family or a plant known only by its data was made: the
    members (``designed_on_members``) and the measured points (``designed_on``)."""
    spec = setup.spec
    out = {}
    if family:   # designed for every member: say on which points
        out["designed_on_members"] = {
            "members": [x.source for x in family], "points": [len(x) for x in family],
            "note": FAMILY_NOTE if setup.has_model else DATA_FAMILY_NOTE}
    if not setup.has_model:   # designed from the data: say on which points
        m = setup.measurement
        m = in_band(nominal_measurement(spec.plant), spec.band_hz) if m is None else m
        if family:   # the design grid's member
            out["designed_on_members"]["nominal_member"] = {
                "index": spec.plant.nominal + 1, "source": m.source,
                "why": spec.plant.nominal_reason[0]}
        out["designed_on"] = {"measurement": m.source, "band_hz": list(m.band_hz),
                              "points": len(m), "largest_gap_hz": m.largest_gap_hz,
                              "note": "J_C (eq. 20) and the J_T fit (eq. 22) on the "
                                      "measured points; eq. (20)'s stability by the "
                                      "Nyquist count on them (not a proof between "
                                      "points)"}
    return out


def inaccurate_message(fit, solver: str) -> str:
    """The status message naming the ``optimal_inaccurate`` inner solves that shaped the fit
    (the chosen ``omega_T`` and its neighbours, :func:`.rcfit.shaping_points`); ``""``
    when there were none.

    Parameters
    ----------
    fit : WTFit
        The ``W_T`` fit (:func:`.rcfit.fit_wt`).
    solver : str
        The solver named in the advice.
    """
    bad = fit.inaccurate_near_optimum_rad_s
    if not bad:
        return ""

    def which(x):
        return "the chosen omega_T" if x == fit.omega_T_rad_s else "a neighbour of the chosen"

    pts = ", ".join(f"omega_T = 2 pi {x / (2 * np.pi):.2f} rad/s ({which(x)})" for x in bad)
    return (f"optimal_inaccurate inner solves of the J_T fit (eq. 22) shaped the result: "
            f"{pts}; of {fit.n_solves} solves, {fit.n_inaccurate} inaccurate in the scan. "
            f"Try another solver than {solver} or tighter tolerances in solver_options")
