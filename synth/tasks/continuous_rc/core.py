"""The steps of the ``continuous_rc`` contract: setup, design (tuning, W_T fit, rich R,
delay), certificate."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import ProblemError
from ...harness.certify import merge_members, verification_grid_log
from ...harness.continuum_s import imaginary_axis_check
from ...lti import ContinuousTF, butterworth
from ...plant import design_model, measurements_of
from ...result import Certificate, Check
from ..contract import Solution
from .damping import closed_loop_poles, loop_responses, tune_law
from .datagrid import in_band, nominal_measurement, on_grid
from .delay import optimal_delta
from .digital import analog_chain
from .measured import disc_rc_grid, measured_checks
from .rational import eq10_term, eq14_terms, eq21_terms, loop_polynomials
from .rcfit import RCGrid, dense_scalar_kT, fit_wt, r_tf, rich_r_socp
from .spec import CRCSpec

__all__ = ["CRCSetup", "certificate", "design", "design_grid", "g_bar", "rc_grid", "setup"]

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


@dataclass(frozen=True)
class CRCSetup:
    """What the design and the certificate of a ``continuous_rc`` problem start from.

    The law ``(k_i, omega_c)`` is itself designed (eq. 20), so there is no fixed baseline
    loop to check here: its stability is the ``damping_stability`` check.

    Attributes
    ----------
    spec : CRCSpec
    design_omega_rad_s : ndarray
        The log grid of eq. (22) (``band_hz``, ``design_points``); for a measured plant
        without a model its measured frequencies within ``band_hz``, a data-only family's
        nominal member's (:func:`design_grid`).
    verification_omega_rad_s : ndarray
        The certificate's grid, 8x denser (the measured grid for a measured plant only).
    measurement : MeasuredResponse or None
        The plant's measurement within ``band_hz``: the ``_measured`` checks evaluate on
        it (``None`` for a model that was not measured).
    simulation : tuple or None
        ``(model, model_fit, why_not)`` for the time simulation, computed once here when the
        problem has an ``[evaluation]`` (:func:`.core.simulation_model`): the plant's
        model (``model_fit = None``), or for a plant known only by its data a rational fit
        of the measurement (``model_fit`` its ``to_dict()``), or ``(None, None,
        message)`` when no fit could be made.  ``None`` without ``[evaluation]``.
    members : tuple of MeasuredResponse
        Every measurement within ``band_hz`` (``(measurement,)`` for one; a family's
        members, ``[plant.measured] files = [...]``, with ``measurement = None``).
    """

    spec: CRCSpec
    design_omega_rad_s: np.ndarray
    verification_omega_rad_s: np.ndarray
    measurement: object = None
    simulation: tuple | None = None
    members: tuple = ()

    @property
    def plant(self):
        """The continuous stage ``G(s)`` (:class:`synth.plant.Plant`)."""
        return self.spec.plant

    @property
    def has_model(self) -> bool:
        """Whether the plant has a parametric model (else it is only measured)."""
        return self.spec.plant.model is not None


#: What the time simulation needs a model for (the message of a measured plant).
SIMULATION_NEED = ("the time simulation of the digital implementation (seed 003 Sec. 5.2: "
                   "the ZOH sampling of W_r G W_a)")


def simulation_model(plant):
    """``(model, model_fit, why_not)``: the continuous model the time simulation runs on.

    The one place the simulation asks for a model (:func:`synth.plant.design_model`): the
    plant's own (``model_fit = None``), or for a plant known only by its measurement a
    rational s-domain fit of the measurement, over its ``[plant.fit] band_hz`` or all of it
    (:func:`synth.measured.fit.fit_model`; ``model_fit`` its order, error and band).  A
    measurement that cannot be fitted gives ``(None, None, message)`` and :func:`evaluate`
    skips the simulation with the message.
    :func:`.core.setup` calls it once (``CRCSetup.simulation``); :func:`evaluate` and
    :func:`scan_loop` read that.
    """
    try:
        model, fit = design_model(plant, needed_for=SIMULATION_NEED)
    except ProblemError as exc:
        return None, None, exc.detail
    return model, fit, None


def setup(spec: CRCSpec) -> CRCSetup:
    """The grids of ``spec`` (the task has no options; bad input fails in ``parse_spec``).

    Examples
    --------
    >>> from synth.problem import load_problem
    >>> from pathlib import Path
    >>> import synth
    >>> root = Path(synth.__file__).resolve().parents[1]
    >>> st = setup(load_problem(root / "problems" / "continuous_rc.toml").spec)
    >>> st.verification_omega_rad_s.size == 8 * (st.design_omega_rad_s.size - 1) + 1
    True
    """

    lo, hi = spec.band_hz
    members = tuple(in_band(x, spec.band_hz) for x in measurements_of(spec.plant))
    m = members[0] if len(members) == 1 else None
    sim = None if spec.evaluation is None else simulation_model(spec.plant)
    if spec.plant.model is None:   # only measured: design and certify on the data
        w = design_grid(spec)
        return CRCSetup(spec, w, w, m, sim, members)
    return CRCSetup(spec, design_grid(spec),
                    verification_grid_log(2 * np.pi * lo, 2 * np.pi * hi, spec.design_points),
                    m, sim, members)


def g_bar(spec: CRCSpec, omega_c_rad_s: float) -> ContinuousTF:
    """``G-bar = W_r G W_a`` (eq. 6) of ``spec``'s plant and filters (:func:`.analog_chain`)."""
    return analog_chain(spec.plant, spec.filter_order, omega_c_rad_s)


def _fit_grid(setup: CRCSetup, k_i: float, omega_c_rad_s: float, omega_rad_s,
              omega_Q_rad_s: float | None = None) -> RCGrid:
    """The points of the J_T fit: :func:`rc_grid` on ``omega_rad_s``, and for a family of
    measurements every member's measured points too, worst over each disc
    (:func:`.measured.disc_rc_grid`; a constraint per member and point)."""
    spec = setup.spec
    grid = rc_grid(spec, k_i, omega_c_rad_s, omega_rad_s, omega_Q_rad_s)
    if len(setup.members) < 2:
        return grid
    wq = 2 * np.pi * spec.q_cutoff_hz if omega_Q_rad_s is None else omega_Q_rad_s
    return RCGrid.stack([grid] + [disc_rc_grid(spec, k_i, omega_c_rad_s, m, wq)
                                  for m in setup.members])


def rc_grid(spec: CRCSpec, k_i: float, omega_c_rad_s: float, omega_rad_s,
            omega_Q_rad_s: float | None = None) -> RCGrid:
    """Responses of eq. (22) on ``omega_rad_s`` for the tuned law.

    A measured plant without a model: ``omega_rad_s`` is a subset of its measured grid.
    """
    t, s = loop_responses(on_grid(spec.plant, omega_rad_s), spec.law, spec.kp, k_i,
                          spec.filter_order, omega_c_rad_s, omega_rad_s)
    wq = 2 * np.pi * spec.q_cutoff_hz if omega_Q_rad_s is None else omega_Q_rad_s
    return RCGrid.build(omega_rad_s, t, s, spec.uncertainty.response(omega_rad_s),
                        spec.q_order, wq)


def design_grid(spec: CRCSpec) -> np.ndarray:
    """The grid of eq. (22): ``design_points`` log-spaced over ``band_hz`` (rad/s), or the
    measured frequencies within ``band_hz`` of a plant that is only measured.

    A family known only by its data: its nominal member's measured frequencies
    (:func:`.datagrid.nominal_measurement`).  A plant without a model is known only at
    measured points, and the loop formulas on this grid (:func:`rc_grid`, the evaluation's
    ``J_T`` curve) read the plant's response, which for a family is the nominal member's
    on its own grid (:class:`~synth.measured.family.MeasuredFamily`); the member the
    simulation's model is fitted to (:func:`synth.plant.design_model`) is the same one.
    The other members enter the fit on their own points (:func:`_fit_grid`), so their
    grids may differ from it.
    """
    lo, hi = spec.band_hz
    if spec.plant.model is None:
        return in_band(nominal_measurement(spec.plant), spec.band_hz).omega
    return 2 * np.pi * np.geomspace(lo, hi, spec.design_points)


def _tf_dict(tf: ContinuousTF) -> dict:
    return {"num": tf.num, "den": tf.den}


def design(setup: CRCSetup, *, method: str = "cvxpy", solver: str = "CLARABEL",
           solver_options=None) -> Solution:
    """Run every design step of the module docstring of :mod:`synth.tasks.continuous_rc`.

    Parameters
    ----------
    setup : CRCSetup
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
    # a family under a model: the model and its members; else the plant (a data-only
    # family stands for its members in tune_law)
    plants = (spec.plant,) + family if family and setup.has_model else spec.plant
    tun = tune_law(plants, spec.law, spec.kp,
                   spec.filter_order, ki_range=spec.ki_range,
                   cutoff_range_hz=spec.cutoff_range_hz, grid=spec.tuning_grid,
                   l2_max_hz=spec.l2_max_hz, l2_points=spec.l2_points)
    w = setup.design_omega_rad_s
    grid = _fit_grid(setup, tun.ki, tun.omega_c_rad_s, w)
    fit = fit_wt(grid, omega_T_range_hz=spec.omega_T_range_hz, k_T_range=spec.k_T_range,
                 omega_T_points=spec.omega_T_grid, method=method, k_T_points=spec.k_T_grid,
                 solver=solver, solver_options=solver_options)
    wq = 2 * np.pi * spec.q_cutoff_hz
    values = {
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
    artifacts = {"tuning": tun, "fit": fit, "grid": grid}
    status = fit.status if fit.k_T is None or fit.status != "optimal" else "optimal"
    if fit.k_T is not None:
        # the other inner method at the same omega_T (CVXPY vs dense search, a cross-check)
        other_k, other_j = dense_scalar_kT(grid, fit.omega_T_rad_s, spec.k_T_range,
                                           points=spec.k_T_grid)
        values["dense_search_at_omega_T"] = {"k_T": other_k, "J_T": other_j}
        q = butterworth(spec.q_order, wq)
        r = r_tf(fit.k_T, fit.omega_T_rad_s, spec.q_order, wq)
        wt = butterworth(spec.q_order, fit.omega_T_rad_s, dc_gain=1.0 / fit.k_T)
        values.update({"Q": _tf_dict(q), "R": _tf_dict(r), "W_T": _tf_dict(wt)})
    values["rich_R"] = None
    values["q_cutoff_sweep"] = []
    values["rich_wider_q"] = None
    if spec.rich_R and fit.k_T is not None:
        rich, j_rich, res = rich_r_socp(grid, solver=solver, solver_options=solver_options)
        values["rich_R"] = None if rich is None else {**_tf_dict(rich), "J_T": j_rich,
                                                      "status": res.status}
        for fq in spec.q_cutoff_sweep_hz:
            g2 = _fit_grid(setup, tun.ki, tun.omega_c_rad_s, w, 2 * np.pi * fq)
            # the Butterworth side of the sweep by the dense search (it agrees with the
            # SOCP to ~1e-9 in k_T, see the tests) to keep the sweep cheap
            f2 = fit_wt(g2, omega_T_range_hz=spec.omega_T_range_hz, k_T_range=spec.k_T_range,
                        omega_T_points=spec.omega_T_grid, method="closed_form",
                        k_T_points=spec.k_T_grid)
            r2, j2, _ = rich_r_socp(g2, solver=solver, solver_options=solver_options)
            values["q_cutoff_sweep"].append({"q_cutoff_hz": fq, "J_T_butterworth": f2.J_T,
                                             "k_T": f2.k_T, "omega_T_rad_s": f2.omega_T_rad_s,
                                             "J_T_rich": j2,
                                             "rich_R": None if r2 is None else _tf_dict(r2)})
        # the widest omega_Q at which the rich R keeps the Butterworth design's J_T*
        ok = [x for x in values["q_cutoff_sweep"]
              if x["J_T_rich"] is not None and x["J_T_rich"] <= fit.J_T]
        values["rich_wider_q"] = max(ok, key=lambda x: x["q_cutoff_hz"]) if ok else None
    values["delta_s"] = [
        {"f_p_hz": f, "delta_s": optimal_delta(f, spec.q_order, wq,
                                               linear_range_um=spec.delay_linear_range_um,
                                               h=spec.delay_h)}
        for f in spec.delay_scan_hz]
    values["design_grid_points"] = int(w.size)
    if family:   # designed for every member: say on which points
        values["designed_on_members"] = {
            "members": [x.source for x in family], "points": [len(x) for x in family],
            "note": FAMILY_NOTE if setup.has_model else DATA_FAMILY_NOTE}
    if not setup.has_model:   # designed from the data: say on which points
        m = setup.measurement
        m = in_band(nominal_measurement(spec.plant), spec.band_hz) if m is None else m
        if family:   # the design grid's member
            values["designed_on_members"]["nominal_member"] = {
                "index": spec.plant.nominal + 1, "source": m.source,
                "why": spec.plant.nominal_reason[0]}
        values["designed_on"] = {"measurement": m.source, "band_hz": list(m.band_hz),
                                 "points": len(m), "largest_gap_hz": m.largest_gap_hz,
                                 "note": "J_C (eq. 20) and the J_T fit (eq. 22) on the "
                                         "measured points; eq. (20)'s stability by the "
                                         "Nyquist count on them (not a proof between "
                                         "points)"}
    values["fit"]["inaccurate_near_optimum_hz"] = [
        x / (2 * np.pi) for x in fit.inaccurate_near_optimum_rad_s]
    message = NO_FIT if values.get("k_T") is None else inaccurate_message(fit, solver)
    return Solution(values=values, status=status, objective=values.get("J_T"),
                    message=message, artifacts=artifacts)


def inaccurate_message(fit, solver: str) -> str:
    """The status message naming the ``optimal_inaccurate`` inner solves that shaped the fit
    (the chosen ``omega_T`` and its neighbours, :func:`.rcfit.shaping_points`); ``""``
    when there were none."""
    bad = fit.inaccurate_near_optimum_rad_s
    if not bad:
        return ""

    def which(x):
        return "the chosen omega_T" if x == fit.omega_T_rad_s else "a neighbour of the chosen"

    pts = ", ".join(f"omega_T = 2 pi {x / (2 * np.pi):.2f} rad/s ({which(x)})" for x in bad)
    return (f"optimal_inaccurate inner solves of the J_T fit (eq. 22) shaped the result: "
            f"{pts}; of {fit.n_solves} solves, {fit.n_inaccurate} inaccurate in the scan. "
            f"Try another solver than {solver} or tighter tolerances in solver_options")


def certificate(setup: CRCSetup, values: dict) -> Certificate:
    """Checks of eq. (10), (14) and (21) on a log grid 8x denser than the design grid.

    Also the closed-loop stability of ``T-bar`` (the constraint of eq. 20) as
    ``damping_stability``: largest real part of its poles (rad/s), bound 0.  Everything
    designed is read from ``values`` (plain JSON types are fine); without a ``k_T`` (a
    failed fit) only the checks of the law are made.

    When the plant was measured, the same checks on the measured points follow, named
    ``<check>_measured`` (:func:`~.measured.measured_checks`), with
    ``damping_nyquist_measured`` in place of the pole check; a plant that is only measured
    has only those.
    """
    spec = setup.spec
    checks = _model_checks(setup, values) if setup.has_model else []
    members = setup.members or (() if setup.measurement is None else (setup.measurement,))
    if members:   # one measurement: its checks; a family: the worst member's, all listed
        checks += merge_members([measured_checks(spec, values, m) for m in members],
                                [m.source for m in members])
    return Certificate(tuple(checks))


def _model_checks(setup: CRCSetup, values: dict) -> list[Check]:
    """The checks on the model (all of them when the plant was not measured).

    The frequency checks are proven over every ``omega >= 0``
    (:func:`synth.harness.continuum_s.imaginary_axis_check` on the rational forms of
    :mod:`.rational`): ``grid_value`` is the sampled check on the verification grid,
    ``value`` the refined worst value, ``bound_between_points`` the rise bound.
    """
    spec = setup.spec
    w = setup.verification_omega_rad_s
    ki, wc = float(values["k_i"]), float(values["omega_c_rad_s"])
    grid = rc_grid(spec, ki, wc, w, float(values["omega_Q_rad_s"]))
    poles = closed_loop_poles(spec.plant, spec.law, spec.kp, ki, spec.filter_order, wc)
    loop = loop_polynomials(spec, ki, wc)
    w_g = spec.uncertainty.transfer_function()
    q = butterworth(spec.q_order, float(values["omega_Q_rad_s"]))

    def proven(name, terms, sampled, description):
        return imaginary_axis_check(name, terms, bound=1.0, omega_rad_s=w, values=sampled,
                                    description=description)

    checks = [
        Check("damping_stability", float(np.max(poles.real)), 0.0, None, int(poles.size),
              "max Re(lambda) of the closed loop T-bar < 0 (seed 003 eq. 20 constraint), rad/s"),
        proven("damping_robust_stability", eq21_terms(loop, w_g), np.abs(grid.w_G * grid.T),
               "|w_G T-bar| < 1 (seed 003 eq. 21)"),
    ]
    if values.get("k_T") is not None:
        r_sys = r_tf(float(values["k_T"]), float(values["omega_T_rad_s"]), spec.q_order,
                     float(values["omega_Q_rad_s"]))
        a, b = grid.terms(r_sys.frequency_response(w))
        checks += [
            proven("rc_stability", [eq10_term(loop, q, r_sys)], a,
                   "|Q - T-bar R| < 1 (seed 003 eq. 10)"),
            proven("rc_robust_stability", eq14_terms(loop, q, r_sys, w_g), a + b,
                   "|Q - T-bar R| + |T-bar w_T R| < 1 (seed 003 eq. 14, w_T = |S-bar w_G| by "
                   "eq. 16)"),
        ]
    rich = values.get("rich_R")
    if rich:
        rr = ContinuousTF(rich["num"], rich["den"])
        a, b = grid.terms(rr.frequency_response(w))
        checks.append(proven(
            "rich_rc_robust_stability", eq14_terms(loop, q, rr, w_g), a + b,
            "eq. (14) for the richer R(s) (free numerator over the poles of Q)"))
    wide = values.get("rich_wider_q")
    if wide and wide.get("rich_R"):
        wq2 = 2 * np.pi * float(wide["q_cutoff_hz"])
        g2 = rc_grid(spec, ki, wc, w, wq2)
        rich = ContinuousTF(wide["rich_R"]["num"], wide["rich_R"]["den"])
        a, b = g2.terms(rich.frequency_response(w))
        checks.append(proven(
            "rich_wide_q_rc_robust_stability",
            eq14_terms(loop, butterworth(spec.q_order, wq2), rich, w_g), a + b,
            f"eq. (14) for the richer R(s) with omega_Q = 2 pi "
            f"{float(wide['q_cutoff_hz']):g} rad/s"))
    return checks
