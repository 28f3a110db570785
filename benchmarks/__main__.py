"""``python -m benchmarks [--quick] [--only NAME ...] [--out FILE] [--merge FILE] [--list]``.

Runs the selected cases (all by default), each in its own child process, prints the
table and writes the whole run as JSON (default ``benchmarks/results.json``, git-ignored).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

from . import cases as registry
from .report import format_report
from .runner import run_case
from .targets import evaluate

DEFAULT_OUT = Path(__file__).resolve().parent / "results.json"


def _versions() -> dict:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for pkg in ("synth", "numpy", "scipy", "cvxpy", "clarabel", "numba"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = None
    return out


def _write(path: Path, run: dict) -> None:
    """Atomically (temp file + rename); after every case, so an interrupted run keeps what
    it measured (``meta.partial``)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(run, indent=2, allow_nan=False))
    os.replace(tmp, path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="small sizes (for the smoke test); numbers are not the paper size")
    ap.add_argument("--only", action="append", default=[], metavar="NAME",
                    help="a case, group (baseline/solver/simulation/batch) or task; repeatable")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="JSON output path")
    ap.add_argument("--merge", type=Path, action="append", default=[], metavar="FILE",
                    help="an earlier results JSON (repeatable): its cases not run now are "
                         "carried over (marked with that run's start time; targets see all)")
    ap.add_argument("--no-run", action="store_true",
                    help="run no case: only report the --merge files together")
    ap.add_argument("--batch-items", type=int, default=None, metavar="N",
                    help=f"perturbed plants per batch (default {registry.BATCH_ITEMS[0]})")
    ap.add_argument("--vfd-scans", type=int, default=None, metavar="N",
                    help=f"scan frequencies of the fractional-RC batch (default "
                         f"{registry.VFD_SCANS[0]}; fewer: the 1000-scan target is "
                         "extrapolated linearly and says so)")
    ap.add_argument("--blas-threads", type=int, default=None, metavar="N",
                    help="set OPENBLAS/OMP/MKL_NUM_THREADS=N for the case processes (default: "
                         "the libraries' own choice, one thread per core)")
    ap.add_argument("--list", action="store_true", help="list the cases and exit")
    args = ap.parse_args(argv)
    try:
        selected = registry.select(args.only)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.list:
        for c in selected:
            print(f"{c.name:32s} {c.group:11s} {c.task}")
        return 0
    for env, n in ((registry.ENV_BATCH_ITEMS, args.batch_items),
                   (registry.ENV_VFD_SCANS, args.vfd_scans)):
        if n is not None:
            if n < 1:
                print(f"error: expected a positive count, got {n}", file=sys.stderr)
                return 2
            os.environ[env] = str(n)  # inherited by the case processes
    if args.blas_threads is not None:
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ[var] = str(args.blas_threads)
    meta = {"started": datetime.now(UTC).isoformat(timespec="seconds"),
            "quick": args.quick, "only": args.only, "host": platform.node(),
            "cpus": os.cpu_count(), "loadavg_start": list(os.getloadavg()),
            "versions": _versions(), "batch_items": args.batch_items,
            "vfd_scans": args.vfd_scans, "blas_threads": args.blas_threads,
            "note": "shared machine: absolute times are noisy; ratios measured back to back "
                    "in one process are less so"}
    results = {}
    t0 = time.perf_counter()
    for c in ([] if args.no_run else selected):
        print(f"[{time.perf_counter() - t0:7.1f} s] {c.name} ...", file=sys.stderr, flush=True)
        results[c.name] = run_case(c.name, quick=args.quick, timeout_s=c.timeout_s)
        if "error" in results[c.name]:
            last = results[c.name]["error"].strip().splitlines()[-1]
            print(f"    error: {last}", file=sys.stderr, flush=True)
        _write(args.out, {"meta": {**meta, "partial": True}, "cases": results})
    meta["loadavg_end"] = list(os.getloadavg())
    meta["seconds"] = time.perf_counter() - t0
    merged = []
    for path in args.merge:
        prev = json.loads(path.read_text())
        if prev["meta"].get("quick") != args.quick:
            print(f"error: --merge {path}: that run was "
                  f"{'quick' if prev['meta'].get('quick') else 'full'}", file=sys.stderr)
            return 2
        carried = {n: {**r, "from_run": r.get("from_run", prev["meta"]["started"])}
                   for n, r in prev["cases"].items() if n not in results}
        merged.append({"file": str(path), "started": prev["meta"]["started"],
                       "cases": list(carried), "loadavg_start": prev["meta"]["loadavg_start"],
                       "loadavg_end": prev["meta"].get("loadavg_end",
                                                       prev["meta"]["loadavg_start"]),
                       "partial": bool(prev["meta"].get("partial"))})
        results = {**carried, **results}
    if merged:
        meta["merged_from"] = merged
    if merged:
        order = list(registry.CASES)
        results = dict(sorted(results.items(),
                              key=lambda kv: order.index(kv[0]) if kv[0] in order else 999))
    run = {"meta": meta, "cases": results, "targets": evaluate(results)}
    text = format_report(run)
    print(text)
    run["table"] = text
    _write(args.out, run)
    print(f"\nwritten: {args.out}", file=sys.stderr)
    return 1 if any("error" in r for r in results.values()) else 0


if __name__ == "__main__":
    raise SystemExit(main())
