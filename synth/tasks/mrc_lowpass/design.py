"""Design of the MRC low-pass filter (Li et al. [1]_ eq. 12, 18, 21); the certificate is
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
certificate re-evaluates the untightened conditions on a grid 8x denser.  The bounds of a
measured plant are :mod:`.setup`'s.

References
----------
.. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE T-ASE, 2015.
"""

from __future__ import annotations

import numpy as np

from ...certify.grid import refine_count
from ...filters.lowpass import family_cutoff, family_response, family_taps, fir_cutoff
from ...lti import zero_phase_taps
from ..contract import Solution
from .bounds import LoopResponses, robust_bound
from .family import FamilyRowsLP, family_closed_form, family_limits
from .fir_search import design_fir
from .setup import Setup
from .slack import SLACK_TOL

__all__ = ["design", "model_bounds", "design_bounds", "MESSAGES"]

#: Finite stand-in for an infinite ``L_s`` (DC, where the PI's integrator makes it infinite)
#: in the stability-only limits of ``a`` (``a_min_by``).
LS_CAP = 1e12

#: Relative gap under which the robust bound ``R`` counts as the stability bound ``L_s``
#: (the binding bound is named ``"robust"`` only when ``R`` is below ``L_s`` by more).
BINDING_RTOL = 1e-9

#: How far below the family's response the FIR's ``floor`` lies (``fir.dominate_family``).
FLOOR_GAP = 1e-9

#: ``Solution.message`` of the statuses without a design.
MESSAGES = {"infeasible": "no exponent i in 1..i_max satisfies the bounds of eq. (21)",
            "unbounded": "the bounds never force |q| down to cutoff_gain: no finite cutoff "
                         "(tighten lambda)"}


def model_bounds(st: Setup, omega):
    """``(LoopResponses, |Delta_p|, R)`` of the model at ``omega`` (rad/sample).

    Parameters
    ----------
    st : Setup
    omega : array_like
        Frequencies (rad/sample).
    """
    resp = LoopResponses(st.spec.plant, st.controller, st.inverse, omega)
    dp = st.uncertainty.magnitude(omega)
    r = robust_bound(resp, dp)
    return resp, dp, r


def design_bounds(st: Setup):
    """``(omega, L_s, R, on_data)`` of the LPs (``[lowpass] bounds_from``).

    ``"model"``: the design grid (``on_data = None``; exactly the model-only design);
    ``"measured"``: the measured points; ``"both"``: the two merged and sorted, with
    ``on_data`` marking the measured ones.

    Parameters
    ----------
    st : Setup
        Its ``spec.bounds_from``, ``spec.grid_points`` and measured ``members``.
    """
    sp = st.spec
    parts = []
    if sp.bounds_from in ("model", "both"):
        omega = np.linspace(0.0, np.pi, sp.grid_points)[1:]  # q(0) = 1 always; L_s = inf there
        resp, _, r = model_bounds(st, omega)
        if sp.bounds_from == "model":
            return omega, resp.ls, r, None
        parts.append((omega, resp.ls, r, np.zeros(omega.shape, bool)))
    for mb in st.members:  # one constraint per member and measured point
        parts.append((mb.omega, mb.ls, mb.r, np.ones(mb.omega.shape, bool)))
    omega, ls, r, on_data = (np.concatenate(x) for x in zip(*parts, strict=True))
    order = np.argsort(omega, kind="stable")
    return omega[order], ls[order], r[order], on_data[order]


class _Grid:
    """The tightened bounds of one design on its grid (what every LP of it reads)."""

    def __init__(self, st: Setup):
        sp = st.spec
        self.omega, self.ls, self.r, self.on_data = design_bounds(st)
        self.shrink = 1.0 - sp.margin
        self.ls_cap = np.where(np.isfinite(self.ls), self.ls, LS_CAP)
        self.bound = self.r * self.shrink
        self.lam = sp.rolloff_lambda * self.shrink
        self.omega_h = st.omega_h()

    def closed_form(self, i: int) -> dict:
        return family_closed_form(self.bound, self.omega, i, self.lam, self.omega_h)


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
        not give an answer and what was done instead (:func:`~.fir_search.design_fir`).
    """
    sp = st.spec
    grid = _Grid(st)
    rows, statuses = _family_rows(st, grid, method, solver, solver_options)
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
    fir = _general_fir(st, grid, best, solver, solver_options)
    fir_values = _fir_values(st, fir)
    message = ""
    if fir["status"] in ("solver_error", "optimal_inaccurate"):  # the FIR's solve says why
        # (the family's status is optimal or optimal_inaccurate here: the FIR's is the worse)
        status, message = fir["status"], f"general FIR: {fir['message']}"
        fir_values["message"] = fir["message"]
    i = best["i"]
    a = best["a"]
    values = {"a": a, "b": 1.0 - 2.0 * a, "i": i, "cutoff_hz": best["cutoff_hz"],
              "n_q": i, "q_taps": family_taps(a, i).tolist(), "per_order": rows,
              "fir": fir_values, "paper_filter": _paper_filter(st, grid), **_common(st, sp),
              "solver_notes": fir["notes"]}
    values.update(_measured_values(st))
    return Solution(values=values, status=status, objective=best["cutoff_hz"], message=message)


def _family_rows(st: Setup, grid: _Grid, method: str, solver: str, solver_options):
    """``(rows, statuses)``: the ``per_order`` rows of ``i = 1..i_max`` and their solves."""
    lp = FamilyRowsLP.reused() if method == "cvxpy" else None  # = FamilyLP, binding rows
    rows, statuses = [], []
    for i in range(1, st.spec.i_max + 1):
        cf = grid.closed_form(i)
        if lp is not None:
            res, a = lp.solve(grid.bound, grid.omega, i, grid.lam, grid.omega_h, solver=solver,
                              solver_options=solver_options)
            statuses.append(res.status)
            feasible = res.success
        else:
            a, feasible = (cf["a"] if cf["feasible"] else None), cf["feasible"]
            statuses.append("optimal" if feasible else "infeasible")
        rows.append(_family_row(st, grid, i, a, feasible, cf))
    return rows, statuses


def _family_row(st: Setup, grid: _Grid, i: int, a, feasible: bool, cf: dict) -> dict:
    """The ``per_order`` row of exponent ``i``: its optimum, binding bound and limits of ``a``."""
    sp = st.spec
    wc = family_cutoff(a, i, sp.cutoff_gain) if feasible else float("nan")
    if cf["binding"] == "rolloff":
        binding, binding_hz = "rolloff", sp.rolloff_hz
    else:
        k = cf["binding"]
        binding = "robust" if grid.r[k] < grid.ls[k] * (1.0 - BINDING_RTOL) else "stability"
        binding_hz = float(st.hz(grid.omega[k]))
        if grid.on_data is not None and grid.on_data[k]:
            binding += "_measured"
    args = (grid.omega, i, grid.lam, grid.omega_h)
    by_stability = family_limits(grid.ls_cap * grid.shrink, *args)[0]
    by_robust = family_limits(grid.bound, *args)[0]
    a_min_by = {"stability": float(np.max(by_stability[:-1])),
                "robust": float(np.max(by_robust[:-1])), "rolloff": float(by_robust[-1])}
    return {"i": i, "a": a if feasible else None,
            "b": (1.0 - 2.0 * a) if feasible else None,
            "cutoff_hz": float(st.hz(wc)) if np.isfinite(wc) else None,
            "feasible": bool(feasible), "binding": binding,
            "binding_hz": binding_hz,
            "a_closed_form": cf["a"] if cf["feasible"] else None,
            "a_min_by": a_min_by}


def _general_fir(st: Setup, grid: _Grid, best: dict, solver: str, solver_options) -> dict:
    """:func:`~.fir_search.design_fir`, started from the family's optimum (feasible for it
    when ``i <= M``); ``status = "skipped"`` with the option ``fir = False``."""
    sp = st.spec
    contains = best["i"] <= sp.fir_half_length
    start = 2 * np.pi * best["cutoff_hz"] / st.fs_hz if contains else 0.0
    floor = None
    if sp.fir_dominate_family and contains:
        wc_best = 2 * np.pi * best["cutoff_hz"] / st.fs_hz
        floor = np.where(grid.omega <= wc_best,
                         family_response(best["a"], best["i"], grid.omega) - FLOOR_GAP, -np.inf)
    if not st.fir:
        return {"half_taps": None, "status": "skipped", "solves": 0, "notes": []}
    return design_fir(grid.bound, grid.omega, sp.fir_half_length, lam=grid.lam,
                      omega_h=grid.omega_h, gain=sp.cutoff_gain, max_gain=sp.fir_max_gain,
                      start=start, tol=2 * np.pi * sp.fir_tol_hz / st.fs_hz, solver=solver,
                      solver_options=solver_options, floor=floor)


def _fir_values(st: Setup, fir: dict) -> dict:
    """``values["fir"]``: the taps and their cutoff on the verification grid, or ``None``."""
    sp = st.spec
    if fir["half_taps"] is None:
        return {"taps": None, "half_length": sp.fir_half_length, "cutoff_hz": None,
                "status": fir["status"], "solves": fir["solves"]}
    half = np.asarray(fir["half_taps"], dtype=float)
    taps = zero_phase_taps(half)
    dense = np.linspace(0.0, np.pi, refine_count(sp.grid_points))
    return {"taps": taps.tolist(), "half_length": sp.fir_half_length,
            "cutoff_hz": float(st.hz(fir_cutoff(half, dense, sp.cutoff_gain))),
            "bisection_cutoff_hz": float(st.hz(fir["omega_c"])),
            "solves": fir["solves"], "status": fir["status"],
            "slack": fir["slack"], "slack_tol": SLACK_TOL, "margin": fir["margin"]}


def _paper_filter(st: Setup, grid: _Grid) -> dict:
    """The filter behind the seed's "9.1 kHz" (Sec. III-C): ``(z^-1 + 2 + z)/4``, a zero at
    Nyquist, and whether it meets this design's bounds."""
    cf1 = grid.closed_form(1)
    return {"a": 0.25, "b": 0.5, "i": 1,
            "cutoff_hz": float(st.hz(family_cutoff(0.25, 1, st.spec.cutoff_gain))),
            "feasible": bool(cf1["a"] <= 0.25 <= cf1["a_max"])}


def _measured_values(st: Setup) -> dict:
    """``measured`` (where the bounds came from) and ``model_fit`` when there are any."""
    sp = st.spec
    out = {}
    if len(st.members) == 1:
        out["measured"] = {"bounds_from": sp.bounds_from, **st.measured.where()}
    elif st.members:
        out["measured"] = {"bounds_from": sp.bounds_from,
                           "members": [{"source": mb.measurement.source, **mb.where()}
                                       for mb in st.members]}
    if st.model_fit is not None:  # a stage known only by its data: P_ZPET is of a fit
        out["model_fit"] = st.model_fit
    return out


def _common(st: Setup, sp) -> dict:
    """The loop data of every design: ``r`` is the relative degree of eq. (22) (the seed's
    ``d`` of eq. 6, ``m = r + n_u``)."""
    inv = st.inverse
    return {"m": inv.m, "n_u": inv.n_u, "r": inv.r, "beta": sp.beta,
            "schedule_cycles": list(sp.schedule_cycles),
            "p_zpet": {"b": inv.b.tolist(), "a": inv.a.tolist()},
            "grid_points": sp.grid_points,
            "baseline_pole_modulus": st.baseline_check.value}
