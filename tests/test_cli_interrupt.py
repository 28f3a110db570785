"""``synth batch`` stopped by SIGTERM / Ctrl-C, and two batches on one output directory.

Source: our batch contract (an interrupted batch leaves no temporary file, exit 130).
Cheap problems (vfd's fractional_rc family, ``--no-evaluate``, about a second each).
Tolerances: none (exit status, file names and JSON validity).
"""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import time

from conftest import ROOT, SYNTH

CHEAP = ("fractional_rc", "fractional_rc_wideband", "mrc_lowpass", "mimo_fir_inverse")


def _inputs(tmp_path, names):
    d = tmp_path / "in"
    d.mkdir(exist_ok=True)
    for n in names:
        src = ROOT / "problems" / f"{n}.toml"
        if src.exists():
            shutil.copy(src, d / src.name)
    return d


def test_sigterm_leaves_no_temporary_file_and_exits_130(tmp_path):
    src = _inputs(tmp_path, CHEAP)
    out = tmp_path / "out"
    proc = subprocess.Popen(SYNTH + ["batch", str(src), "--out", str(out), "--quiet",
                                     "--no-evaluate", "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None and not list(out.glob("*.json")):
        time.sleep(0.02)
    assert proc.poll() is None, "the batch finished before it could be stopped"
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, (stdout, stderr)
    assert "interrupted:" in stderr
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]
    for p in out.glob("*.json"):
        json.loads(p.read_text())               # whatever is there is complete


def test_two_batches_on_one_directory_write_complete_json(tmp_path):
    src = _inputs(tmp_path, CHEAP[:2])
    out = tmp_path / "out"
    args = SYNTH + ["batch", str(src), "--out", str(out), "--quiet", "--no-evaluate",
                    "--force"]
    a = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    b = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ra, rb = a.communicate(timeout=300), b.communicate(timeout=300)
    assert a.returncode == 0 and b.returncode == 0, (ra, rb)
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(f"{n}.json" for n in CHEAP[:2]), names   # no temporary file
    for p in out.glob("*.json"):
        d = json.loads(p.read_text())
        assert d["certificate"]["passed"] and d["problem"]
