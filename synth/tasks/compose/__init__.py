"""Task ``compose``: plug-in RC loops assembled from the parts of every seed.

A problem names the stage (plant, PI) and one or more ``[[scheme]]`` combinations of an
internal model (``rc``, ``mrc``), a fractional-delay part (``round``, ``lagrange``,
``vfd``, ``thiran``), a low-pass (``none``, ``family``, ``fir``, ``butterworth``) and a learning
filter (``zpetc``, ``fir_inverse``) -- see :mod:`.spec` and :mod:`.components`.  Each is
certified by the small-gain condition of the combined loop on a verification grid 8x
denser than any design grid (4x in ``d`` where F(z,d) is involved) and by its closed-loop
poles where the state dimension allows (:mod:`.certify`), then simulated on the harness
(:mod:`.evaluate`).

Methods
-------
``"cvxpy"``
    F(z,d) with ``design = "combined"`` is the CVXPY program of
    :func:`.fractional.design_combined`, the FIR-inverse fit seed 004's least squares in
    CVXPY (both through :func:`synth.solve.solve`).
``"closed_form"``
    The FIR fit by QR / Cholesky; the constrained F(z,d) has no closed form, so this method
    accepts only schemes without a combined F(z,d) (a ProblemError names the key).
    ``design = "wls"`` is seed 000's eq. (16) by QR in both methods.
"""

from __future__ import annotations

import re
import time

import numpy as np

from ...errors import ProblemError
from ...harness import PluginLoop, Stage
from ...lti import pi_controller, require_stable_loop
from ...result import Certificate, Check, Design
from .certify import checks as _checks
from .certify import small_gain
from .components import Learning, compose, learning_filter
from .evaluate import evaluate_composition, harmonic_breakdown
from .plot import plot
from .spec import ComposeSpec, SchemeSpec, parse_spec

TASK = "compose"
METHODS = ("cvxpy", "closed_form")

__all__ = ["TASK", "METHODS", "ComposeSpec", "SchemeSpec", "parse_spec", "design", "certify",
           "plot", "export_tables", "build"]


def _baseline(spec):
    ctrl = pi_controller(spec.kp, spec.ki, spec.fs_hz)
    rho = require_stable_loop(spec.plant, ctrl, what="PI baseline loop")
    return PluginLoop(spec.plant, ctrl, fs_hz=spec.fs_hz), rho


def _learning_from_values(v: dict) -> Learning:
    st = tuple(Stage.filter(b, a) for b, a in v["stages"])
    return Learning(v["kind"], st, int(v["m"]), v["inverts"], dict(v.get("info", {})))


def _learning_values(lf: Learning) -> dict:
    return {"kind": lf.kind, "m": lf.m, "inverts": lf.inverts,
            "stages": [[s.b.tolist(), s.a.tolist()] for s in lf.stages],
            "info": {k: v for k, v in lf.info.items() if k not in ("taps", "b", "a")}}


def build(problem, *, method: str = "cvxpy", solver: str = "CLARABEL", solver_options=None,
          values: dict | None = None):
    """All compositions of ``problem``: ``(baseline, rho, {scheme: {scan: Composition}})``.

    With ``values`` (a stored design), the learning filters and F(z,d) are taken from it
    instead of being identified and designed again.
    """
    spec = problem.spec
    baseline, rho = _baseline(spec)
    comps, learned = {}, {}
    for i, sch in enumerate(spec.schemes):
        stored = (values or {}).get("schemes", [None] * len(spec.schemes))[i] if values else None
        key = (sch.inject, tuple(sorted(sch.learning.items())))  # same experiment, same filter
        if stored:
            lf = _learning_from_values(stored["learning"])
        elif key in learned:
            lf = learned[key]
        else:
            lf = learned[key] = learning_filter(spec, sch, baseline, method=method,
                                                solver=solver, solver_options=solver_options)
        cache = {}
        if stored and stored.get("G") is not None:
            cache[(sch.name, sch.vfd)] = (np.asarray(stored["G"], float),
                                          stored.get("vfd_design", {}))
        comps[sch.name] = {scan: compose(spec, sch, scan, baseline=baseline, learning=lf,
                                         solver=solver, solver_options=solver_options,
                                         vfd_cache=cache)
                           for scan in spec.scan_hz}
    return baseline, rho, comps


def _values(spec, comps, rho) -> dict:
    out = {"fs_hz": spec.fs_hz, "baseline_pole_modulus": rho, "schemes": []}
    for sch in spec.schemes:
        per = comps[sch.name]
        first = next(iter(per.values()))
        entry = {"name": sch.name, "inject": sch.inject, "periods": sch.periods,
                 "internal_model": dict(sch.internal_model), "delay": dict(sch.delay),
                 "lowpass": dict(sch.lowpass), "learning": _learning_values(first.learning),
                 "G": None if first.G is None else np.asarray(first.G).tolist(),
                 "n1": None if sch.vfd is None else sch.vfd.n1,
                 "vfd_design": first.vfd_design,
                 "filter_lengths": {"learning": int(sum(s.b.size for s in
                                                        first.learning.stages)),
                                    "delay_lowpass": int(first.h.b.size)},
                 "per_scan": [{"scan_hz": c.scan_hz, "N": c.period, "n_int": c.n_int,
                               "d": c.d, "h_taps": c.h.b.tolist(), "h_den": c.h.a.tolist(),
                               "h_advance": c.h.advance} for c in per.values()]}
        out["schemes"].append(entry)
    return out


def _certificate(spec, comps, rho) -> Certificate:
    cs = [Check(name="baseline_stability", value=rho, bound=1.0, worst_frequency_hz=None,
                grid_points=0, description="largest pole modulus of the PI loop (Theorem 1 "
                                           "of seeds 000/001 assumes it stable)")]
    for per in comps.values():
        for c in per.values():
            cs += _checks(spec, c)
    return Certificate(tuple(cs))


def design(problem, *, method: str = "cvxpy", solver: str = "CLARABEL", solver_options=None,
           evaluate: bool = True, **options) -> Design:
    """Assemble, certify and simulate every scheme of ``problem``.

    Returns
    -------
    Design
        ``values["schemes"]``: per scheme its components, learning filter, ``G`` of F(z,d)
        and per-scan delays; ``evaluation["scans"]``: per scan ``{scan_hz, N, schemes:
        {name: {e_rms_pct, e_max_pct, sensitivity_db, small_gain_max, predicted}}}``
        plus ``PI``.

    Raises
    ------
    TypeError
        Unknown options.
    synth.ProblemError
        Bad combinations, an unstable baseline, a period too short for a scheme.
    """
    if options:
        raise TypeError(f"compose design: unexpected option(s) {', '.join(sorted(options))}")
    if method not in METHODS:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    spec = problem.spec
    if method == "closed_form":
        for i, sch in enumerate(spec.schemes):
            if sch.vfd is not None and sch.vfd.design == "combined":
                raise ProblemError("the combined F(z,d) design has no closed form; use "
                                   "method='cvxpy'", key=f"scheme[{i}].delay.design")
    t0 = time.perf_counter()
    baseline, rho, comps = build(problem, method=method, solver=solver,
                                 solver_options=solver_options)
    seconds = time.perf_counter() - t0
    values = _values(spec, comps, rho)
    cert = _certificate(spec, comps, rho)
    evaluation, artifacts = {}, {"compositions": comps, "baseline": baseline}
    if evaluate and spec.evaluation:
        evaluation, traces = _evaluate(spec, comps, baseline)
        artifacts["traces"] = traces
    objs = [s["vfd_design"].get("objective") for s in values["schemes"]
            if s["vfd_design"] and s["vfd_design"].get("objective") is not None]
    return Design(task=TASK, method=method, solver=solver if method == "cvxpy" else None,
                  status="optimal", objective=objs[0] if objs else None,
                  solve_seconds=seconds, values=values, certificate=cert, problem=problem,
                  evaluation=evaluation, artifacts=artifacts)


def _evaluate(spec, comps, baseline):
    ev = spec.evaluation
    fs = spec.fs_hz
    scans, traces = [], {}
    for scan in spec.scan_hz:
        row = {"scan_hz": scan, "N": fs / scan, "schemes": {}}
        pi_pred = harmonic_breakdown(baseline, ev, scan, fs)
        row["PI"] = {"predicted_e_rms_pct": pi_pred["e_rms_pct"]}
        omega = np.linspace(0.0, np.pi, 4097)
        for name, per in comps.items():
            c = per[scan]
            res, e = evaluate_composition(c, ev, fs)
            res["small_gain_max"] = float(np.max(small_gain(c.loop, omega)))
            row["schemes"][name] = res
            traces[(name, scan)] = e
        scans.append(row)
    return {"scans": scans, "reference": ev["reference"], "range_um": ev["range_um"]}, traces


def certify(problem, values: dict) -> Certificate:
    """Re-evaluate the certificate of stored design ``values`` (``synth check``)."""
    _, rho, comps = build(problem, values=values)
    return _certificate(problem.spec, comps, rho)


def export_tables(design_dict: dict):
    """Coefficient tables: per scheme the learning filter and, with F(z,d), its ``G``."""
    v = design_dict["design"]
    tables, meta = {}, {"fs_hz": v["fs_hz"]}
    for s in v["schemes"]:
        key = re.sub(r"\W", "_", s["name"])
        if key[:1].isdigit():
            key = "s_" + key
        for j, (b, a) in enumerate(s["learning"]["stages"]):
            tables[f"{key}_learning{j}_b"] = np.asarray(b, float)
            tables[f"{key}_learning{j}_a"] = np.asarray(a, float)
        if s["G"] is not None:
            tables[f"{key}_G"] = np.asarray(s["G"], float)
            meta[f"{key}_n1"] = s["n1"]
        meta[f"{key}_m"] = s["learning"]["m"]
    return tables, meta
