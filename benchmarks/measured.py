"""Designs from data against designs from the model, at the paper sizes (issue: measured stages).

For each task the same stage twice, in one run, timed end to end (problem loading, setup,
design and certificate; ``synthesize(..., evaluate=False)``):

* ``model`` -- the shipped paper-size problem file, its plant the seed's model;
* ``data`` -- the same file with the plant replaced by its noise-free frequency response
  (``problems/data/<seed>_model.csv``, ``kind = "frd"``): the design from data (a rational
  fit where the task needs polynomials, ``synth.plant.design_model``; the LPs / fits on the
  measured points) and the certificate on the measured points.

``ratio`` is ``data / model`` of the minimum times; the target is ``<= 2``.  Where the
design fits a model, ``fit_s`` times the fit alone (``fit_model`` with its order
selection), ``ratio_without_fit`` is the ratio without it, and ``ratio_pinned_fit`` the
ratio of the data design with the order and delay the search found pinned by
``[plant.fit]`` (what a lab that has identified its stage once runs on every redesign:
one fit, no search; not the target, which is the search's).  The two designs
are checked to agree (the objective within 1 %) so the timed work is the same problem.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from .timing import best_of

__all__ = ["model_vs_data"]

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
DATA = PROBLEMS / "data"


def _crc_core(raw):
    """The seed's method: the beyond-seed rich R and omega_Q sweep left out."""
    raw["rc"]["rich_R"] = False
    raw["rc"]["q_cutoff_sweep_hz"] = []


#: task -> (problem file, data file, frd table extras, edit, synthesize options)
STAGES = {
    "mrc_lowpass": ("mrc_lowpass.toml", "seed001_model.csv", {"fs_hz": 50e3}, None, {}),
    "continuous_rc": ("continuous_rc.toml", "seed003_model.csv", {}, _crc_core, {}),
    "vfd": ("fractional_rc.toml", "seed000_model.csv", {"fs_hz": 50e3}, None, {}),
}


def _raw(task: str, data: bool, fit: dict | None = None) -> dict:
    file, csv, extra, edit, _ = STAGES[task]
    raw = tomllib.loads((PROBLEMS / file).read_text())
    raw.pop("evaluation", None)  # design + certificate only
    if edit is not None:
        edit(raw)
    if data:
        raw["plant"] = {"kind": "frd", "file": str(DATA / csv), **extra}
        if fit:
            raw["plant"]["fit"] = dict(fit)
    return raw


def _one(task: str, data: bool, fit: dict | None = None):
    from synth import load_problem, synthesize

    p = load_problem(_raw(task, data, fit), source=str(PROBLEMS / STAGES[task][0]))
    return synthesize(p, evaluate=False, **STAGES[task][4])


def model_vs_data(quick: bool = False, tasks=tuple(STAGES)) -> dict:
    """``{task: {model, data, ratio, ...}}`` and ``ratio_max`` (see the module docstring)."""
    repeats = 1 if quick else 3
    out = {"kind": "measured", "repeats": repeats}
    worst = 0.0
    for task in tasks:
        _one(task, True)  # untimed: first-call costs (numba, cvxpy) and the file cache
        m = best_of(lambda task=task: _one(task, False), repeats)
        d = best_of(lambda task=task: _one(task, True), repeats)
        dm, dd = m.value, d.value
        agree = (dm.objective is not None and dd.objective is not None
                 and abs(dd.objective - dm.objective) <= 0.01 * abs(dm.objective))
        ratio = d["min_s"] / m["min_s"]
        worst = max(worst, ratio)
        fit_s = pinned = None
        mf = dd.values.get("model_fit")
        if mf:  # what the rational fit (order selection) costs alone
            from synth import load_problem
            from synth.measured.fit import fit_model

            plant = load_problem(_raw(task, True)).spec.plant
            fit_s = best_of(lambda plant=plant: fit_model(plant), 1)["min_s"]
            fit = {"order": mf["order"]}
            if plant.fs_hz is not None:
                fit["delay"] = mf["delay"]
            pinned = best_of(lambda task=task, fit=fit: _one(task, True, fit), repeats)
            if pinned.value.objective != dd.objective:  # pragma: no cover - a defect
                raise RuntimeError(f"{task}: the pinned fit {fit} designed another filter")
        out[task] = {"model": dict(m), "data": dict(d), "ratio": ratio,
                     "certified": {"model": dm.certificate.passed,
                                   "data": dd.certificate.passed},
                     "objective": {"model": dm.objective, "data": dd.objective},
                     "agree_1pct": bool(agree),
                     "model_fit": (dd.values.get("model_fit") or {}).get("order"),
                     "fit_s": fit_s,
                     "ratio_without_fit": (None if fit_s is None
                                           else (d["min_s"] - fit_s) / m["min_s"]),
                     "data_pinned_fit": None if pinned is None else dict(pinned),
                     "ratio_pinned_fit": (None if pinned is None
                                          else pinned["min_s"] / m["min_s"]),
                     "checks": {"model": len(dm.certificate.checks),
                                "data": len(dd.certificate.checks)}}
        print(f"  {task}: model {m['min_s']:.2f} s, data {d['min_s']:.2f} s, "
              f"ratio {ratio:.2f}"
              + ("" if fit_s is None else f" (fit {fit_s:.2f} s of it; the fit's order and "
                                          f"delay pinned: ratio "
                                          f"{pinned['min_s'] / m['min_s']:.2f})")
              + f" (objective {dm.objective:.6g} vs {dd.objective:.6g}; "
              f"certified {dm.certificate.passed}/{dd.certificate.passed})", flush=True)
    out["ratio_max"] = worst
    return out
