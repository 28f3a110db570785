"""The toy sixth task kept in tests/tasks/toy_gain: discovered on SYNTH_TASK_PATH and held to
the task contract (tests/test_contract.py runs the contract cases on it) without any other
file naming it.  Its own numbers: the largest learning gain of plain RC on a first-order
stage (tests/tasks/toy_gain/problem.toml)."""

from __future__ import annotations

from pathlib import Path

import pytest

import synth
from synth.tasks import TASK_PATH_VARIABLE, available_tasks

HERE = Path(__file__).resolve().parent
PROBLEM = HERE / "tasks" / "toy_gain" / "problem.toml"


@pytest.fixture(autouse=True)
def task_path(monkeypatch):
    monkeypatch.setenv(TASK_PATH_VARIABLE, str(HERE / "tasks"))


def test_discovered():
    assert "toy_gain" in available_tasks()


def test_methods_agree_and_certificate_covers_the_design_grid():
    cv = synth.synthesize(PROBLEM)
    cf = synth.synthesize(PROBLEM, method="closed_form")
    assert cv.status == cf.status == "optimal"
    # the SOCP and the closed-form intersection of per-frequency intervals meet to Clarabel's
    # default accuracy
    assert cv.values["kc"] == pytest.approx(cf.values["kc"], abs=1e-6)
    assert cv.objective == pytest.approx(cf.objective, rel=1e-6)
    sg = cv.certificate["small_gain"]
    # the verification grid contains the design grid: its maximum cannot be lower
    assert sg.grid_points == 8 * 256 + 1 and sg.value >= 0.95 - 1e-6
    assert cv.certificate.passed
    # RC with the designed gain tracks the 100 Hz triangle better than the PI loop alone
    assert cv.evaluation["e_rms_pct"] < cv.evaluation["pi_e_rms_pct"]
