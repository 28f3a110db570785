"""Per task, on the paper-size problem: closed form vs CVXPY + Clarabel, cold and warm.

For each task the measured *unit* is the part of the design where the two methods differ
(the convex program and its closed-form counterpart), on the paper-size problem file:

* ``closed_form`` -- the task's closed-form solver;
* ``cold`` -- build the CVXPY problem, compile it (``Problem.solve`` canonicalises) and
  solve it, from nothing (a new ``cp.Problem`` each time);
* ``warm`` -- re-solve a problem built once with ``cp.Parameter`` s (``is_dpp()`` checked):
  assign the parameter values of the instance (prepared beforehand, untimed; where that
  preparation is not trivial its cost is reported apart) and call ``synth.solve.solve``
  again (cvxpy's cached parametrised canonicalisation re-applied -- by
  :mod:`synth.solve.resolve`, ``b`` alone, when the parameters enter only ``b`` -- and Clarabel
  solves from scratch);
* ``solver_only`` -- what Clarabel itself reports (``problem.solver_stats.solve_time``)
  for the warm solves.

One untimed cold solve runs first, so the one-time import / first-call costs of cvxpy
and Clarabel are not charged to the first repeat.  Every case also checks that the
methods agree (the numbers measured are of the same problem).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import cvxpy as cp
import numpy as np

from .timing import best_of

__all__ = ["PROBLEMS", "continuous_rc", "fir_inverse", "mrc_lowpass", "solver_summary", "vfd"]

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
SOLVER = "CLARABEL"


def _load(name: str, edit=None):
    from synth import load_problem

    raw = tomllib.loads((PROBLEMS / name).read_text())
    if edit is not None:
        edit(raw)
    return load_problem(raw, source=str(PROBLEMS / name))


def _ratio(a, b):
    return a / b if b > 0 else None


def solver_summary(closed, cold, warm, solver_seconds, *, unit: str, size: str,
                   agreement: dict, extra: dict | None = None, dpp: bool) -> dict:
    """The common result layout of a solver case (times in seconds, ratios of minima; the
    ``*_cpu`` ratios use process CPU time instead of wall time)."""
    cf = closed["min_s"]
    return {
        "kind": "solver",
        "unit": unit,
        "size": size,
        "closed_form": dict(closed),
        "cold": dict(cold),
        "warm": dict(warm),
        "solver_only_s": solver_seconds,
        "is_dpp": bool(dpp),
        "ratio_cold": cold["min_s"] / cf,
        "ratio_warm": warm["min_s"] / cf,
        "ratio_solver_only": solver_seconds / cf if solver_seconds is not None else None,
        "ratio_cold_cpu": _ratio(cold["min_cpu_s"], closed["min_cpu_s"]),
        "ratio_warm_cpu": _ratio(warm["min_cpu_s"], closed["min_cpu_s"]),
        "agreement": agreement,
        **(extra or {}),
    }


# --------------------------------------------------------------------------------------------
# mrc_lowpass (seed 001): the per-i family LPs of eq. (21)
# --------------------------------------------------------------------------------------------


def mrc_lowpass(quick: bool = False) -> dict:
    """The 12 per-``i`` LPs in ``a`` of eq. (21) against their closed-form interval ends.

    Warm uses the task's own :class:`~synth.tasks.mrc_lowpass.family.FamilyLP` (built once,
    ``r = B^{1/i}`` as a parameter); cold builds one per ``i``.
    """
    from synth.solve import solve
    from synth.tasks.mrc_lowpass.bounds import LoopResponses, robust_bound
    from synth.tasks.mrc_lowpass.family import FamilyLP, family_closed_form
    from synth.tasks.mrc_lowpass.setup import setup

    problem = _load("mrc_lowpass.toml")
    st = setup(problem.spec)
    sp = st.spec
    omega = np.linspace(0.0, np.pi, sp.grid_points)[1:]
    resp = LoopResponses(sp.plant, st.controller, st.inverse, omega)
    bound = robust_bound(resp, st.uncertainty.magnitude(omega)) * (1.0 - sp.margin)
    lam = sp.rolloff_lambda * (1.0 - sp.margin)
    omega_h = st.omega_h()
    orders = range(1, sp.i_max + 1)
    repeats = 2 if quick else 5

    def closed():
        return [family_closed_form(bound, omega, i, lam, omega_h)["a"] for i in orders]

    def cold():
        out = []
        for i in orders:
            lp = FamilyLP(omega, omega_h)
            out.append(lp.solve(bound, i, lam, solver=SOLVER)[1])
        return out

    lp = FamilyLP(omega, omega_h)
    dpp = lp.problem.is_dpp()
    cold()  # untimed: first-call costs
    solver_seconds = []

    def warm():
        out, secs = [], 0.0
        for i in orders:
            lp.r.value = bound ** (1.0 / i)
            lp.rl.value = lam ** (1.0 / i)
            res = solve(lp.problem, solver=SOLVER, context=f"bench FamilyLP i = {i}")
            secs += res.solver_seconds or 0.0
            out.append(float(lp.a.value))
        solver_seconds.append(secs)
        return out

    warm()  # the first solve of the built problem compiles it: not a re-solve
    solver_seconds.clear()
    t_cf = best_of(closed, repeats * 20)
    t_cold = best_of(cold, repeats)
    t_warm = best_of(warm, repeats)
    a_cf, a_lp = np.array(t_cf.value), np.array(t_warm.value, dtype=float)
    return solver_summary(
        t_cf, t_cold, t_warm, min(solver_seconds),
        unit=f"{sp.i_max} per-i LPs in a (i = 1..{sp.i_max}), eq. (21)",
        size=f"{omega.size}-point design grid, {2 * omega.size + 5} inequalities per LP",
        agreement={"max_abs_a_difference": float(np.max(np.abs(a_cf - a_lp)))},
        dpp=dpp)


# --------------------------------------------------------------------------------------------
# vfd (seed 000): the WLS design of F(z, d), eq. (6-16)
# --------------------------------------------------------------------------------------------


def _vfd_quick(raw):
    raw["filter"]["s_omega"] = 40
    raw["filter"]["s_d"] = 40


def vfd(quick: bool = False) -> dict:
    """The WLS ``G`` of seed 000 (L = 6, K = 10, S_omega = S_d = 100).

    Closed form: the task's ``g_closed_form`` (QR of ``D``, lstsq).  Cold: the task's
    ``g_cvxpy`` (reduction, 66 x 66 QR compression, problem, solve, error evaluation).
    Warm: the same 66-unknown compressed problem built once with its right-hand side ``c``
    as a parameter; the reduction that produces ``c`` for an instance is reported apart
    (``warm_data``: it is the closed form's own work).
    """
    from scipy.linalg import solve_triangular

    from synth.filters import farrow, farrow_cvxpy
    from synth.solve import cache as problem_cache
    from synth.solve import solve

    problem = _load("fractional_rc.toml", _vfd_quick if quick else None)
    spec = problem.spec.filter
    repeats = 3 if quick else 7

    def closed():
        return farrow.g_closed_form(spec)

    def cold():  # a fresh problem each time: no per-process re-use (synth.solve.cache)
        with problem_cache.disabled():
            return farrow_cvxpy.g_cvxpy(spec, solver=SOLVER)

    def reused():  # the task's own path on the next item: its cached DPP problem re-solved
        return farrow_cvxpy.g_cvxpy(spec, solver=SOLVER)

    cold()  # untimed: first-call costs

    def data():  # as g_cvxpy reduces it: QR of A, R_m = kron(R_a, I), c = vec(Q_a^T B)
        a, b, qd, rd, const = farrow.reduced_wls(spec)
        qa, ra = np.linalg.qr(a)
        rm = np.kron(ra, np.eye(spec.k + 1))
        c = (qa.T @ b).reshape(-1)
        return rm, c, rd, const + float(np.sum(b ** 2) - np.sum(c ** 2))

    t_data = best_of(data, repeats)
    rm, c, rd, const_ls = t_data.value
    h = cp.Variable(rm.shape[1])
    cpar = cp.Parameter(c.size)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(rm @ h - cpar) / max(const_ls, 1e-300)))
    dpp = prob.is_dpp()
    solver_seconds = []

    def warm():
        cpar.value = c
        res = solve(prob, solver=SOLVER, context="bench vfd warm WLS")
        solver_seconds.append(res.solver_seconds)
        return solve_triangular(rd, h.value.reshape(spec.length, spec.k + 1).T, lower=False).T

    cpar.value = 1.001 * c
    solve(prob, solver=SOLVER, context="bench vfd compile")

    def cold_problem():  # the cvxpy part of cold alone: build, compile, solve on given data
        hh = cp.Variable(rm.shape[1])
        pr = cp.Problem(cp.Minimize(cp.sum_squares(rm @ hh - c) / max(const_ls, 1e-300)))
        return solve(pr, solver=SOLVER, context="bench vfd cold problem")

    t_cold_problem = best_of(cold_problem, repeats)
    t_cf = best_of(closed, repeats * 3)
    t_cold = best_of(cold, repeats)
    t_warm = best_of(warm, repeats)
    reused()  # builds the task's cached problem: the timed calls re-use it
    t_reused = best_of(reused, repeats)
    g_cf = t_cf.value
    e_cf = farrow.wls_error(g_cf, spec)
    e_cold = t_cold.value.objective
    e_warm = farrow.wls_error(t_warm.value, spec)
    return solver_summary(
        t_cf, t_cold, t_warm, min(solver_seconds),
        unit="WLS F(z, d) coefficients G, eq. (6-16)",
        size=f"L = {spec.length}, K = {spec.k}, S_omega = {spec.s_omega}, S_d = {spec.s_d} "
             f"({(spec.s_omega + 1) * (spec.s_d + 1)} grid points, "
             f"{spec.length * (spec.k + 1)} unknowns)",
        agreement={"relative_objective_cold": abs(e_cold - e_cf) / e_cf,
                   "relative_objective_warm": abs(e_warm - e_cf) / e_cf},
        dpp=dpp,
        extra={"warm_data": dict(t_data), "cold_status": t_cold.value.status,
               "cold_problem_only": dict(t_cold_problem),
               "task_reused": dict(t_reused),
               "ratio_task_reused": t_reused["min_s"] / t_cf["min_s"],
               "notes": [f"cold = data ({t_data['min_s']:.3g} s: reduction and QR of A) "
                         f"+ cvxpy build/compile/solve on those data "
                         f"({t_cold_problem['min_s']:.3g} s) + the task's verification-grid "
                         "set-up and error evaluation"]})


# --------------------------------------------------------------------------------------------
# fir_inverse (seed 004): the element-wise least-squares FIR fit, eq. (11)
# --------------------------------------------------------------------------------------------


def _fir_quick(raw):
    raw["identification"]["record_s"] = 2.0
    raw["identification"]["frequency_samples"] = 401
    raw["filter"]["taps"] = 40


def fir_inverse(quick: bool = False) -> dict:
    """Eq. (11) for all 9 elements: Householder QR (closed form) vs the QR-compressed CVXPY LS.

    Both cold paths start without the task's cached QR factorisation of the basis (cleared
    before each repeat), so each factorises the ``2M x p`` basis once.  Warm re-solves a
    problem built once with the compressed right-hand side ``C = Q_1^T B`` as a parameter
    (what a redesign from new measurements on the same grid changes); the data of the new
    instance are prepared untimed, and their cost (the rotation ``Q^T B`` with the cached
    reflectors) is reported apart as ``warm_data``.
    """
    import time

    from synth.filters import fir_inverse as fitmod
    from synth.measured.identify import inverse
    from synth.solve import solve
    from synth.tasks.fir_inverse.experiment import identify

    problem = _load("mimo_fir_inverse.toml", _fir_quick if quick else None)
    spec = problem.spec
    t0 = time.perf_counter()
    est = identify(spec)
    t_ident = time.perf_counter() - t0
    H, _, _ = inverse(est.G, cond_max=spec.identification.cond_max,
                      frequency_hz=est.frequency_hz)
    f = spec.filter
    p, q = f.taps, f.delay
    omega = est.omega
    repeats = 2 if quick else 3
    clear = fitmod._QR_CACHE.clear

    def closed():
        return fitmod.fit_elementwise(omega, H, p, q)

    def cold():
        return fitmod.fit_elementwise_cvxpy(omega, H, p, q, solver=SOLVER)

    clear()
    cold()  # untimed: first-call costs
    # warm: the same compressed problem with C as a parameter
    R, C, rest = fitmod._compressed(omega, H, p, q, np.ones(omega.size), 0.0)
    T = cp.Variable((p, C.shape[1]))
    Cp = cp.Parameter(C.shape)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(R @ T - Cp)))
    dpp = prob.is_dpp()
    fitmod_shape = (H.shape[1], H.shape[2], p)
    solver_seconds = []

    def warm():
        Cp.value = C  # new parameter values (assigned again: a new problem instance to cvxpy)
        res = solve(prob, solver=SOLVER, context="bench fir_inverse warm LS")
        solver_seconds.append(res.solver_seconds)
        return np.asarray(T.value).T.reshape(fitmod_shape)

    Cp.value = 1.001 * C
    solve(prob, solver=SOLVER, context="bench fir_inverse compile")  # compile once
    t_data = best_of(lambda: fitmod._compressed(omega, H, p, q, np.ones(omega.size), 0.0),
                     repeats)
    t_cf = best_of(closed, repeats, setup=clear)
    t_cached = best_of(closed, repeats)
    t_cold = best_of(cold, repeats, setup=clear)
    t_warm = best_of(warm, repeats)
    taps_cf = t_cf.value.taps
    scale = float(np.linalg.norm(taps_cf))
    # whole design (fit + window + certificate; identification reused via the task option)
    from synth import synthesize

    design = {}
    for method in ("closed_form", "cvxpy"):
        clear()
        t = best_of(lambda m=method: synthesize(problem, method=m, evaluate=False,
                                                 estimate=est), 1)
        design[method] = {"seconds": t["min_s"], "status": t.value.status,
                          "certified": bool(t.value.certificate.passed)}
    return solver_summary(
        t_cf, t_cold, t_warm, min(solver_seconds),
        unit="element-wise LS FIR fit of the 3x3 inverse, eq. (11)",
        size=f"{H.shape[1]}x{H.shape[2]}, p = {p}, {omega.size} frequency samples",
        agreement={"relative_taps_cold": float(np.linalg.norm(t_cold.value.taps - taps_cf))
                   / scale,
                   "relative_taps_warm": float(np.linalg.norm(t_warm.value - taps_cf)) / scale},
        dpp=dpp,
        extra={"closed_form_qr_cached": dict(t_cached), "warm_data": dict(t_data),
               "identification_s": t_ident,
               "design_s": design})


# --------------------------------------------------------------------------------------------
# continuous_rc (seed 003): the inner k_T problem of eq. (22)
# --------------------------------------------------------------------------------------------


def _crc_quick(raw):
    raw["tuning"]["grid"] = [7, 7]
    raw["rc"]["design_points"] = 200
    raw["rc"]["omega_T_grid"] = 5


def continuous_rc(quick: bool = False) -> dict:
    """The inner ``min_{k_T} J_T`` at each point of the outer ``omega_T`` grid (eq. 22).

    Closed form: the task's dense ``k_T`` search + Brent (Fig. 11's baseline).  Cold: the
    task's :func:`~synth.tasks.continuous_rc.rcfit.inner_socp` (builds the SOCP per
    ``omega_T``).  Warm: the task's DPP problem (``_InnerSOCP``, the one ``fit_wt`` builds
    once) re-solved with the ``omega_T``-dependent parameters.
    """
    from synth.tasks.continuous_rc import rcfit
    from synth.tasks.continuous_rc.damping import tune_law
    from synth.tasks.continuous_rc.grids import design_grid, rc_grid

    problem = _load("continuous_rc.toml", _crc_quick if quick else None)
    spec = problem.spec
    tun = tune_law(spec.plant, spec.law, spec.kp, spec.filter_order, ki_range=spec.ki_range,
                   cutoff_range_hz=spec.cutoff_range_hz, grid=spec.tuning_grid,
                   l2_max_hz=spec.l2_max_hz, l2_points=spec.l2_points)
    grid = rc_grid(spec, tun.ki, tun.omega_c_rad_s, design_grid(spec))
    wts = 2 * np.pi * np.linspace(*spec.omega_T_range_hz, spec.omega_T_grid)
    k_range = spec.k_T_range
    repeats = 2 if quick else 3

    def closed():
        return [rcfit.dense_scalar_kT(grid, wt, k_range, points=spec.k_T_grid)[1] for wt in wts]

    def cold():
        return [rcfit.inner_socp(grid, wt, k_range, solver=SOLVER)[1] for wt in wts]

    sol = rcfit._InnerSOCP(grid, k_range, wts[0])
    dpp = sol.problem.is_dpp()
    cold()  # untimed: first-call costs
    solver_seconds = []

    def warm():
        out, secs = [], 0.0
        for wt in wts:
            res, _, j = sol(wt, solver=SOLVER, solver_options=None)
            secs += res.solver_seconds or 0.0
            out.append(j)
        solver_seconds.append(secs)
        return out

    warm()  # compiles
    solver_seconds.clear()
    t_cf = best_of(closed, repeats)
    t_cold = best_of(cold, repeats)
    t_warm = best_of(warm, repeats)
    j_cf, j_warm, j_cold = (np.array(t.value, dtype=float) for t in (t_cf, t_warm, t_cold))
    # the whole outer search of the task (fit_wt), each method
    outer = {}
    for method in ("closed_form", "cvxpy"):
        t = best_of(lambda m=method: rcfit.fit_wt(
            grid, omega_T_range_hz=spec.omega_T_range_hz, k_T_range=k_range,
            omega_T_points=spec.omega_T_grid, method=m, k_T_points=spec.k_T_grid,
            solver=SOLVER), 1)
        outer[method] = {"seconds": t["min_s"], "J_T": t.value.J_T, "k_T": t.value.k_T}
    outer["ratio"] = outer["cvxpy"]["seconds"] / outer["closed_form"]["seconds"]
    return solver_summary(
        t_cf, t_cold, t_warm, min(solver_seconds),
        unit=f"inner k_T problem at {wts.size} omega_T points, eq. (22)",
        size=f"{grid.omega_rad_s.size}-point log grid (SOCP after pruning: "
             f"{sol.grid.omega_rad_s.size} cones); dense search {spec.k_T_grid} k_T points",
        agreement={"max_relative_J_T_cold": float(np.max(np.abs(j_cold - j_cf) / j_cf)),
                   "max_relative_J_T_warm": float(np.max(np.abs(j_warm - j_cf) / j_cf))},
        dpp=dpp,
        extra={"fit_wt": outer})
