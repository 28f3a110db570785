"""The registry of benchmark cases: ``CASES[name] = Case(...)``, in run order.

A case is selected by ``--only`` through its name, its group (``solver``, ``simulation``,
``batch``, ``baseline``) or its task (``mrc_lowpass``, ...).  Tasks not present in this
checkout (``synth.tasks.available_tasks()``) contribute no cases.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import partial

__all__ = ["BATCH_ITEMS", "CASES", "Case", "VFD_SCANS", "select"]

#: Items of the perturbed-plant batches (full, quick).
BATCH_ITEMS = (100, 1)
#: Scan frequencies of the fractional-RC sweep (full, quick), and their range (Hz): seed 000
#: Table II spans 100 - 1587.3 Hz, i.e. periods N = fs/f of 500 down to 31.5 samples.
VFD_SCANS = (1000, 2)
VFD_SCAN_RANGE_HZ = (100.0, 1587.3)
#: The sweep's periods N = fs/f are geometric in samples and written to this resolution
#: (Table II's own N column has 32.5 and 31.5): the exact steady state needs a sample period
#: p (fs/f = p/q), at most 100 N = 50000 samples here; 898 of 1000 geometric float rates
#: have none below 2**22 samples.
VFD_PERIOD_RESOLUTION = 0.01
#: Environment variables through which ``python -m benchmarks`` passes smaller sizes to the
#: child processes.
ENV_BATCH_ITEMS, ENV_VFD_SCANS = "SYNTH_BENCH_BATCH_ITEMS", "SYNTH_BENCH_VFD_SCANS"


@dataclass(frozen=True)
class Case:
    name: str
    group: str
    task: str
    fn: object = field(repr=False)
    timeout_s: float = 1800.0
    description: str = ""

    def run(self, *, quick: bool) -> dict:
        out = self.fn(quick=quick)
        out.setdefault("task", self.task)
        out.setdefault("description", self.description)
        return out


def _imports(quick: bool = False) -> dict:
    """The interpreter with synth, cvxpy, Clarabel, numba and the harness imported."""
    import time

    t0 = time.perf_counter()
    import clarabel  # noqa: F401
    import cvxpy  # noqa: F401

    import synth  # noqa: F401
    import synth.harness  # noqa: F401
    import synth.tasks

    failed = {}
    for name in synth.tasks.available_tasks():
        try:
            synth.tasks.get_task(name)
        except Exception as exc:  # a task being written by someone else: report, go on
            failed[name] = f"{type(exc).__name__}: {exc}"
    return {"kind": "baseline", "import_s": time.perf_counter() - t0,
            "tasks": list(synth.tasks.available_tasks()), "import_failures": failed}


def _solver(name: str, quick: bool = False) -> dict:
    from . import solver

    return getattr(solver, name)(quick)


def _methods(task: str, quick: bool = False) -> dict:
    from .methods import task_methods

    return task_methods(task, quick)


def _sim(builder: str, hysteresis: bool, quick: bool = False) -> dict:
    from . import simulation

    return simulation.throughput(getattr(simulation, builder), hysteresis=hysteresis,
                                 quick=quick)


def _measured(tasks, quick: bool = False) -> dict:
    from .measured import model_vs_data

    return model_vs_data(quick, tasks)


def _export(quick: bool = False) -> dict:
    from .export import export_formats

    return export_formats(quick)


def _crc_core(raw):
    """A redesign of the seed's method: the beyond-seed rich R and omega_Q sweep left out."""
    raw["rc"]["rich_R"] = False
    raw["rc"]["q_cutoff_sweep_hz"] = []


def _perturbed(task_file: str, workers: int, edit=None, quick: bool = False) -> dict:
    from .batch import perturbed_plants, run_batch

    n = _count(ENV_BATCH_ITEMS, BATCH_ITEMS, quick)
    tables = perturbed_plants(task_file, n, edit=edit)
    out = run_batch(tables, workers=workers, evaluate=False, stem=task_file.split(".")[0])
    out["sweep"] = (f"{n} perturbed plants (gain +-3 %, poles +-2-3 %), one redesign each "
                    "(--no-evaluate)")
    if edit is _crc_core:
        out["sweep"] += "; rich_R = false, no q_cutoff sweep (the beyond-seed extras)"
    _scale(out, n, BATCH_ITEMS[0])
    return out


def _blas(task_file: str, workers: int, edit=None, quick: bool = False) -> dict:
    """The same perturbed-plant batch twice, back to back: one BLAS thread per worker (the
    default) and the environment's setting (``--blas-threads 0``: OpenBLAS's own choice,
    one thread per core, unless ``python -m benchmarks --blas-threads`` set one)."""
    from .batch import perturbed_plants, run_batch

    n = _count(ENV_BATCH_ITEMS, BATCH_ITEMS, quick)
    tables = perturbed_plants(task_file, n, edit=edit)
    stem = task_file.split(".")[0]
    pinned = run_batch(tables, workers=workers, evaluate=False, stem=stem)
    free = run_batch(tables, workers=workers, evaluate=False, stem=stem, blas_threads=0)
    return {"kind": "batch_blas", "items": n, "workers": workers, "pinned": pinned,
            "environment": free, "blas_environment": os.environ.get("OPENBLAS_NUM_THREADS"),
            "ratio_environment_over_pinned": free["total_s"] / pinned["total_s"],
            "cpu_ratio_environment_over_pinned": (free["cpu_s"] / pinned["cpu_s"]
                                                  if pinned["cpu_s"] else None),
            "sweep": f"{n} perturbed plants, --no-evaluate, with and without one BLAS thread "
                     "per worker"}


def _scale(out: dict, n: int, target: int) -> None:
    """``total_for_target_s``: the total scaled to the target's item count (linear, an upper
    bound: the one-off start-up is scaled too), marked when extrapolated."""
    out["total_for_target_s"] = out["total_s"] * target / n
    out["target_items"] = target
    if n != target:
        out["extrapolated_from"] = n


def _count(env: str, sizes, quick: bool) -> int:
    """``sizes[1]`` when quick, else ``$env`` if set (``--vfd-scans`` / ``--batch-items``),
    else ``sizes[0]``."""
    if quick:
        return sizes[1]
    return int(os.environ.get(env, sizes[0]))


def scan_rates(n: int) -> list[float]:
    """``n`` scan rates ``fs/N`` of seed 000 (fs = 50 kHz): ``N`` geometric from 500 to
    31.5 samples, rounded to :data:`VFD_PERIOD_RESOLUTION`.

    Examples
    --------
    >>> scan_rates(2)
    [100.0, 1587.3015873015872]
    """
    import numpy as np

    fs = 50e3
    lo, hi = VFD_SCAN_RANGE_HZ
    steps = round(1 / VFD_PERIOD_RESOLUTION)  # N = k / steps
    ks = np.round(np.geomspace(fs / lo, fs / hi, n) * steps)
    return [fs * steps / float(k) for k in ks]


def _scans(workers: int, one_file: bool = False, simulate: bool | None = None,
           blas_threads: int | None = None, quick: bool = False) -> dict:
    from .batch import run_batch, scan_sweep

    n = _count(ENV_VFD_SCANS, VFD_SCANS, quick)
    scans = scan_rates(n)
    tables = scan_sweep("fractional_rc.toml", scans, one_file=one_file)
    if simulate is not None:
        for t in tables:
            t["evaluation"]["simulate"] = simulate
    out = run_batch(tables, workers=workers, evaluate=True, stem="fractional_rc",
                    blas_threads=blas_threads)
    lo, hi = VFD_SCAN_RANGE_HZ
    sim = ("time simulation of every scan" if simulate or simulate is None
           else "exact steady state only, simulate = false")
    out["sweep"] = (f"{n} scan frequencies fs/N ({lo:g}-{hi:g} Hz, N geometric to "
                    f"{VFD_PERIOD_RESOLUTION:g} sample), {sim}")
    if one_file:
        out["sweep"] = "one problem file holding " + out["sweep"] + (
            ": design once, certify, evaluate each")
        out["scans"] = n
        out["per_scan_s"] = out["total_s"] / n
    else:
        out["sweep"] = (f"{n} problem files differing only in the scan frequency: "
                        + out["sweep"])
    _scale(out, n, VFD_SCANS[0])
    return out


def _available() -> tuple[str, ...]:
    from synth.tasks import available_tasks

    return available_tasks()


def _build() -> dict[str, Case]:
    tasks = _available()
    cases = [Case("baseline_imports", "baseline", "-", _imports, 300,
                  "python + synth, cvxpy, clarabel, numba, every task module imported")]
    from . import solver

    for task in tasks:  # a dedicated solver case where one is written, else every method
        if hasattr(solver, task):
            cases.append(Case(f"solver_{task}", "solver", task, partial(_solver, task), 1200))
        else:
            cases.append(Case(f"methods_{task}", "solver", task, partial(_methods, task), 1200,
                              "every method end to end (no dedicated solver case)"))
    sims = [("seed000", "vfd", "seed000_loop"), ("seed001", "mrc_lowpass", "seed001_loop"),
            ("seed003", "continuous_rc", "seed003_loop")]
    for seed, task, builder in sims:
        if task in tasks:
            for hyst in (False, True):
                path = "hysteresis" if hyst else "lti"
                cases.append(Case(f"sim_{seed}_{path}", "simulation", task,
                                  partial(_sim, builder, hyst), 600))
    batches = [("mrc_lowpass", "mrc_lowpass.toml", None),
               ("continuous_rc", "continuous_rc.toml", _crc_core)]
    for task, file, edit in batches:
        if task in tasks:
            for w in (1, 2):
                cases.append(Case(f"batch_{task}_w{w}", "batch", task,
                                  partial(_perturbed, file, w, edit), 3600))
            cases.append(Case(f"batch_{task}_w2_blas", "batch", task,
                              partial(_blas, file, 2, edit), 3600,
                              "the w2 batch with one BLAS thread per worker and without"))
    measured = [t for t in ("mrc_lowpass", "continuous_rc", "vfd") if t in tasks]
    if measured:
        cases.append(Case("measured_model_vs_data", "measured", "-",
                          partial(_measured, tuple(measured)), 1800,
                          "design + certificate of the same stage from its model and from "
                          "its noise-free FRD, paper sizes (mrc_lowpass, continuous_rc, vfd)"))
    if "vfd" in tasks:
        for w in (1, 2):
            cases.append(Case(f"batch_vfd_scans_w{w}", "batch", "vfd", partial(_scans, w),
                              3600))
        cases.append(Case("batch_vfd_onefile", "batch", "vfd",
                          partial(_scans, 1, True, False), 1800,
                          "one file of all scans, the exact steady state (simulate = false)"))
        cases.append(Case("batch_vfd_onefile_sim", "batch", "vfd",
                          partial(_scans, 1, True, True), 1800,
                          "one file of all scans, each also simulated in time"))
    from .export import DESIGNS

    if any(d[1] in tasks for d in DESIGNS):
        cases.append(Case("export_c_loop", "export", "-", _export, 1800,
                          "the exported C loop per numeric format: ns per step compiled "
                          "(-O2) and emulated, export_loop's wall time (seeds 001, 000, 003)"))
    return {c.name: c for c in cases}


CASES = _build()


def select(only) -> list[Case]:
    """Cases whose name, group or task is in ``only`` (all when ``only`` is empty).

    Raises
    ------
    ValueError
        A name that selects nothing.
    """
    if not only:
        return list(CASES.values())
    out = []
    for key in only:
        hit = [c for c in CASES.values() if key in (c.name, c.group, c.task)]
        if not hit:
            names = ", ".join(CASES)
            raise ValueError(f"--only: {key!r} selects no case; cases: {names}; or a group "
                             "(baseline, solver, simulation, batch) or a task name")
        out += [c for c in hit if c not in out]
    return [c for c in CASES.values() if c in out]
