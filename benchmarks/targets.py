"""The speed and memory targets on this 2-core machine, and whether a run met them.

Each target names a case and a number in its result; ``evaluate`` says ``met`` or
``missed`` and by how much: the factor the measured number would have to improve by
(``value / bound`` for an upper bound, ``bound / value`` for a lower one).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["TARGETS", "Target", "evaluate", "lookup"]


@dataclass(frozen=True)
class Target:
    name: str
    case: str
    key: str  # dotted path in the case's result
    op: str  # "<=" or ">="
    bound: float
    unit: str = ""


TARGETS = (
    # batch redesign at speed: batch figures: one BLAS thread per worker (the
    # `synth batch` default); the solver ratios: the process's BLAS setting (see README)
    Target("batch: 1000 fractional-RC scans as 1000 files, 2 workers", "batch_vfd_scans_w2",
           "total_for_target_s", "<=", 30.0, "s"),
    Target("batch: 1000 fractional-RC scans in one file, exact steady state",
           "batch_vfd_onefile", "total_for_target_s", "<=", 10.0, "s"),
    Target("batch: 1000 fractional-RC scans in one file, time simulation of each",
           "batch_vfd_onefile_sim", "total_for_target_s", "<=", 60.0, "s"),
    Target("batch: mrc_lowpass, 100 perturbed plants, 2 workers", "batch_mrc_lowpass_w2",
           "total_for_target_s", "<=", 20.0, "s"),
    Target("batch: continuous_rc, 100 perturbed plants, 2 workers", "batch_continuous_rc_w2",
           "total_for_target_s", "<=", 25.0, "s"),
    Target("vfd: CVXPY warm / closed form", "solver_vfd", "ratio_warm", "<=", 3.0, "x"),
    Target("vfd: CVXPY cold / closed form", "solver_vfd", "ratio_cold", "<=", 20.0, "x"),
    Target("fir_inverse: CVXPY (cold) / closed form", "solver_fir_inverse", "ratio_cold", "<=",
           10.0, "x"),
    Target("fir_inverse: closed form", "solver_fir_inverse", "closed_form.min_s", "<=", 2.0,
           "s"),
    # measured stages: design + certificate from the FRD within 2x of the model-based one
    Target("measured: mrc_lowpass FRD / model design + certificate", "measured_model_vs_data",
           "mrc_lowpass.ratio", "<=", 2.0, "x"),
    Target("measured: continuous_rc FRD / model design + certificate",
           "measured_model_vs_data", "continuous_rc.ratio", "<=", 2.0, "x"),
    Target("measured: vfd FRD / model design + certificate", "measured_model_vs_data",
           "vfd.ratio", "<=", 2.0, "x"),
    Target("simulation LTI, seed 001 loop", "sim_seed001_lti", "samples_per_s", ">=", 5e6,
           "samples/s"),
    Target("simulation LTI, seed 000 loop", "sim_seed000_lti", "samples_per_s", ">=", 5e6,
           "samples/s"),
    Target("simulation LTI, seed 003 loop", "sim_seed003_lti", "samples_per_s", ">=", 5e6,
           "samples/s"),
    Target("simulation hysteresis, seed 001 loop", "sim_seed001_hysteresis", "samples_per_s",
           ">=", 1e5, "samples/s"),
    Target("simulation hysteresis, seed 000 loop", "sim_seed000_hysteresis", "samples_per_s",
           ">=", 1e5, "samples/s"),
    Target("simulation hysteresis, seed 003 loop", "sim_seed003_hysteresis", "samples_per_s",
           ">=", 1e5, "samples/s"),
)


def lookup(result: dict, key: str):
    """``result["a"]["b"]`` for ``key = "a.b"``; ``None`` when absent.

    Examples
    --------
    >>> lookup({"a": {"b": 2.0}}, "a.b"), lookup({"a": {}}, "a.b")
    (2.0, None)
    """
    x = result
    for part in key.split("."):
        if not isinstance(x, dict) or part not in x:
            return None
        x = x[part]
    return x


def evaluate(results: dict, targets=TARGETS) -> list[dict]:
    """One row per target: ``value``, ``status`` (``met`` / ``missed`` / ``not measured``),
    ``factor`` (how many times the value must improve: > 1 when missed) and ``text``.

    Examples
    --------
    >>> t = Target("x", "c", "v", "<=", 10.0, "s")
    >>> [r["status"] for r in evaluate({"c": {"v": 12.0}}, [t])]
    ['missed']
    >>> evaluate({"c": {"v": 12.0}}, [t])[0]["text"]
    'missed by 1.2x (12 s > 10 s)'
    >>> evaluate({}, [t])[0]["status"]
    'not measured'
    """
    rows = []
    for t in targets:
        res = results.get(t.case)
        value = None if res is None else lookup(res, t.key)
        row = {"target": t.name, "case": t.case, "key": t.key, "op": t.op, "bound": t.bound,
               "unit": t.unit, "value": value}
        if value is None:
            why = "case not run" if res is None else res.get("error", "no value").splitlines()[-1]
            row.update(status="not measured", factor=None, text=f"not measured ({why})")
        else:
            v = float(value)
            if t.op == "<=":
                factor = v / t.bound if t.bound else float("inf")
                ok, sym = v <= t.bound, ">"
            else:
                factor = t.bound / v if v > 0 else float("inf")
                ok, sym = v >= t.bound, "<"
            unit = f" {t.unit}" if t.unit and t.unit != "x" else ("x" if t.unit == "x" else "")
            vs, bs = f"{v:.3g}{unit}", f"{t.bound:.3g}{unit}"
            if ok:
                text = f"met ({vs} {'<=' if t.op == '<=' else '>='} {bs})"
            else:
                text = f"missed by {factor:.2g}x ({vs} {sym} {bs})"
            if res.get("extrapolated_from"):
                text += f", extrapolated linearly from {res['extrapolated_from']} items"
            if res.get("from_run"):
                text += f" [run of {res['from_run']}]"
            row.update(status="met" if ok else "missed", factor=factor, text=text)
        rows.append(row)
    return rows
