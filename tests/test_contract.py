"""The task contract (synth.tasks.contract), held against every discovered task.

Tasks are discovered in synth.tasks and on SYNTH_TASK_PATH; this suite puts
``tests/tasks`` on that path, so a task kept there (its package and its
``problem.toml``) is checked here without any other file naming it.  Each task is run
on one problem file of its own (the first of ``problems/*.toml`` and
``tests/tasks/*/problem.toml`` naming the task) without evaluation, then re-certified
from its JSON, plotted, and exported.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import json
import math
import os
import tomllib
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pytest

import synth
from synth.result import STATUSES, Certificate
from synth.tasks import TASK_PATH_VARIABLE, available_tasks, get_task
from synth.tasks.contract import Solution, Task
from synth.tasks.runner import export_tables, recertify

ROOT = Path(__file__).resolve().parents[1]
TEST_TASKS = ROOT / "tests" / "tasks"



def _with_test_tasks() -> str:
    """``SYNTH_TASK_PATH`` with the suite's own task directory added."""
    paths = [p for p in os.environ.get(TASK_PATH_VARIABLE, "").split(os.pathsep) if p]
    return os.pathsep.join(paths if str(TEST_TASKS) in paths else [*paths, str(TEST_TASKS)])


@pytest.fixture(autouse=True, scope="module")
def test_tasks_on_path():
    # for this module only: the README's key table documents the shipped tasks alone
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(TASK_PATH_VARIABLE, _with_test_tasks())
        yield


def _problem_files() -> dict[str, Path]:
    files = sorted(ROOT.glob("problems/*.toml")) + sorted(TEST_TASKS.glob("*/problem.toml"))
    found: dict[str, Path] = {}
    for f in files:
        with open(f, "rb") as fh:
            found.setdefault(tomllib.load(fh).get("task"), f)
    return found


PROBLEMS = _problem_files()
with pytest.MonkeyPatch.context() as _mp:  # collection needs the test tasks too
    _mp.setenv(TASK_PATH_VARIABLE, _with_test_tasks())
    TASKS = available_tasks()
    SHIPPED = tuple(t for t in TASKS if type(get_task(t)).__module__.startswith("synth.tasks."))


def test_every_task_has_a_problem_file():
    # the contract is only checked on a task that something exercises
    assert set(TASKS) <= set(PROBLEMS), sorted(set(TASKS) - set(PROBLEMS))
    assert {"vfd", "mrc_lowpass", "fir_inverse", "continuous_rc", "compose"} <= set(TASKS)


@pytest.fixture(scope="module")
def designs():
    cache: dict[str, synth.Design] = {}

    def get(name):
        if name not in cache:
            cache[name] = synth.synthesize(PROBLEMS[name], evaluate=False)
        return cache[name]

    return get


#: The hooks of synth.tasks.contract.Task and the modules of the one task layout.
HOOKS = ("parse_spec", "validate", "sizes", "setup", "design", "certificate", "evaluate",
         "plot", "export_tables", "rc_chains")
LAYOUT = ("spec", "setup", "design", "certify", "evaluate", "plot", "export", "paper")


def _params(fn):
    sig = inspect.signature(fn)
    pos = [p.name for p in sig.parameters.values()
           if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    kw = {p.name for p in sig.parameters.values() if p.kind == p.KEYWORD_ONLY}
    var = any(p.kind == p.VAR_KEYWORD for p in sig.parameters.values())
    return pos, kw, var


@pytest.mark.parametrize("name", TASKS)
def test_conformance(name):
    """Every discovered task is one Task subclass whose hooks keep the base signatures."""
    task = get_task(name)
    cls = type(task)
    assert isinstance(task, Task) and cls is not Task
    assert [c for c in cls.__mro__ if c is Task], "a subclass of contract.Task"
    assert task.NAME == name
    for hook in Task.REQUIRED:
        assert task.provides(hook), hook
    for hook in HOOKS:
        if not task.provides(hook):
            continue
        base_pos, base_kw, base_var = _params(getattr(Task, hook))
        pos, kw, var = _params(getattr(cls, hook))
        # the same positional parameters (self, setup, values, ...), every keyword of the base
        assert pos == base_pos, (hook, pos, base_pos)
        assert base_kw <= kw or var, (hook, base_kw - kw)
        if hook == "setup":  # every option is a keyword setup accepts
            assert var or set(task.OPTIONS) <= kw, (set(task.OPTIONS) - kw)
    assert task.METHODS[0] == "cvxpy" and len(set(task.METHODS)) == len(task.METHODS)
    assert set(task.SOLVER_METHODS) <= set(task.METHODS)
    assert isinstance(task.OPTIONS, Mapping)
    assert all(isinstance(k, str) and isinstance(v, str) and v for k, v in task.OPTIONS.items())
    assert isinstance(task.EVALUATION_KEYS, tuple)
    assert all(isinstance(k, str) and k for k in task.EVALUATION_KEYS)


@pytest.mark.parametrize("name", SHIPPED)
def test_layout(name):
    """A shipped task has the one layout, and ``setup`` holds one class named ``Setup``."""
    package = type(get_task(name)).__module__
    for part in LAYOUT:
        assert importlib.util.find_spec(f"{package}.{part}") is not None, part
    setup_mod = importlib.import_module(f"{package}.setup")
    classes = [v for v in vars(setup_mod).values() if inspect.isclass(v)
               and v.__module__ == setup_mod.__name__]
    assert [c.__name__ for c in classes] == ["Setup"]


@pytest.mark.parametrize("name", TASKS)
def test_bad_calls(name):
    with pytest.raises(ValueError, match="method: expected one of"):
        synth.synthesize(PROBLEMS[name], method="no_such_method")
    with pytest.raises(TypeError, match="unexpected option"):
        synth.synthesize(PROBLEMS[name], no_such_option=1)


@pytest.mark.parametrize("name", TASKS)
def test_design_result(name, designs):
    d = designs(name)
    assert d.task == name and d.method == "cvxpy" and d.solver == "CLARABEL"
    assert d.status in STATUSES and d.success, (d.status, d.message)
    assert d.evaluation == {}  # evaluate=False
    assert d.certificate.checks, "a certificate has at least one check"
    for c in d.certificate.checks:
        assert c.name and c.description
        assert isinstance(c.grid_points, int) and c.grid_points >= 0
        assert math.isfinite(c.bound)
        assert c.worst_frequency_hz is None or math.isfinite(c.worst_frequency_hz)
    names = [c.name for c in d.certificate.checks]
    assert len(names) == len(set(names)), "check names are unique"
    assert d.certificate.passed, [c.name for c in d.certificate.checks if not c.passed]


@pytest.mark.parametrize("name", TASKS)
def test_json_round_trip_and_recertify(name, designs):
    d = designs(name)
    out = d.to_dict()
    back = json.loads(json.dumps(out, allow_nan=False))
    assert back == out
    assert Certificate.from_dict(back["certificate"]).to_dict() == back["certificate"]
    # synth check: the stored values, as JSON, give the same certificate
    problem = synth.load_problem(back["problem"]["raw"], source=back["problem"]["source"])
    cert = recertify(get_task(name), problem, back["design"])
    assert [c.name for c in cert.checks] == [c.name for c in d.certificate.checks]
    for new, old in zip(cert.checks, d.certificate.checks, strict=True):
        # JSON keeps 17 significant digits: the re-evaluation repeats the arithmetic
        assert new.value == pytest.approx(old.value, rel=1e-9, abs=1e-12), new.name
        assert new.bound == old.bound and new.grid_points == old.grid_points


@pytest.mark.parametrize("name", TASKS)
def test_plot_and_export(name, designs):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = designs(name)
    fig = d.plot()
    try:
        assert fig.axes, "the figure has axes"
        fig.canvas.draw()
    finally:
        plt.close(fig)
    tables, meta = export_tables(get_task(name), json.loads(json.dumps(d.to_dict())))
    assert tables and isinstance(meta, dict)
    for key, arr in tables.items():
        a = np.asarray(arr)
        assert a.ndim in (1, 2) and a.size and np.all(np.isfinite(a)), key


def test_solution_rejects_unknown_status():
    with pytest.raises(ValueError, match="status: expected one of"):
        Solution(values={}, status="almost")


def test_task_path_errors(tmp_path, monkeypatch):
    monkeypatch.setenv(TASK_PATH_VARIABLE, str(tmp_path / "missing"))
    with pytest.raises(ValueError, match="expected directories"):
        available_tasks()
    (tmp_path / "vfd").mkdir()
    (tmp_path / "vfd" / "__init__.py").write_text("")
    monkeypatch.setenv(TASK_PATH_VARIABLE, str(tmp_path))
    with pytest.raises(ValueError, match="task 'vfd' .* already defined in synth.tasks"):
        available_tasks()


class _NoLayout(Task):
    """A task class outside any task package: no layout module to find."""

    NAME = "no_layout"


def test_hooks_come_from_the_layout_or_say_where_they_belong():
    """A shipped task's hooks are its layout modules' functions (vfd's class defines none);
    a task without them provides no hook, and a required one names the module it needs."""
    from synth.tasks.vfd import certify as vfd_certify

    vfd = get_task("vfd")
    assert "certificate" not in type(vfd).__dict__ and vfd.provides("certificate")
    assert type(vfd)._layout("certificate") is vfd_certify.certificate
    assert not get_task("fir_inverse").provides("rc_chains")
    task = _NoLayout()
    assert not any(task.provides(h) for h in Task.LAYOUT)
    with pytest.raises(NotImplementedError, match=r"no setup hook: define .*\.setup\.setup"):
        task.setup(None)
    assert task.evaluate(None, {}) == ({}, {}) and task.sizes(None) == ()
    with pytest.raises(ValueError, match="has no RC loop to export"):
        task.rc_chains(None, {})
