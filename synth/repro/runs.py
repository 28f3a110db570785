"""Redesigning problem files with ``synth batch --force`` in a subprocess per environment."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

from .environments import Env

_ERROR = re.compile(r"^error: ([^:\s]+): (.*)$", re.M)


def run_env(env: Env, problems: list[Path], out: Path, *, evaluate: bool = True,
            workers: int | None = None, timeout: float = 7200.0) -> dict[str, dict]:
    """Redesign ``problems`` with ``synth batch --force`` under ``env``: ``{stem: design}``.

    A problem the batch could not design (a solver error: no JSON) is
    ``{"status": "solver_error", "message": ...}``; one it did not report, ``"missing"``.

    Raises
    ------
    RuntimeError
        The batch exits neither 0 nor 1 (bad input, a crash).
    """
    if out.exists():
        shutil.rmtree(out)
    workers = workers or max(1, min(len(problems), (os.cpu_count() or 1) // env.threads))
    cmd = [sys.executable, "-m", "synth.cli", "batch", *map(str, problems), "--out", str(out),
           "--force", "--quiet", "--workers", str(workers), "--blas-threads", str(env.threads)]
    if not evaluate:
        cmd.append("--no-evaluate")
    r = subprocess.run(cmd, env=env.child_environment(), capture_output=True, text=True,
                       timeout=timeout)
    if r.returncode not in (0, 1):
        raise RuntimeError(f"synth batch under {env.name} exited {r.returncode}:\n"
                           f"{r.stderr.strip()}")
    errors = dict(_ERROR.findall(r.stderr))
    found = {}
    for p in problems:
        f = out / f"{p.stem}.json"
        if f.exists():
            found[p.stem] = json.loads(f.read_text())
        elif p.stem in errors:
            found[p.stem] = {"status": "solver_error", "message": errors[p.stem]}
        else:
            found[p.stem] = {"status": "missing", "message": r.stderr.strip()[-500:]}
    return found

