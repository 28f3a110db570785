"""Setup and design of the MRC low-pass filter (seed 001 eq. 12, 18, 21); the certificate is
:mod:`.certify`.

How each constraint of eq. (21) enters the convex programs
---------------------------------------------------------
* Stability, eq. (12): ``|q| < |L_s|`` -- a bound on the real ``q(omega)``.
* Robust stability, eq. (18): ``|Delta_p| < 1/|T|`` where ``T`` (eq. 13) depends on
  ``q``, the period ``N`` and ``beta``.  Taking the supremum of ``|T|`` over the
  phase of ``z^-N`` (exact, :func:`~.bounds.worst_phase_T`) makes the condition
  hold for every scan frequency; at each frequency it is then *exactly* the
  interval ``|q(omega)| < R(omega)`` (:func:`~.bounds.robust_bound`), valid for every
  ``beta`` in ``[0, 1)``.  So the robust bound is an exact convex (linear) form.
* Roll-off: ``|q(omega_h)| <= lambda``.

All bounds are tightened by the factor ``1 - margin`` on the design grid; the
certificate re-evaluates the untightened conditions on a grid 8x denser.

Measured stages
--------------------------
When the plant has a measurement (``[plant.measured]``, or ``kind = "frd"`` /
``"records"``), :class:`~.bounds.MeasuredBounds` evaluates ``L_s`` and ``R`` with the
measured ``P`` on the measured frequencies, worst over the uncertainty discs, and the
certificate adds ``stability_eq12_measured`` and ``robust_stability_eq18_measured``
(``fir_`` ones too) beside the model checks: the loop closed on the data, on the measured
points only.  ``[lowpass] bounds_from`` says where the LPs take their bounds: ``"model"``
(the design grid; default when there is a model), ``"measured"`` (a constraint per
measured point; default and only choice for a plant given only by its measurement) or
``"both"``.  A family of measurements (``[plant.measured] files = [...]``) gives one
:class:`~.bounds.MeasuredBounds` per member: the LPs take every member's points (the
bounds are per frequency, so one constraint per member and point keeps them LPs), and each
``_measured`` check is the worst over the members, with every member's value, margin and
worst frequency in ``where["members"]`` and the worst member named.  ``P_ZPET`` (eq. 5),
the baseline pole check and the simulations need a model:
:func:`design_model` is the one place that gets it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import ProblemError
from ...harness import PluginLoop
from ...harness.certify import refine_count
from ...lti import DiscreteTF, pi_controller, zero_phase_taps
from ...plant import design_model as fit_or_model
from ...plant import measurements_of
from ...result import Check
from ...zpetc import ZPETC, zpetc
from ..contract import Solution, baseline_loop
from .bounds import (
    LoopResponses,
    MeasuredBounds,
    MultiplicativeUncertainty,
    robust_bound,
)
from .evaluate import mrc_loop
from .lowpass import (
    FamilyRowsLP,
    design_fir,
    family_closed_form,
    family_cutoff,
    family_limits,
    family_response,
    fir_cutoff,
)
from .slack import SLACK_TOL
from .spec import MRCSpec

__all__ = ["Setup", "setup", "design", "design_model", "family_taps"]

#: What needs a model of the plant in this task (the one call of :func:`design_model`).
MODEL_NEEDED_FOR = "the ZPETC inverse P_ZPET of seed 001 eq. 5"


def design_model(plant):
    """``(model, fit_info)``: the parametric model the design needs (``P_ZPET``, the baseline
    poles, simulations).

    The one place of this task that asks for a model (:func:`synth.plant.design_model`): the
    plant's own, or for a measured-only plant (``kind = "frd"``) a rational fit of the data
    (``fit_info`` its order, delay and error; the design is then certified on the data).
    """
    return fit_or_model(plant, needed_for=MODEL_NEEDED_FOR)


@dataclass(frozen=True)
class Setup:
    """Everything derived from the problem before the filter design.

    Attributes
    ----------
    spec : MRCSpec
    model : synth.lti.DiscreteTF
        The plant's parametric model (:func:`synth.plant.require_model`): the ZPETC
        inverse and the time simulations need it.
    controller : synth.lti.DiscreteTF
        The PI ``C(z) = kp + ki Ts/(z - 1)`` (Sec. III-C).
    loop : synth.harness.PluginLoop
        The PI baseline loop (no RC); the CRC and MRC loops are built from it
        (:func:`~.evaluate.mrc_loop`).
    baseline_check : synth.result.Check
        ``baseline_stability`` of :func:`synth.tasks.contract.baseline_loop`.
    inverse : synth.zpetc.ZPETC
        ``P_ZPET`` of eq. (5) (``B_u(1)^2`` normalisation), ``m = r + n_u`` (eq. 6).
    uncertainty : MultiplicativeUncertainty
    fir : bool
        The option ``fir``: also design the general zero-phase FIR.
    measured : MeasuredBounds or None
        The bounds on the plant's measured frequencies (``None`` without a measurement);
        the first member's for a family.
    members : tuple of MeasuredBounds
        One per measurement (``()`` without one; several for a family,
        :func:`synth.plant.measurements_of`).
    """

    spec: MRCSpec
    model: DiscreteTF
    controller: DiscreteTF
    loop: PluginLoop
    baseline_check: Check
    inverse: ZPETC
    uncertainty: MultiplicativeUncertainty
    fir: bool = True
    measured: MeasuredBounds | None = None
    model_fit: dict | None = None
    members: tuple = ()

    @property
    def fs_hz(self) -> float:
        return self.spec.fs_hz

    @property
    def m(self) -> int:
        return self.inverse.m

    def omega_h(self) -> float:
        return 2.0 * np.pi * self.spec.rolloff_hz / self.fs_hz

    def hz(self, omega):
        return np.asarray(omega) * self.fs_hz / (2.0 * np.pi)


def setup(spec: MRCSpec, *, fir: bool = True) -> Setup:
    """PI, its baseline loop and stability check (Theorem 1's assumption), ``P_ZPET``
    (eq. 5) and ``m`` (eq. 6).

    Parameters
    ----------
    spec : MRCSpec
    fir : bool, default True
        Also design the general zero-phase FIR (``False`` skips its bisection).

    Raises
    ------
    synth.ProblemError
        The PI baseline loop is unstable, or the plant has no parametric model.
    """
    ctrl = pi_controller(spec.kp, spec.ki, spec.fs_hz)
    model, model_fit = design_model(spec.plant)
    loop, check = baseline_loop(model, ctrl, what="PI baseline loop of seed 001")
    inv = zpetc(model, normalisation="dc")
    unc = MultiplicativeUncertainty(spec.r0, spec.r_inf, spec.unity_hz, spec.fs_hz)
    members = []
    unit = mrc_loop(loop, inv, [1.0], 0, inv.m, "CRC")  # q = 1: the CRC small gain / |q|
    for data in measurements_of(spec.plant):
        try:
            members.append(MeasuredBounds.build(data, ctrl, inv, unc, unit))
        except ValueError as exc:
            raise ProblemError(str(exc), key="plant") from None
    return Setup(spec=spec, model=model, controller=ctrl, loop=loop, baseline_check=check,
                 inverse=inv, uncertainty=unc, fir=bool(fir),
                 measured=members[0] if members else None, model_fit=model_fit,
                 members=tuple(members))


def _bounds(st: Setup, omega):
    resp = LoopResponses(st.spec.plant, st.controller, st.inverse, omega)
    dp = st.uncertainty.magnitude(omega)
    r = robust_bound(resp, dp)
    return resp, dp, r


def _design_bounds(st: Setup):
    """``(omega, L_s, R, on_data)`` of the LPs (``[lowpass] bounds_from``).

    ``"model"``: the design grid (``on_data = None``; exactly the model-only design);
    ``"measured"``: the measured points; ``"both"``: the two merged and sorted, with
    ``on_data`` marking the measured ones.
    """
    sp = st.spec
    parts = []
    if sp.bounds_from in ("model", "both"):
        omega = np.linspace(0.0, np.pi, sp.grid_points)[1:]  # q(0) = 1 always; L_s = inf there
        resp, _, r = _bounds(st, omega)
        if sp.bounds_from == "model":
            return omega, resp.ls, r, None
        parts.append((omega, resp.ls, r, np.zeros(omega.shape, bool)))
    for mb in st.members:  # one constraint per member and measured point
        parts.append((mb.omega, mb.ls, mb.r, np.ones(mb.omega.shape, bool)))
    omega, ls, r, on_data = (np.concatenate(x) for x in zip(*parts, strict=True))
    order = np.argsort(omega, kind="stable")
    return omega[order], ls[order], r[order], on_data[order]


#: ``Solution.message`` of the statuses without a design.
MESSAGES = {"infeasible": "no exponent i in 1..i_max satisfies the bounds of eq. (21)",
            "unbounded": "the bounds never force |q| down to cutoff_gain: no finite cutoff "
                         "(tighten lambda)"}


def design(st: Setup, *, method: str, solver: str, solver_options=None) -> Solution:
    """Run the per-``i`` designs of eq. (21) and (option ``fir``) the general FIR.

    Parameters
    ----------
    st : Setup
    method : {"cvxpy", "closed_form"}
        One LP per ``i``, or its closed-form interval end (the FIR bisection solves LPs
        with ``solver`` in both).
    solver : str
    solver_options : dict, optional

    Returns
    -------
    synth.tasks.contract.Solution
        ``values`` holds ``a, b, i, cutoff_hz, n_q, q_taps, per_order, fir, paper_filter``
        and the loop data (``m, n_u, r, beta, p_zpet``, ...); the objective is the cutoff
        (Hz).  ``infeasible``: no ``i`` meets the bounds; ``unbounded``: ``|q|`` never falls
        to ``cutoff_gain``; ``solver_error`` / ``optimal_inaccurate``: the FIR search stopped
        on a solve / returned the taps of an inaccurate one (the family's design stands;
        ``message`` names the solve).  ``values["solver_notes"]`` lists every solve that did
        not give an answer and what was done instead (:func:`~.lowpass.design_fir`).
    """
    sp = st.spec
    omega, ls, r, on_data = _design_bounds(st)
    shrink = 1.0 - sp.margin
    ls_cap = np.where(np.isfinite(ls), ls, 1e12)
    bound = r * shrink
    lam = sp.rolloff_lambda * shrink
    omega_h = st.omega_h()
    lp = FamilyRowsLP.reused() if method == "cvxpy" else None  # = FamilyLP, binding rows
    rows, statuses = [], []
    for i in range(1, sp.i_max + 1):
        cf = family_closed_form(bound, omega, i, lam, omega_h)
        if lp is not None:
            res, a = lp.solve(bound, omega, i, lam, omega_h, solver=solver,
                              solver_options=solver_options)
            statuses.append(res.status)
            feasible = res.success
        else:
            a, feasible = (cf["a"] if cf["feasible"] else None), cf["feasible"]
            statuses.append("optimal" if feasible else "infeasible")
        wc = family_cutoff(a, i, sp.cutoff_gain) if feasible else float("nan")
        if cf["binding"] == "rolloff":
            binding, binding_hz = "rolloff", sp.rolloff_hz
        else:
            k = cf["binding"]
            binding = "robust" if r[k] < ls[k] * (1.0 - 1e-9) else "stability"
            binding_hz = float(st.hz(omega[k]))
            if on_data is not None and on_data[k]:
                binding += "_measured"
        by_stability = family_limits(ls_cap * shrink, omega, i, lam, omega_h)[0]
        by_robust = family_limits(bound, omega, i, lam, omega_h)[0]
        a_min_by = {"stability": float(np.max(by_stability[:-1])),
                    "robust": float(np.max(by_robust[:-1])), "rolloff": float(by_robust[-1])}
        rows.append({"i": i, "a": a if feasible else None,
                     "b": (1.0 - 2.0 * a) if feasible else None,
                     "cutoff_hz": float(st.hz(wc)) if np.isfinite(wc) else None,
                     "feasible": bool(feasible), "binding": binding,
                     "binding_hz": binding_hz,
                     "a_closed_form": cf["a"] if cf["feasible"] else None,
                     "a_min_by": a_min_by})
    ok = [row for row in rows if row["feasible"] and row["cutoff_hz"] is not None]
    if not ok:
        # feasible rows without a cutoff have |q| > gain everywhere: the objective is unbounded
        status = "infeasible" if all(s == "infeasible" for s in statuses) else "unbounded"
        values = {"a": None, "b": None, "i": None, "cutoff_hz": None, "per_order": rows,
                  "fir": {"taps": None, "cutoff_hz": None}, **_common(st, sp)}
        return Solution(values=values, status=status, objective=None,
                        message=MESSAGES[status])
    best = max(ok, key=lambda row: row["cutoff_hz"])
    status = "optimal_inaccurate" if "optimal_inaccurate" in statuses else "optimal"
    # general FIR, started from the family's optimum (feasible for it when i <= M)
    contains = best["i"] <= sp.fir_half_length
    start = 2 * np.pi * best["cutoff_hz"] / st.fs_hz if contains else 0.0
    floor = None
    if sp.fir_dominate_family and contains:
        wc_best = 2 * np.pi * best["cutoff_hz"] / st.fs_hz
        floor = np.where(omega <= wc_best, family_response(best["a"], best["i"], omega)
                         - 1e-9, -np.inf)
    if not st.fir:
        fir = {"half_taps": None, "status": "skipped", "solves": 0, "notes": []}
    else:
        fir = design_fir(bound, omega, sp.fir_half_length, lam=lam, omega_h=omega_h,
                         gain=sp.cutoff_gain, max_gain=sp.fir_max_gain, start=start,
                         tol=2 * np.pi * sp.fir_tol_hz / st.fs_hz, solver=solver,
                         solver_options=solver_options, floor=floor)
    if fir["half_taps"] is not None:
        half = np.asarray(fir["half_taps"], dtype=float)
        taps = zero_phase_taps(half)
        dense = np.linspace(0.0, np.pi, refine_count(sp.grid_points))
        fir_values = {"taps": taps.tolist(), "half_length": sp.fir_half_length,
                      "cutoff_hz": float(st.hz(fir_cutoff(half, dense, sp.cutoff_gain))),
                      "bisection_cutoff_hz": float(st.hz(fir["omega_c"])),
                      "solves": fir["solves"], "status": fir["status"],
                      "slack": fir["slack"], "slack_tol": SLACK_TOL, "margin": fir["margin"]}
    else:
        fir_values = {"taps": None, "half_length": sp.fir_half_length, "cutoff_hz": None,
                      "status": fir["status"], "solves": fir["solves"]}
    message = ""
    if fir["status"] in ("solver_error", "optimal_inaccurate"):  # the FIR's solve says why
        # (the family's status is optimal or optimal_inaccurate here: the FIR's is the worse)
        status, message = fir["status"], f"general FIR: {fir['message']}"
        fir_values["message"] = fir["message"]
    i = best["i"]
    a = best["a"]
    # the filter behind the seed's "9.1 kHz" (Sec. III-C): (z^-1 + 2 + z)/4, a zero at Nyquist
    cf1 = family_closed_form(bound, omega, 1, lam, omega_h)
    paper = {"a": 0.25, "b": 0.5, "i": 1,
             "cutoff_hz": float(st.hz(family_cutoff(0.25, 1, sp.cutoff_gain))),
             "feasible": bool(cf1["a"] <= 0.25 <= cf1["a_max"])}
    values = {"a": a, "b": 1.0 - 2.0 * a, "i": i, "cutoff_hz": best["cutoff_hz"],
              "n_q": i, "q_taps": family_taps(a, i).tolist(), "per_order": rows,
              "fir": fir_values, "paper_filter": paper, **_common(st, sp),
              "solver_notes": fir["notes"]}
    if len(st.members) == 1:
        values["measured"] = {"bounds_from": sp.bounds_from, **st.measured.where()}
    elif st.members:
        values["measured"] = {"bounds_from": sp.bounds_from,
                              "members": [{"source": mb.measurement.source, **mb.where()}
                                          for mb in st.members]}
    if st.model_fit is not None:  # a stage known only by its data: P_ZPET is of a fit
        values["model_fit"] = st.model_fit
    return Solution(values=values, status=status, objective=best["cutoff_hz"], message=message)


def _common(st: Setup, sp) -> dict:
    """The loop data of every design: ``r`` is the relative degree of eq. (22) (the seed's
    ``d`` of eq. 6, ``m = r + n_u``)."""
    inv = st.inverse
    return {"m": inv.m, "n_u": inv.n_u, "r": inv.r, "beta": sp.beta,
            "schedule_cycles": list(sp.schedule_cycles),
            "p_zpet": {"b": inv.b.tolist(), "a": inv.a.tolist()},
            "grid_points": sp.grid_points,
            "baseline_pole_modulus": st.baseline_check.value}


def family_taps(a: float, i: int) -> np.ndarray:
    """Causal taps of ``z^-i (a z^-1 + b + a z)^i`` (length ``2i + 1``, symmetric).

    Examples
    --------
    >>> family_taps(0.25, 2).tolist()
    [0.0625, 0.25, 0.375, 0.25, 0.0625]
    """
    base = np.array([a, 1.0 - 2.0 * a, a])
    out = np.array([1.0])
    for _ in range(i):
        out = np.convolve(out, base)
    return out
