"""Task ``vfd``: the LP FIR variable-fractional-delay filter of fractional RC (seed 000).

Seed 000 (Li, Chen, Aphale, Zhu, "Fractional repetitive control of nanopositioning stages
for high-speed scanning using low-pass FIR variable fractional delay filter").  The design
is the matrix ``G`` of ``F(z, d) = sum_n sum_k g(n, k) d^k z^-n`` (eq. 2-5) by weighted
least squares (eq. 6-16); the evaluation compares PI, RC, LIFRC and FDFRC (Table I) on the
plant of eq. (26): sensitivity (Fig. 6) and steady-state triangle tracking (Table II).

Methods
-------
``"cvxpy"`` (default)
    The WLS objective in the QR-reduced form (docs/design-notes.md), solved by Clarabel through
    :func:`synth.solve.solve`; the only method that takes ``max_gain``,
    ``small_gain_margin`` and ``objective = "minimax"``.
``"closed_form"``
    The same WLS optimum by QR of ``D`` and least squares.
``"paper"``
    Eq. (16) as printed, with explicit inverses (kept for comparison).

Options (override the ``[filter]`` keys of the problem file)
-------------------------------------------------------------
``max_gain`` (float) -- ``|F| <= max_gain`` on the verification grid.
``small_gain_margin`` (float) -- eq. (21) as a constraint with margin ``eps``.
``objective`` ({"wls", "minimax"}).
``simulate`` (bool) -- run the time simulations of the sweep (default: the problem file).
``scans`` (list of float) -- evaluate only these scan frequencies (Hz).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ...result import Design
from .certify import certificate, fdfrc_small_gain
from .evaluate import evaluate as _evaluate
from .plot import plot
from .schemes import LoopSetup
from .spec import OBJECTIVES, VFDFilterSpec, VFDSpec, parse_spec
from .wls import g_closed_form, g_cvxpy, g_paper, minimax_error, wls_error

TASK = "vfd"
METHODS = ("cvxpy", "closed_form", "paper")

__all__ = ["TASK", "METHODS", "VFDSpec", "VFDFilterSpec", "parse_spec", "design", "certify",
           "plot", "export_tables", "filter_spec_with"]

_OPTIONS = ("max_gain", "small_gain_margin", "objective", "simulate", "scans")


def filter_spec_with(spec: VFDFilterSpec, **changes) -> VFDFilterSpec:
    """``spec`` with the given fields replaced (validated)."""
    if "objective" in changes and changes["objective"] not in OBJECTIVES:
        raise ValueError(f"objective: expected one of {OBJECTIVES}, got {changes['objective']!r}")
    if changes.get("max_gain") is not None and not changes["max_gain"] > 0:
        raise ValueError(f"max_gain: expected a positive number, got {changes['max_gain']!r}")
    eps = changes.get("small_gain_margin")
    if eps is not None and not 0 <= eps < 1:
        raise ValueError(f"small_gain_margin: expected a number in [0, 1), got {eps!r}")
    return dataclasses.replace(spec, **changes)


def _bound(st: LoopSetup, fs: VFDFilterSpec):
    if fs.max_gain is None and fs.small_gain_margin is None:
        return None

    def bound(omega):
        b = np.full(np.shape(omega), np.inf)
        if fs.max_gain is not None:
            b = np.minimum(b, fs.max_gain)
        if fs.small_gain_margin is not None:
            with np.errstate(divide="ignore"):
                b = np.minimum(b, (1.0 - fs.small_gain_margin) / st.loop_factor(omega))
        return b

    return bound


def design(problem, *, method: str = "cvxpy", solver: str = "CLARABEL", solver_options=None,
           evaluate: bool = True, **options) -> Design:
    """Design ``G`` of ``F(z, d)`` for ``problem`` (see the module docstring).

    Parameters
    ----------
    problem : synth.problem.Problem
        A loaded ``vfd`` problem.
    method : {"cvxpy", "closed_form", "paper"}
    solver : str
    solver_options : dict, optional
    evaluate : bool
        Also run the sweep of ``[evaluation]``.
    **options
        ``max_gain``, ``small_gain_margin``, ``objective``, ``simulate``, ``scans``.

    Returns
    -------
    Design
        ``values``: ``G`` (rows n = N1..N2, columns k = 0..K, monomial basis in d), ``n1``,
        ``max_gain`` (max |F| on the verification grid), ``wls_error``, ...;
        ``evaluation``: ``scans`` (Table II / Fig. 6).

    Raises
    ------
    TypeError
        Unknown options.
    ValueError
        Constraints or minimax with a method other than ``"cvxpy"``.
    synth.ProblemError
        Unstable PI loop.
    """
    unknown = sorted(set(options) - set(_OPTIONS))
    if unknown:
        raise TypeError(f"vfd design: unexpected option(s) {', '.join(unknown)}; "
                        f"accepted: {', '.join(_OPTIONS)}")
    if method not in METHODS:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    spec: VFDSpec = problem.spec
    fs = filter_spec_with(spec.filter, **{k: options[k] for k in
                                          ("max_gain", "small_gain_margin", "objective")
                                          if k in options})
    spec = dataclasses.replace(spec, filter=fs)
    st = LoopSetup(spec)
    constrained = fs.max_gain is not None or fs.small_gain_margin is not None
    if method != "cvxpy" and (constrained or fs.objective != "wls"):
        raise ValueError(f"method {method!r} solves the unconstrained WLS problem only; "
                         "max_gain, small_gain_margin and objective='minimax' need "
                         "method='cvxpy'")
    t0 = time.perf_counter()
    extra = {}
    if method == "paper":
        G, status = g_paper(fs), "optimal"
    elif method == "closed_form":
        G, status = g_closed_form(fs), "optimal"
    else:
        res = g_cvxpy(fs, solver=solver, solver_options=solver_options, objective=fs.objective,
                      bound=_bound(st, fs))
        G, status = res.G, res.status
        extra = {"iterations": res.iterations, "constraint_points": res.constraint_points,
                 "solver_seconds": res.solver_seconds}
    seconds = time.perf_counter() - t0
    values = {"G": None, "n1": fs.n1, "n2": fs.n2, "K": fs.k, "length": fs.length,
              "objective_kind": fs.objective, "max_gain_bound": fs.max_gain,
              "small_gain_margin": fs.small_gain_margin, "kc": spec.kc,
              "q_taps": spec.q_taps, "fs_hz": spec.fs_hz,
              "inverse": {"b": st.inverse.b, "a": st.inverse.a, "m": st.inverse.m,
                          "n_u": st.inverse.n_u, "n_c": st.inverse.n_c, "r": st.inverse.r,
                          "beta": st.inverse.beta}, **extra}
    objective = None
    if G is not None:
        omv, dv, sg, fabs = fdfrc_small_gain(st, G, fs.n1)
        i, j = np.unravel_index(np.argmax(fabs), fabs.shape)
        values.update({
            "G": G, "max_gain": float(fabs[i, j]),
            "max_gain_at": {"frequency_hz": float(st.hz(omv[i])), "d": float(dv[j])},
            "small_gain_max": float(sg.max()),
            "wls_error": wls_error(G, fs), "minimax_error": minimax_error(G, fs)})
        objective = values["wls_error"] if fs.objective == "wls" else values["minimax_error"]
    cert = certificate(st, values)
    evaluation = {}
    if evaluate and G is not None and spec.evaluation is not None:
        evaluation = _evaluate(st, G, omega_check=np.linspace(0, np.pi, 801),
                               scans=options.get("scans"), simulate_time=options.get("simulate"))
    msg = {"infeasible": "no F(z,d) of this length meets the bounds on the verification grid "
                         "(lower small_gain_margin or raise max_gain)"}.get(status, "")
    return Design(task=TASK, method=method, solver=solver if method == "cvxpy" else None,
                  status=status, objective=objective, solve_seconds=seconds, values=values,
                  certificate=cert, problem=problem, evaluation=evaluation, message=msg,
                  artifacts={"setup": st})


def certify(problem, values: dict):
    """Re-evaluate the certificate of stored design ``values`` (``synth check``)."""
    spec = problem.spec
    fs = filter_spec_with(spec.filter, max_gain=values.get("max_gain_bound"),
                          small_gain_margin=values.get("small_gain_margin"))
    return certificate(LoopSetup(dataclasses.replace(spec, filter=fs)), values)


def export_tables(design_dict: dict):
    """Tables ``G`` (L x (K+1)), ``q_taps``, ``ci_b``, ``ci_a`` and the delays as metadata."""
    v = design_dict["design"]
    tables = {"G": np.asarray(v["G"], dtype=float), "q_taps": np.asarray(v["q_taps"], float),
              "ci_b": np.asarray(v["inverse"]["b"], float),
              "ci_a": np.asarray(v["inverse"]["a"], float)}
    meta = {"fs_hz": v["fs_hz"], "n1": v["n1"], "m": v["inverse"]["m"], "kc": v["kc"],
            "note": "f_n(d) = sum_k G[n - n1][k] d^k; FDFRC: N~ = floor(fs/f_d), d = fs/f_d - N~; "
                    "RC path kc z^-(N~ + n1 - m) f(z) C_i(z) / (1 - z^-(N~ + n1) f(z)) "
                    "(seed 000 Fig. 1, eq. 18)"}
    return tables, meta
