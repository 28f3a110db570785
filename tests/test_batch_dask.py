"""``synth batch --scheduler``: the items on a Dask cluster give the process pool's JSON.

A small batch -- two scans of seed 000's fractional-RC sweep (``problems/fractional_rc.toml``,
one design shared by both) and the toy task of tests/tasks, ``--no-evaluate`` -- runs on the
process pool (``--workers 2``) and on a ``LocalCluster`` of two worker processes reached by its
address.  The JSON files must be byte-identical once the timing values are blanked: these and
only these differ from run to run (wall and solver clocks), see :data:`TIMING`.  Then the
resume semantics (``--scheduler local``: stored results skipped, the missing one redone) and
an unreachable scheduler (exit 2, a clear error).

Threads: a worker of several threads once raced a lazy import (``partially initialized module
'scipy.signal' has no attribute 'dlti'`` on two shipped problems).  Held here: the half-imported
module is waited for (a deterministic reproduction), a worker is prepared before its first item
(synth.batch.warm), and every shipped problem on ``--threads-per-worker 2`` gives the pool's
JSON (the session's ``killed_batch``; numbers to rtol 1e-12, clocks skipped).  The same
comparison repeated 5 times is too slow for the default run (~2 min a repeat on 2 cores)::

    make dask-repeats          # SYNTH_DASK_REPEATS=5 pytest tests/test_batch_dask.py -k repeated
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from click.testing import CliRunner

from benchmarks.batch import scan_sweep, write_sweep
from synth.cli import main
from synth.repro.deviation import CLOCKS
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


# --------------------------------------------------------------------------------------------
# threads: no races
# --------------------------------------------------------------------------------------------

#: A fresh interpreter: one thread imports scipy.signal and is held inside it (a meta-path
#: finder blocks its first submodule), so ``sys.modules`` holds the half-initialised module;
#: another thread converts a transfer function meanwhile, and the import is released 0.5 s
#: later.  Before the fix the conversion failed at once with the AttributeError of the issue.
HALF_IMPORTED = textwrap.dedent("""
    import sys, threading
    gate, entered = threading.Event(), threading.Event()
    class Hold:
        def find_spec(self, name, path=None, target=None):
            if name.startswith("scipy.signal.") and threading.current_thread().name == "imp":
                entered.set()
                gate.wait(30)
            return None
    sys.meta_path.insert(0, Hold())
    from synth.harness.statespace import as_state_space
    imp = threading.Thread(target=lambda: __import__("scipy.signal"), name="imp")
    imp.start()
    assert entered.wait(30) and "scipy.signal" in sys.modules
    result = {}
    def convert():
        try:
            result["shape"] = as_state_space(([1.0], [1.0, -0.5])).shape
        except Exception as exc:
            result["error"] = repr(exc)
    conv = threading.Thread(target=convert)
    conv.start()
    conv.join(0.5)
    gate.set()
    imp.join()
    conv.join()
    print(result)
""")


def test_half_imported_scipy_signal_is_waited_for():
    r = subprocess.run([sys.executable, "-c", HALF_IMPORTED], capture_output=True, text=True,
                       timeout=120, cwd=ROOT, check=True)
    assert r.stdout.strip() == "{'shape': (1, 1, 1)}", r.stdout + r.stderr   # 1/(z - 0.5)


#: One shipped problem per task, cheapest first (each < 3 s designed and evaluated).
ONE_PER_TASK = ("fractional_rc", "mrc_lowpass", "continuous_rc_measured", "compose_measured",
                "mimo_fir_inverse_measured")
WARM_THEN_DESIGN = textwrap.dedent("""
    import sys
    from synth.batch.item import design_one
    from synth.batch.warm import warm_imports, warm_kernels
    from synth.harness.simulate import _kernel
    warm_imports()
    warm_kernels()
    before = set(sys.modules)
    kinds = [design_one(f"problems/{stem}.toml", "cvxpy", "CLARABEL", False).kind.value
             for stem in sys.argv[1:]]
    print(kinds, sorted(set(sys.modules) - before), len(_kernel.signatures))
""")


def test_warm_imports_leave_nothing_to_import_or_compile_for_an_item():
    """After synth.batch.warm, designing and evaluating one problem of each task imports no
    module and adds no signature to the simulation kernel (so no thread of a worker does)."""
    r = subprocess.run([sys.executable, "-c", WARM_THEN_DESIGN, *ONE_PER_TASK],
                       capture_output=True, text=True, timeout=300, cwd=ROOT, check=True)
    assert r.stdout.strip() == f"{['done'] * len(ONE_PER_TASK)} [] 1", r.stdout + r.stderr


#: A LocalCluster of one worker of two threads, as ``synth batch --scheduler local
#: --threads-per-worker 2`` starts it (in its own interpreter: a cluster already running holds
#: the scheduler's default HTTP port, and dask's fallback warns), asked what its worker holds.
PREPARED = textwrap.dedent("""
    from synth.batch.executors import Dask

    def state():
        import os, sys
        from synth.harness.simulate import _kernel
        from synth.solve.cache import ENV
        loaded = ("scipy.signal", "control", "cvxpy", "matplotlib.pyplot",
                  "synth.tasks.vfd.design", "synth.tasks.compose.evaluate",
                  "synth.certify.continuum_fd")
        return ([m for m in loaded if m not in sys.modules], len(_kernel.signatures),
                os.environ.get(ENV))

    if __name__ == "__main__":
        lines = []
        with Dask("local", 1, 1, 30.0, lines.append, threads_per_worker=2) as ex:
            print(lines[0].split(", ", 1)[1], list(ex.client.run(state).values()))
""")


@needs_dask
def test_local_workers_of_two_threads_are_prepared_before_their_first_item(tmp_path):
    script = tmp_path / "prepared.py"
    script.write_text(PREPARED)
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                       timeout=300, cwd=ROOT, check=True)
    # nothing missing, the kernel compiled, problem re-use left on (a cache per thread)
    assert r.stdout.strip() == "1 workers, 2 threads [([], 1, None)]", r.stdout + r.stderr


@needs_dask
def test_threads_per_worker_of_a_remote_cluster_is_bad_input(tmp_path):
    out = tmp_path / "o"
    r = CliRunner().invoke(main, ["batch", str(ROOT / "problems" / "mrc_lowpass.toml"),
                                  "--out", str(out), "--quiet", "--scheduler",
                                  "tcp://127.0.0.1:9", "--threads-per-worker", "2"])
    assert r.exit_code == 2, r.output
    assert "--threads-per-worker 2 applies to --scheduler local only" in r.output
    assert list(out.iterdir()) == []


def _differences(a, b, path: str = "", rtol: float = 1e-12) -> list[str]:
    """Where two design JSONs differ: numbers beyond ``rtol`` (1e-12: the same code on the same
    data, only the threads differ), anything else not equal; the clocks
    (synth.repro.deviation.CLOCKS) skipped."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{path}/{k}: on one side only" for k in sorted(a.keys() ^ b.keys())]
        for k in sorted((a.keys() & b.keys()) - CLOCKS):
            out += _differences(a[k], b[k], f"{path}/{k}", rtol)
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: length {len(a)} vs {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True))
                for d in _differences(x, y, f"{path}[{i}]", rtol)]
    if isinstance(a, int | float) and isinstance(b, int | float) \
            and not isinstance(a, bool) and not isinstance(b, bool):
        if math.isnan(a) and math.isnan(b):
            return []
        return [] if math.isclose(a, b, rel_tol=rtol, abs_tol=0.0) else [f"{path}: {a!r} vs {b!r}"]
    return [] if a == b else [f"{path}: {str(a)[:60]!r} vs {str(b)[:60]!r}"]


def _threaded_batch(out: Path) -> subprocess.CompletedProcess:
    """Every shipped problem, evaluated, on a LocalCluster of 2 workers of 2 threads each (the
    options of ``killed_batch`` otherwise)."""
    return subprocess.run(SYNTH + ["batch", str(ROOT / "problems"), "--out", str(out), "--quiet",
                                   "--workers", "2", "--scheduler", "local",
                                   "--threads-per-worker", "2"],
                          capture_output=True, text=True, timeout=1200, cwd=ROOT)


def _same_as_pool(killed_batch, out: Path, r: subprocess.CompletedProcess) -> dict:
    """The threaded batch's JSON is the pool's to rtol 1e-12, every item: an item's result
    depends neither on the items run before it in its process or thread (each starts its
    re-used compiled problems with fresh solvers, synth.solve.cache.begin_item) nor on the
    threads beside it (a cache per thread).  Returns the threaded JSON."""
    assert r.returncode == killed_batch["rerun"].returncode, r.stderr
    assert "2 workers, 4 threads" in r.stderr
    pool = killed_batch["out"]
    names = sorted(p.name for p in pool.glob("*.json"))
    assert len(names) == len(list((ROOT / "problems").glob("*.toml")))
    assert sorted(p.name for p in out.iterdir()) == names   # and no temporary file left
    threaded = {n: json.loads((out / n).read_text()) for n in names}
    assert not any(d["status"] == "error" for d in threaded.values())
    for n in names:
        assert not _differences(json.loads((pool / n).read_text()), threaded[n]), n
    return threaded


@needs_dask
def test_shipped_problems_on_two_threads_per_worker_match_the_pool(killed_batch, tmp_path):
    out = tmp_path / "threads"
    _same_as_pool(killed_batch, out, _threaded_batch(out))


REPEATS = int(os.environ.get("SYNTH_DASK_REPEATS", "0") or 0)


@needs_dask
@pytest.mark.skipif(not REPEATS, reason="SYNTH_DASK_REPEATS=5 (make dask-repeats): ~2 min each")
def test_shipped_problems_on_two_threads_per_worker_repeated(killed_batch, tmp_path):
    """``make dask-repeats``: the comparison above ``SYNTH_DASK_REPEATS`` times, each on a
    fresh cluster (a race shows in some runs only), and every run the first's to rtol 1e-12
    (no item depends on the order the items reach the threads)."""
    first = None
    for repeat in range(REPEATS):
        out = tmp_path / f"threads_{repeat}"
        threaded = _same_as_pool(killed_batch, out, _threaded_batch(out))
        first = threaded if first is None else first
        assert not _differences(first, threaded), repeat
