"""Smoke tests of the benchmark suite: the machinery runs on tiny cases and writes
valid JSON.  No wall-clock threshold anywhere: times are only checked for consistency
(ratios are the quotients of the times reported beside them)."""

from __future__ import annotations

import doctest
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import benchmarks.batch
import benchmarks.targets
import benchmarks.timing
import benchmarks.tomlwrite
from benchmarks.batch import perturbed_plants
from benchmarks.cases import BATCH_ITEMS, CASES, select
from benchmarks.simulation import seed001_loop, throughput
from benchmarks.targets import TARGETS, Target, evaluate
from benchmarks.tomlwrite import dumps
from synth import load_problem

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "results.json"
    cmd = [sys.executable, "-m", "benchmarks", "--quick", "--only", "solver_mrc_lowpass",
           "--only", "batch_mrc_lowpass_w1", "--out", str(out)]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc, json.loads(out.read_text())


def test_quick_run_writes_json_and_table(quick_run):
    proc, run = quick_run
    assert set(run["cases"]) == {"solver_mrc_lowpass", "batch_mrc_lowpass_w1"}
    assert run["meta"]["quick"] is True
    assert "Speed and memory targets" in proc.stdout and proc.stdout.strip() in run["table"] + "\n"
    for name, res in run["cases"].items():
        assert "error" not in res, (name, res.get("error"))
        assert res["returncode"] == 0
        # a child interpreter with numpy and synth imported holds far more than 10 MiB
        assert res["peak_rss_kib"] > 10 * 1024, name


def test_quick_solver_case(quick_run):
    res = quick_run[1]["cases"]["solver_mrc_lowpass"]
    assert res["is_dpp"] is True
    for key in ("closed_form", "cold", "warm"):
        t = res[key]
        assert 0 < t["min_s"] <= t["median_s"] <= t["max_s"]
    assert res["ratio_cold"] == pytest.approx(res["cold"]["min_s"] / res["closed_form"]["min_s"])
    assert res["ratio_warm"] == pytest.approx(res["warm"]["min_s"] / res["closed_form"]["min_s"])
    assert 0 < res["solver_only_s"]
    # the LP and its closed form solve the same problem: they must agree on a to 1e-6
    assert res["agreement"]["max_abs_a_difference"] < 1e-6


@pytest.mark.parametrize("hysteresis", [False, True])
def test_quick_simulation_case(hysteresis):
    # in this process (the numba kernel is cached): the machinery, not the speed
    res = throughput(seed001_loop, hysteresis=hysteresis, quick=True)
    assert res["finite"] is True and res["path"] == ("hysteresis" if hysteresis else "LTI")
    assert res["samples_per_s"] == pytest.approx(res["samples"] / res["timing"]["min_s"])
    json.dumps(res, allow_nan=False)


def test_quick_batch_case(quick_run):
    res = quick_run[1]["cases"]["batch_mrc_lowpass_w1"]
    # every perturbed plant is stored, designed to optimal and certified
    assert res["stored"] == res["items"] == res["optimal_and_certified"] == BATCH_ITEMS[1]
    assert res["exit_code"] == 0
    assert res["per_item_s"] == pytest.approx(res["total_s"] / res["items"])


def test_quick_targets_cover_every_target(quick_run):
    rows = quick_run[1]["targets"]
    assert [r["target"] for r in rows] == [t.name for t in TARGETS]
    assert {r["status"] for r in rows} <= {"met", "missed", "not measured"}
    run = quick_run[1]["cases"]
    for r in rows:  # the two cases run are named by no target: each says why it is missing
        assert r["case"] not in run and r["text"] == "not measured (case not run)"


@pytest.mark.parametrize(("op", "value", "status", "factor"), [
    ("<=", 5.0, "met", 0.5), ("<=", 30.0, "missed", 3.0),
    (">=", 20.0, "met", 0.5), (">=", 2.5, "missed", 4.0)])
def test_target_factor(op, value, status, factor):
    row = evaluate({"c": {"v": value}}, [Target("t", "c", "v", op, 10.0, "s")])[0]
    assert row["status"] == status and row["factor"] == pytest.approx(factor)


def test_target_of_failed_case_is_not_measured():
    row = evaluate({"c": {"error": "Traceback\nValueError: boom"}},
                   [Target("t", "c", "v", "<=", 1.0)])[0]
    assert row["status"] == "not measured" and "boom" in row["text"]


@pytest.mark.parametrize("path", sorted((ROOT / "problems").glob("*.toml")),
                         ids=lambda p: p.name)
def test_toml_writer_round_trips_problem_files(path):
    raw = tomllib.loads(path.read_text())
    assert tomllib.loads(dumps(raw)) == raw


@pytest.mark.parametrize("task_file", ["mrc_lowpass.toml", "continuous_rc.toml"])
def test_perturbed_plants_change_only_the_plant(task_file):
    base = tomllib.loads((ROOT / "problems" / task_file).read_text())
    tables = perturbed_plants(task_file, 3, seed=1)
    assert len({json.dumps(t["plant"], sort_keys=True) for t in tables}) == 3
    for t in tables:
        assert {k: v for k, v in t.items() if k not in ("plant", "name")} == \
            {k: v for k, v in base.items() if k not in ("plant", "name")}
        load_problem(tomllib.loads(dumps(t)))  # still a valid problem


def test_perturbed_discrete_poles_move_a_few_percent():
    base = tomllib.loads((ROOT / "problems" / "mrc_lowpass.toml").read_text())["plant"]
    for t in perturbed_plants("mrc_lowpass.toml", 5, seed=2):
        for f0, f1 in zip(base["den_factors"], t["plant"]["den_factors"], strict=True):
            r0 = np.sort(np.abs(np.roots(f0)))
            r1 = np.sort(np.abs(np.roots(f1)))
            assert np.all(np.abs(r1 / r0 - 1) <= 0.02 + 1e-12)  # pole_pct = 2
        assert abs(t["plant"]["gain"] / base["gain"] - 1) <= 0.03 + 1e-12


def test_select():
    assert [c.name for c in select(["solver_mrc_lowpass"])] == ["solver_mrc_lowpass"]
    assert all(c.group == "batch" for c in select(["batch"]))
    assert select([]) == list(CASES.values())
    with pytest.raises(ValueError, match="selects no case"):
        select(["no_such_case"])


@pytest.mark.parametrize("module", [benchmarks.targets, benchmarks.timing,
                                    benchmarks.tomlwrite, benchmarks.batch])
def test_docstring_examples(module):
    failed, _ = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert failed == 0


def _fake_run(path, started, cases, *, quick=False):
    meta = {"started": started, "quick": quick, "cpus": 2, "loadavg_start": [1.0, 1, 1],
            "loadavg_end": [2.0, 2, 2]}
    path.write_text(json.dumps({"meta": meta, "cases": cases}))
    return path


def test_merge_without_running(tmp_path, capsys):
    from benchmarks.__main__ import main

    sim = {"kind": "simulation", "loop": "l", "path": "LTI", "samples": 10,
           "samples_per_s": 6e6, "samples_per_cpu_s": 6e6, "timing": {"min_s": 1e-6},
           "finite": True, "peak_rss_kib": 1024}
    base = {"kind": "baseline", "import_s": 1.0, "peak_rss_kib": 2048}
    a = _fake_run(tmp_path / "a.json", "A", {"sim_seed001_lti": sim})
    b = _fake_run(tmp_path / "b.json", "B", {"baseline_imports": base,
                                            "sim_seed001_lti": {**sim, "samples_per_s": 1.0}})
    out = tmp_path / "m.json"
    assert main(["--no-run", "--merge", str(a), "--merge", str(b), "--out", str(out)]) == 0
    run = json.loads(out.read_text())
    # the first file wins for a case both hold; every carried case names its run
    assert run["cases"]["sim_seed001_lti"]["from_run"] == "A"
    assert run["cases"]["baseline_imports"]["from_run"] == "B"
    row = next(r for r in run["targets"] if r["case"] == "sim_seed001_lti")
    assert row["status"] == "met" and "[run of A]" in row["text"]
    assert "Carried over from the run of A" in capsys.readouterr().out
    q = _fake_run(tmp_path / "q.json", "Q", {}, quick=True)
    assert main(["--no-run", "--merge", str(q), "--out", str(out)]) == 2


def test_every_task_gets_a_solver_case():
    # discovered, not listed: a task without a dedicated case is measured method by method
    from benchmarks.cases import _build
    from synth.tasks import available_tasks

    solver_cases = {c.task for c in _build().values() if c.group == "solver"}
    assert set(available_tasks()) <= solver_cases


def test_methods_case_times_every_method():
    from benchmarks.methods import task_methods

    res = task_methods("mrc_lowpass", quick=True)
    assert res["problem"] == "mrc_lowpass.toml" and set(res["methods"]) == {"cvxpy",
                                                                           "closed_form"}
    cv, cf = res["methods"]["cvxpy"], res["methods"]["closed_form"]
    assert cv["status"] == cf["status"] == "optimal" and cv["min_s"] > 0 and cf["min_s"] > 0
    # seed 001 eq. (21): the LP and its closed form give the same cutoff (README: 1e-6 in a)
    assert cv["objective"] == pytest.approx(cf["objective"], rel=1e-6)
