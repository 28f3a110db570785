"""The command line end to end, on the problem files shipped in problems/."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from synth import __version__
from synth.cli import format_table, main

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = sorted((ROOT / "problems").glob("*.toml"))
SYNTH = [sys.executable, "-m", "synth.cli"]
needs_problems = pytest.mark.skipif(not PROBLEMS, reason="no problem files shipped yet")


def _stored(out: Path) -> dict[str, dict]:
    return {p.stem: json.loads(p.read_text()) for p in sorted(out.glob("*.json"))}


@needs_problems
def test_batch_killed_partway_then_rerun(tmp_path):
    out = tmp_path / "designs"
    args = SYNTH + ["batch", str(ROOT / "problems"), "--out", str(out), "--quiet",
                    "--no-evaluate"]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None and not list(out.glob("*.json")):
        time.sleep(0.05)
    if proc.poll() is None:
        proc.send_signal(signal.SIGKILL)  # mid-batch: no clean-up handlers run
    proc.wait()
    # whatever was written is complete JSON (atomic temp file + rename)
    for stem, d in _stored(out).items():
        assert d["problem"]["source"].endswith(f"{stem}.toml")
    first = set(_stored(out))
    rerun = subprocess.run(args, capture_output=True, text=True, timeout=900)
    assert rerun.returncode in (0, 1), rerun.stderr
    stored = _stored(out)
    assert set(stored) == {p.stem for p in PROBLEMS}
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temp files left
    for d in stored.values():
        assert d["synth_version"] == __version__
        assert d["status"] in ("optimal", "optimal_inaccurate", "infeasible", "unbounded",
                               "solver_error")
        assert {"design", "certificate", "objective", "solve_seconds"} <= set(d)
    # the summary table names every problem, and the ones that survived the kill were cached
    for p in PROBLEMS:
        assert p.stem in rerun.stdout
    assert rerun.stdout.count("(cached)") == len(first)
    # exit status: 0 only if every design is optimal and certified
    all_ok = all(d["status"] == "optimal" and d["certificate"]["passed"] for d in stored.values())
    assert rerun.returncode == (0 if all_ok else 1)


@needs_problems
def test_batch_redesigns_a_changed_problem(tmp_path):
    src = PROBLEMS[0]
    f = tmp_path / src.name
    f.write_text(src.read_text())
    out = tmp_path / "o"
    runner = CliRunner()
    r1 = runner.invoke(main, ["batch", str(f), "--out", str(out), "--quiet", "--no-evaluate"])
    assert r1.exit_code in (0, 1), r1.output
    r2 = runner.invoke(main, ["batch", str(f), "--out", str(out), "--quiet", "--no-evaluate"])
    assert "(cached)" in r2.output
    f.write_text(src.read_text() + "\n# edited: same content, same digest\n")
    r3 = runner.invoke(main, ["batch", str(f), "--out", str(out), "--quiet", "--no-evaluate"])
    assert "(cached)" in r3.output  # comments do not change the problem
    r4 = runner.invoke(main, ["batch", str(f), "--out", str(out), "--quiet", "--no-evaluate",
                              "--force"])
    assert "(cached)" not in r4.output


def test_batch_bad_input_exits_2_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("task = 'vfd'\nname = ")
    out = tmp_path / "o"
    r = CliRunner().invoke(main, ["batch", str(bad), "--out", str(out), "--quiet"])
    assert r.exit_code == 2
    assert "invalid TOML" in r.output
    assert list(out.iterdir()) == []


def test_batch_missing_path_is_bad_input(tmp_path):
    r = CliRunner().invoke(main, ["batch", str(tmp_path / "nope"), "--out", str(tmp_path)])
    assert r.exit_code == 2 and "no such file or directory" in r.output


def test_design_bad_file_exits_2(tmp_path):
    f = tmp_path / "x.toml"
    f.write_text("name = 'x'")
    r = CliRunner().invoke(main, ["design", str(f), "--json"])
    assert r.exit_code == 2 and "task: missing required key" in r.output


@needs_problems
@pytest.mark.parametrize("problem", PROBLEMS, ids=[p.stem for p in PROBLEMS])
def test_design_json_check_export(tmp_path, problem):
    r = subprocess.run(SYNTH + ["design", str(problem), "--json", "--no-evaluate"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode in (0, 1), r.stderr
    d = json.loads(r.stdout)  # --json prints exactly Design.to_dict() and nothing else
    assert {"task", "method", "solver", "status", "success", "objective", "solve_seconds",
            "design", "certificate", "evaluation", "problem"} <= set(d)
    for c in d["certificate"]["checks"]:
        assert {"name", "value", "bound", "margin", "worst_frequency_hz", "grid_points"} <= set(c)
        assert c["margin"] == pytest.approx(c["bound"] - c["value"])
    stored = tmp_path / "d.json"
    stored.write_text(r.stdout)
    runner = CliRunner()
    chk = runner.invoke(main, ["check", str(stored)])
    assert chk.exit_code == (0 if d["certificate"]["passed"] else 1), chk.output
    for c in d["certificate"]["checks"]:
        assert c["name"] in chk.output
    for fmt in ("json", "csv", "c"):
        target = tmp_path / f"coef.{fmt}"
        ex = runner.invoke(main, ["export", str(stored), "--format", fmt, "--out", str(target)])
        assert ex.exit_code == 0, ex.output
        text = target.read_text()
        assert text.strip()
        if fmt == "c":
            assert "static const double" in text and "fs_hz" in text


def test_check_rejects_a_non_design(tmp_path):
    f = tmp_path / "x.json"
    f.write_text("{\"a\": 1}")
    r = CliRunner().invoke(main, ["check", str(f)])
    assert r.exit_code == 2 and "not a synth design" in r.output
    f.write_text("{truncated")
    r = CliRunner().invoke(main, ["export", str(f)])
    assert r.exit_code == 2 and "cannot read a design JSON" in r.output


def test_summary_table_layout():
    rows = [{"problem": "fractional_rc", "task": "vfd", "status": "optimal", "objective": 1.5,
             "certificate": "passed", "worst_margin": 0.05, "seconds": 0.25, "note": "",
             "ok": True}]
    text = format_table(rows)
    head, sep, body = text.splitlines()
    assert head.split() == ["problem", "task", "status", "objective", "certificate", "worst",
                            "margin", "seconds"]
    assert body.split() == ["fractional_rc", "vfd", "optimal", "1.5", "passed", "0.05", "0.25"]


def test_version_flag():
    r = CliRunner().invoke(main, ["--version"])
    assert r.exit_code == 0 and __version__ in r.output
