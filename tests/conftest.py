"""Shared fixtures: the seed plants, written once (seed 000 eq. 26, seed 001 eq. 22)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import matplotlib
import pytest

from synth.lti import DiscreteTF, pi_controller

matplotlib.use("Agg")

FS_HZ = 50e3  # seed 000's N column and seed 001 both mean fs = 50 kHz (design notes, sampling)


def seed000_plant() -> DiscreteTF:
    """Seed 000 eq. (26)."""
    return DiscreteTF.from_factors(
        -1.3906e-4,
        [[1, 2.1708, 2.196], [1, 3.0375, 31.9162], [1, -11.4914]],
        [[1, -0.2944, 0.2061], [1, 0.3720, 0.8702], [1, -0.4428]],
        FS_HZ, delay=1)


def seed001_plant() -> DiscreteTF:
    """Seed 001 eq. (22)."""
    return DiscreteTF.from_factors(
        0.0094, [[1, 0.5351, 2.561], [1, -4.552, 8.908]],
        [[1, -0.8756, 0.2821], [1, 0.208, 0.8655]], FS_HZ, delay=1)


@pytest.fixture
def plant000():
    return seed000_plant()


@pytest.fixture
def plant001():
    return seed001_plant()


@pytest.fixture
def pi_seed():
    """Kp = 0.1, Ki = 6000 (seed 000 Table I; seed 001 Sec. III-C)."""
    return pi_controller(0.1, 6000.0, FS_HZ)


ROOT = Path(__file__).resolve().parents[1]
SYNTH = [sys.executable, "-m", "synth.cli"]


def stored_designs(out: Path) -> dict[str, dict]:
    """``{stem: design dict}`` of the JSON files in a batch output directory."""
    return {p.stem: json.loads(p.read_text()) for p in sorted(out.glob("*.json"))}


@pytest.fixture(scope="session")
def killed_batch(tmp_path_factory):
    """``synth batch problems/`` killed once its first result is on disk, then re-run.

    Session-scoped, with evaluation: the stored designs are reused by the check/export tests
    and the README's paper-vs-synth table, so each shipped problem is designed once.
    """
    out = tmp_path_factory.mktemp("batch") / "designs"
    args = SYNTH + ["batch", str(ROOT / "problems"), "--out", str(out), "--quiet",
                    "--workers", "2"]
    # its own session, so the kill takes the worker processes too (as Ctrl-C would)
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.time() + 600
    while time.time() < deadline and proc.poll() is None and not list(out.glob("*.json")):
        time.sleep(0.05)
    killed = proc.poll() is None
    if killed:
        os.killpg(proc.pid, signal.SIGKILL)  # mid-batch: no clean-up handlers run
    proc.wait()
    time.sleep(0.5)  # let the killed workers' exits settle
    # whatever was written before the kill is complete JSON (temp file + rename)
    survivors = stored_designs(out)
    rerun = subprocess.run(args, capture_output=True, text=True, timeout=900)
    return {"out": out, "killed": killed, "survivors": survivors, "rerun": rerun}


@pytest.fixture(autouse=True)
def _memory_limit_restored(monkeypatch):
    """``--max-memory-gb`` sets ``SYNTH_MAX_MEMORY_GB`` in the process (so that ``synth
    batch``'s workers see it); a test that runs the CLI in-process must not leave its limit
    to the tests after it: the variable is put back as it was."""
    from synth.problem.guards import ENV

    previous = os.environ.get(ENV)
    monkeypatch.setenv(ENV, "0")  # recorded: undone to the value before the test
    if previous is None:
        monkeypatch.delenv(ENV)
    else:
        monkeypatch.setenv(ENV, previous)
