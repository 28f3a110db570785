"""The command line end to end, on the problem files shipped in problems/."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner
from conftest import stored_designs

from synth import __version__
from synth.batch import format_table
from synth.cli import main

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = sorted((ROOT / "problems").glob("*.toml"))
SYNTH = [sys.executable, "-m", "synth.cli"]
needs_problems = pytest.mark.skipif(not PROBLEMS, reason="no problem files shipped yet")




@needs_problems
def test_batch_killed_partway_then_rerun(killed_batch):
    out, rerun = killed_batch["out"], killed_batch["rerun"]
    assert killed_batch["killed"], "the batch finished before it could be killed"
    for stem, d in killed_batch["survivors"].items():
        assert d["problem"]["source"].endswith(f"{stem}.toml")
    assert rerun.returncode in (0, 1), rerun.stderr
    stored = stored_designs(out)
    assert set(stored) == {p.stem for p in PROBLEMS}
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temp files left
    for d in stored.values():
        assert d["synth_version"] == __version__
        assert d["status"] in ("optimal", "optimal_inaccurate", "infeasible", "unbounded",
                               "solver_error")
        assert {"design", "certificate", "objective", "solve_seconds"} <= set(d)
    # the summary table names every problem; the results that survived the kill were reused
    for p in PROBLEMS:
        assert p.stem in rerun.stdout
    assert rerun.stdout.count("(cached)") == len(killed_batch["survivors"])
    # exit status: 0 only if every design is optimal and certified
    all_ok = all(d["status"] == "optimal" and d["certificate"]["passed"] for d in stored.values())
    assert rerun.returncode == (0 if all_ok else 1)


@needs_problems
def test_batch_cache_follows_content(killed_batch, tmp_path):
    src = ROOT / "problems" / "mrc_lowpass.toml"
    f = tmp_path / src.name
    f.write_text(src.read_text())
    out = tmp_path / "o"
    out.mkdir()
    stored = killed_batch["out"] / "mrc_lowpass.json"
    (out / stored.name).write_text(stored.read_text())
    runner = CliRunner()
    base = ["batch", str(f), "--out", str(out), "--quiet", "--no-evaluate"]
    r1 = runner.invoke(main, base)
    assert "(cached)" in r1.output  # same content, version, method and solver
    f.write_text(src.read_text() + "\n# edited: a comment only, same content\n")
    assert "(cached)" in runner.invoke(main, base).output
    assert "(cached)" not in runner.invoke(main, base + ["--method", "closed_form"]).output
    # a stored result without evaluation does not satisfy a request for one
    assert json.loads(stored.read_text())["evaluation"]  # the shared batch evaluated it
    lean = json.loads(stored.read_text())
    assert lean["evaluated"] is True
    lean.update(evaluation={}, evaluated=False)  # what a --no-evaluate run writes
    (out / stored.name).write_text(json.dumps(lean))
    assert "(cached)" in runner.invoke(main, base).output  # base has --no-evaluate
    assert "(cached)" not in runner.invoke(main, base[:-1]).output  # evaluation requested
    # a result stored before the `evaluated` key: an empty evaluation means none was made
    lean.pop("evaluated")
    (out / stored.name).write_text(json.dumps(lean))
    assert "(cached)" not in runner.invoke(main, base[:-1]).output
    f.write_text(src.read_text().replace("beta = 0.9", "beta = 0.8"))
    r4 = runner.invoke(main, base)
    assert "(cached)" not in r4.output
    assert json.loads((out / stored.name).read_text())["design"]["beta"] == 0.8


@needs_problems
def test_design_json_is_exactly_the_design_dict():
    problem = ROOT / "problems" / "mrc_lowpass.toml"
    r = subprocess.run(SYNTH + ["design", str(problem), "--json", "--no-evaluate"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode in (0, 1), r.stderr
    d = json.loads(r.stdout)  # --json prints exactly Design.to_dict() and nothing else
    assert {"task", "method", "solver", "status", "success", "objective", "solve_seconds",
            "design", "certificate", "evaluation", "problem"} <= set(d)
    assert d["problem"]["source"] == str(problem)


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
@pytest.mark.parametrize("stem", [p.stem for p in PROBLEMS])
def test_check_and_export_stored_designs(killed_batch, tmp_path, stem):
    stored = killed_batch["out"] / f"{stem}.json"
    d = json.loads(stored.read_text())
    for c in d["certificate"]["checks"]:
        assert {"name", "value", "bound", "margin", "worst_frequency_hz", "grid_points"} <= set(c)
        assert c["margin"] == pytest.approx(c["bound"] - c["value"])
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


def test_batch_removes_the_temporaries_of_a_killed_batch_only(tmp_path):
    # a batch killed mid-write (SIGKILL) leaves .<name>.b<pid>.<random>.tmp behind; the
    # next batch into the directory removes those whose writer is gone, not a live one's
    out = tmp_path / "o"
    out.mkdir()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    stale = out / f".fractional_rc.json.b{dead}.k3j2x9q1.tmp"
    live = out / f".other.json.b{os.getppid()}.a8d7f6s5.tmp"  # alive, not this batch
    stale.write_text('{"partial"')
    live.write_text('{"partial"')
    r = CliRunner().invoke(main, ["batch", str(ROOT / "problems" / "fractional_rc.toml"),
                                  "--out", str(out), "--quiet", "--no-evaluate"])
    assert r.exit_code in (0, 1), r.output
    assert not stale.exists() and live.exists()
    assert json.loads((out / "fractional_rc.json").read_text())["status"] == "optimal"
