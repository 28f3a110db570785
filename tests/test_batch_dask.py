"""``synth batch --scheduler``: the items on a Dask cluster give the process pool's JSON.

A small batch -- two scans of seed 000's fractional-RC sweep (``problems/fractional_rc.toml``,
one design shared by both) and the toy task of tests/tasks, ``--no-evaluate`` -- runs on the
process pool (``--workers 2``) and on a ``LocalCluster`` of two worker processes reached by its
address.  The JSON files must be byte-identical once the timing values are blanked: these and
only these differ from run to run (wall and solver clocks), see :data:`TIMING`.  Then the
resume semantics (``--scheduler local``: stored results skipped, the missing one redone) and
an unreachable scheduler (exit 2, a clear error).
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from benchmarks.batch import scan_sweep, write_sweep
from synth.cli import main
from synth.tasks import TASK_PATH_VARIABLE

needs_dask = pytest.mark.skipif(
    importlib.util.find_spec("distributed") is None,
    reason="dask.distributed is not installed (the optional extra: pip install 'synth[dask]')")

ROOT = Path(__file__).resolve().parents[1]
TASKS = ROOT / "tests" / "tasks"
SYNTH = [sys.executable, "-m", "synth.cli"]
#: The timing keys of a stored design: ``solve_seconds`` (Design.to_dict: wall time of the
#: design step) and ``solver_seconds`` (vfd's design.solver: the solver's own clock).
TIMING = re.compile(r'("(?:solve_seconds|solver_seconds)": )[-+0-9.eE]+')


def _blank(text: str) -> str:
    return TIMING.sub(r"\1T", text)


@pytest.fixture(scope="module")
def env():
    return {**os.environ, TASK_PATH_VARIABLE: str(TASKS)}


@pytest.fixture(scope="module")
def problems(tmp_path_factory):
    src = tmp_path_factory.mktemp("dask") / "p"
    write_sweep(scan_sweep("fractional_rc.toml", [100.0, 250.0]), src, "scan")
    (src / "toy.toml").write_text((TASKS / "toy_gain" / "problem.toml").read_text())
    return src


def _batch(problems, out, env, *extra, timeout=300):
    return subprocess.run(SYNTH + ["batch", str(problems), "--out", str(out), "--quiet",
                                   "--no-evaluate", "--workers", "2", *extra],
                          capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)


@pytest.fixture(scope="module")
def cluster(env):
    """A LocalCluster of two single-threaded worker processes that see the toy task."""
    from distributed import LocalCluster

    old = os.environ.get(TASK_PATH_VARIABLE)
    os.environ[TASK_PATH_VARIABLE] = str(TASKS)  # the spawned workers inherit it
    try:
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          dashboard_address=None) as c:
            yield c
    finally:
        if old is None:
            os.environ.pop(TASK_PATH_VARIABLE, None)
        else:
            os.environ[TASK_PATH_VARIABLE] = old


@pytest.fixture(scope="module")
def runs(problems, env, cluster, tmp_path_factory):
    base = tmp_path_factory.mktemp("runs")
    pool = _batch(problems, base / "pool", env)
    dask = _batch(problems, base / "dask", env, "--scheduler", cluster.scheduler_address)
    return {"pool": pool, "dask": dask, "base": base}


@needs_dask
def test_dask_and_pool_write_the_same_json(runs, cluster):
    for name in ("pool", "dask"):
        assert runs[name].returncode == 0, runs[name].stderr
        assert "1 with a shared design" in runs[name].stdout
    assert f"Dask scheduler {cluster.scheduler_address}, 2 workers" in runs["dask"].stderr
    pool, dask = runs["base"] / "pool", runs["base"] / "dask"
    names = sorted(p.name for p in pool.iterdir())
    assert names == ["scan_0.json", "scan_1.json", "toy.json"]
    assert sorted(p.name for p in dask.iterdir()) == names  # and no temporary files left
    for name in names:
        a, b = (pool / name).read_text(), (dask / name).read_text()
        assert TIMING.search(a)  # the blanking below does blank something
        assert _blank(a) == _blank(b), name
    shared = json.loads((dask / "scan_1.json").read_text())["shared_design"]
    assert shared["with"] == "scan_0"


@needs_dask
def test_resume_on_local_cluster_redoes_only_what_is_missing(runs, problems, env):
    out = runs["base"] / "dask"
    kept = {n: (out / n).stat().st_mtime_ns for n in ("scan_0.json", "scan_1.json")}
    before = (out / "toy.json").read_text()
    (out / "toy.json").unlink()
    r = _batch(problems, out, env, "--scheduler", "local")
    assert r.returncode == 0, r.stderr
    assert "scan_0 (cached)" in r.stdout and "scan_1 (cached)" in r.stdout
    assert "toy (cached)" not in r.stdout and "2 cached" in r.stdout
    assert "2 workers" in r.stderr  # a LocalCluster of --workers processes
    assert {n: (out / n).stat().st_mtime_ns for n in kept} == kept  # untouched
    assert _blank((out / "toy.json").read_text()) == _blank(before)
    # everything stored: no cluster is started at all
    again = _batch(problems, out, env, "--scheduler", "tcp://127.0.0.1:9")
    assert again.returncode == 0 and "3 cached" in again.stdout, again.stderr


@needs_dask
def test_unreachable_scheduler_is_bad_input(problems, env, tmp_path):
    out = tmp_path / "o"
    r = _batch(problems, out, env, "--scheduler", "tcp://127.0.0.1:9",
               "--scheduler-timeout", "1", timeout=120)
    assert r.returncode == 2
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in r.stderr
    assert list(out.iterdir()) == []


@needs_dask
def test_misspelled_scheduler_names_local(problems, env, tmp_path):
    """``--scheduler lcoal`` (no scheme, not 'local'): exit 2, and the message says what an
    address looks like and that 'local' starts a LocalCluster."""
    r = _batch(problems, tmp_path / "o", env, "--scheduler", "lcoal",
               "--scheduler-timeout", "1", timeout=120)
    assert r.returncode == 2, r.stderr
    assert "expected 'local' or an address such as tcp://host:8786" in r.stderr


def test_scheduler_without_dask_says_how_to_install_it(problems, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "dask", None)  # import dask: ImportError
    monkeypatch.setitem(sys.modules, "distributed", None)
    out = tmp_path / "o"
    r = CliRunner().invoke(main, ["batch", str(problems / "toy.toml"), "--out", str(out),
                                  "--quiet", "--scheduler", "local"])
    assert r.exit_code == 2
    assert "pip install 'synth[dask]'" in r.output
    assert list(out.iterdir()) == []
