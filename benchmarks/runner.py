"""One child process per case; its peak resident memory from ``os.wait4``.

The child (``python -m benchmarks.child NAME --result FILE``) runs one case and writes
its JSON result to ``FILE``.  ``os.wait4`` returns the child's ``rusage``; on Linux its
``ru_maxrss`` (KiB) is the larger of the child's own peak and that of the largest of its
own waited-for children (``synth batch`` workers), not their sum.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["run_case"]

ROOT = Path(__file__).resolve().parent.parent


def run_case(name: str, *, quick: bool, timeout_s: float) -> dict:
    """Run case ``name`` in a fresh interpreter; returns its result plus ``peak_rss_kib``,
    ``wall_s``, ``cpu_s`` (user + system, the child and its waited-for children) and
    ``returncode`` (``error`` when it failed or timed out)."""
    fd, result_path = tempfile.mkstemp(prefix=f"bench-{name}-", suffix=".json")
    os.close(fd)
    cmd = [sys.executable, "-m", "benchmarks.child", name, "--result", result_path]
    if quick:
        cmd.append("--quick")
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, start_new_session=True)
    timed_out = False
    try:
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid == proc.pid:
                break
            if time.perf_counter() - t0 > timeout_s:
                timed_out = True
                os.killpg(proc.pid, signal.SIGKILL)  # the case's own process group only
                pid, status, usage = os.wait4(proc.pid, 0)
                break
            time.sleep(0.05)
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)  # reaped here, not by Popen
        text = Path(result_path).read_text()
    finally:
        Path(result_path).unlink(missing_ok=True)
    try:
        result = json.loads(text) if text.strip() else {}
    except json.JSONDecodeError as exc:
        result = {"error": f"unreadable result: {exc}"}
    if timed_out:
        result = {"error": f"timed out after {timeout_s:g} s"}
    elif proc.returncode != 0 and "error" not in result:
        result["error"] = f"exit code {proc.returncode}"
    result.update(peak_rss_kib=int(usage.ru_maxrss), wall_s=wall,
                  cpu_s=usage.ru_utime + usage.ru_stime, returncode=proc.returncode)
    return result
