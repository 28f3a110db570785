"""``synth batch`` on generated sweeps: total and per-item wall time, ``--workers 1`` and ``2``.

The sweeps are problem files written to a temporary directory, each a copy of a file in
``problems/`` with only the swept keys changed:

* ``perturbed_plants`` -- the plant's gain and poles moved by a few percent (seeded), one
  redesign each (``--no-evaluate``: design + certificate, no simulation);
* ``scan_sweep`` -- only the scan frequency changed (evaluated: the evaluation of each scan
  is the point of the sweep).

The batch runs as ``python -m synth.cli batch DIR --out OUT --workers W --force --quiet`` in a
child process (so its start-up -- the imports a user pays -- is in the total).  The result
counts the stored JSON files and how many are ``optimal`` with a passing certificate.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

from .solver import PROBLEMS
from .tomlwrite import dumps

__all__ = ["perturb_continuous", "perturb_discrete", "perturbed_plants", "run_batch",
           "scan_sweep", "write_sweep"]


def _perturb_factor(coef, rng, radius_pct: float, angle_pct: float):
    """Move the roots of a real polynomial factor: modulus and angle by up to the percents."""
    roots = np.roots(coef)
    out = []
    done = set()
    for k, z in enumerate(roots):
        if k in done:
            continue
        rad = abs(z) * (1 + rng.uniform(-radius_pct, radius_pct) / 100)
        ang = np.angle(z) * (1 + rng.uniform(-angle_pct, angle_pct) / 100)
        if abs(z.imag) > 1e-12:  # a conjugate pair moves together
            j = next(i for i in range(k + 1, len(roots))
                     if i not in done and abs(roots[i] - np.conj(z)) < 1e-9 * max(1, abs(z)))
            done.add(j)
            w = rad * np.exp(1j * ang)
            out += [w, np.conj(w)]
        else:
            out.append(np.sign(z.real) * rad)
        done.add(k)
    return (coef[0] * np.real(np.poly(out))).tolist()


def perturb_discrete(raw: dict, rng, *, gain_pct: float = 3.0, pole_pct: float = 2.0) -> dict:
    """A factored discrete plant (seed 001 eq. 22) with gain and pole factors perturbed.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> raw = {"plant": {"gain": 1.0, "den_factors": [[1.0, -1.0, 0.5]]}}
    >>> p = perturb_discrete(raw, rng)["plant"]
    >>> bool(0.97 <= p["gain"] <= 1.03), bool(abs(p["den_factors"][0][2] - 0.5) < 0.05)
    (True, True)
    """
    out = json.loads(json.dumps(raw))
    pl = out["plant"]
    pl["gain"] = float(pl["gain"]) * (1 + rng.uniform(-gain_pct, gain_pct) / 100)
    pl["den_factors"] = [_perturb_factor(np.asarray(f, dtype=float), rng, pole_pct, pole_pct)
                         for f in pl["den_factors"]]
    return out


def perturb_continuous(raw: dict, rng, *, gain_pct: float = 3.0, pole_pct: float = 3.0) -> dict:
    """A continuous ``b0/(s^2 + a1 s + a0)`` plant (seed 003 eq. 3) perturbed: ``b0`` by up to
    ``gain_pct`` percent, the resonance (``a0``) and its damping (``a1``) by up to ``pole_pct``."""
    out = json.loads(json.dumps(raw))
    pl = out["plant"]
    pl["num"] = [float(c) * (1 + rng.uniform(-gain_pct, gain_pct) / 100) for c in pl["num"]]
    den = [float(c) for c in pl["den"]]
    den[1:] = [c * (1 + rng.uniform(-pole_pct, pole_pct) / 100) for c in den[1:]]
    pl["den"] = den
    return out


def write_sweep(tables, directory: Path, stem: str) -> list[Path]:
    """Write each table as ``directory/<stem>_<k>.toml``; returns the paths."""
    directory.mkdir(parents=True, exist_ok=True)
    width = len(str(max(len(tables) - 1, 1)))
    paths = []
    for k, t in enumerate(tables):
        path = directory / f"{stem}_{k:0{width}d}.toml"
        path.write_text(dumps(t))
        paths.append(path)
    return paths


def perturbed_plants(task_file: str, count: int, *, seed: int = 8, edit=None) -> list[dict]:
    """``count`` copies of ``problems/<task_file>`` with perturbed plants (seeded)."""
    raw = tomllib.loads((PROBLEMS / task_file).read_text())
    if edit is not None:
        edit(raw)
    rng = np.random.default_rng(seed)
    perturb = perturb_discrete if raw["plant"]["kind"] == "discrete" else perturb_continuous
    tables = []
    for k in range(count):
        t = perturb(raw, rng)
        t["name"] = f"{raw['name']}-perturbed-{k}"
        tables.append(t)
    return tables


def scan_sweep(task_file: str, scans_hz, *, one_file: bool = False) -> list[dict]:
    """Copies of ``problems/<task_file>`` that differ only in ``evaluation.scan_hz``: one
    file per scan frequency, or (``one_file``) a single file holding all of them."""
    raw = tomllib.loads((PROBLEMS / task_file).read_text())
    scans = [float(f) for f in scans_hz]
    if one_file:
        t = json.loads(json.dumps(raw))
        t["evaluation"]["scan_hz"] = scans
        return [t]
    tables = []
    for k, f in enumerate(scans):
        t = json.loads(json.dumps(raw))
        t["evaluation"]["scan_hz"] = [f]
        t["name"] = f"{raw['name']}-scan-{k}"
        tables.append(t)
    return tables


def run_batch(tables, *, workers: int, evaluate: bool, stem: str, method: str = "cvxpy",
              blas_threads: int | None = None, timeout_s: float = 3000.0) -> dict:
    """Write ``tables``, run ``synth batch`` on them once; total and per-item seconds.

    ``blas_threads`` is passed as ``--blas-threads`` (None: the command's default, one BLAS
    thread per worker; 0: the environment's setting, i.e. the libraries' own choice unless
    ``python -m benchmarks --blas-threads`` set one).
    """
    with tempfile.TemporaryDirectory(prefix=f"bench-{stem}-") as tmp:
        src, out = Path(tmp) / "problems", Path(tmp) / "designs"
        paths = write_sweep(tables, src, stem)
        cmd = [sys.executable, "-m", "synth.cli", "batch", str(src), "--out", str(out),
               "--workers", str(workers), "--force", "--quiet", "--method", method]
        if not evaluate:
            cmd.append("--no-evaluate")
        if blas_threads is not None:
            cmd += ["--blas-threads", str(blas_threads)]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s,
                              env={**os.environ, "PYTHONWARNINGS": "ignore"})
        total = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        stored = sorted(out.glob("*.json"))
        ok = 0
        seconds = []
        for f in stored:
            d = json.loads(f.read_text())
            ok += d.get("status") == "optimal" and bool(d.get("certificate", {}).get("passed"))
            if d.get("solve_seconds") is not None:
                seconds.append(d["solve_seconds"])
    n = len(paths)
    return {"kind": "batch", "items": n, "workers": workers, "method": method,
            "blas_threads": "1 per worker (default)" if blas_threads is None else
            ("environment" if blas_threads == 0 else f"{blas_threads} per worker"),
            "evaluate": evaluate, "total_s": total, "per_item_s": total / n,
            "stored": len(stored), "optimal_and_certified": int(ok),
            "design_seconds_sum": float(np.sum(seconds)) if seconds else None,
            "cpu_s": (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime),
            "exit_code": proc.returncode,
            "stderr_tail": proc.stderr[-600:] if proc.returncode not in (0, 1) else ""}
