"""``synth.batch.run_batch`` from Python: the report agrees with ``synth batch``.

A small set -- two scans of seed 000's fractional-RC sweep (``problems/fractional_rc.toml``,
one design shared by both), ``problems/mrc_lowpass.toml`` and a file that is not valid
TOML -- is run without evaluation through :func:`run_batch` and through the command line
into another directory.  Source of the expected numbers: the command line's own output (its
JSON files, summary table and closing line, exit status), which follows the batch contract
of :mod:`synth.cli` (0 certified, 1 not, 2 bad input, 130 interrupted).
Tolerance: ``REL`` on objectives and margins -- both runs are the same code on the same
problem in one process (same BLAS threads); only the clocks differ, and those are not compared.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from benchmarks.batch import scan_sweep, write_sweep
from synth.batch import (
    BatchInterrupted,
    ItemKind,
    format_table,
    run_batch,
)
from synth.cli import main

ROOT = Path(__file__).resolve().parents[1]
#: Relative tolerance on objectives and worst margins of two runs of one design in one process.
REL = 1e-12
#: The clocks of a summary: the seconds column and the closing line's time and rate.
CLOCKS = re.compile(r"in [0-9.]+ s(, [0-9.e+-]+ problems/s)?")


@pytest.fixture(scope="module")
def problems(tmp_path_factory):
    src = tmp_path_factory.mktemp("api") / "p"
    write_sweep(scan_sweep("fractional_rc.toml", [100.0, 250.0]), src, "scan")
    shutil.copy(ROOT / "problems" / "mrc_lowpass.toml", src / "mrc_lowpass.toml")
    (src / "broken.toml").write_text("task = 'vfd'\nname = ")
    return src


@pytest.fixture(scope="module")
def runs(problems, tmp_path_factory):
    base = tmp_path_factory.mktemp("runs")
    report = run_batch([problems], base / "api", evaluate=False, plots=True)
    cli = CliRunner().invoke(main, ["batch", str(problems), "--out", str(base / "cli"),
                                    "--quiet", "--no-evaluate", "--plots"])
    return {"report": report, "cli": cli, "api": base / "api", "cli_out": base / "cli"}


def test_counts_and_exit_code_are_the_command_lines(runs):
    report, cli = runs["report"], runs["cli"]
    assert report.exit_code == cli.exit_code == 2   # a bad input file
    assert report.counts == {"problems": 4, "finished": 4, "cached": 0, "run": 4, "shared": 1,
                             "not_certified": 1, "bad_input": 1, "error": 0}
    summary = cli.stdout.splitlines()[-1]
    assert CLOCKS.sub("T", report.summary()) == CLOCKS.sub("T", summary)
    assert summary.endswith("1 not optimal and certified, 0 cached, 1 with a shared design, "
                            "1 bad input")


def test_items_in_file_order_with_their_kinds_and_files(runs):
    report, api = runs["report"], runs["api"]
    assert [(i.stem, i.kind) for i in report.items] == [
        ("broken", ItemKind.BAD_INPUT), ("mrc_lowpass", ItemKind.DONE),
        ("scan_0", ItemKind.DONE), ("scan_1", ItemKind.DONE)]
    broken = report.items[0]
    assert broken.row is None and broken.files == () and not broken.ok
    assert "invalid TOML" in broken.message
    assert f"error: {broken.message}" in runs["cli"].stderr
    for item in report.items[1:]:
        assert item.files == (api / f"{item.stem}.png", api / f"{item.stem}.json")
        assert item.ok and item.row["status"] == "optimal"
    written = sorted(p.name for p in api.iterdir())
    assert written == sorted(p.name for p in runs["cli_out"].iterdir())   # no temporaries
    assert written == sorted(p.name for i in report.items for p in i.files)


def test_shared_design_as_the_command_line_stores_it(runs):
    report, api = runs["report"], runs["api"]
    items = {i.stem: i for i in report.items}
    assert items["scan_1"].shared_with == "scan_0" and items["scan_0"].shared_with is None
    assert items["scan_1"].row["note"] == "design of scan_0"
    for out in (api, runs["cli_out"]):
        lead = json.loads((out / "scan_0.json").read_text())
        follower = json.loads((out / "scan_1.json").read_text())
        assert follower["shared_design"]["with"] == "scan_0"
        assert follower["design"] == lead["design"]


def test_numbers_equal_the_command_lines_json(runs):
    for item in runs["report"].items[1:]:
        stored = json.loads((runs["cli_out"] / f"{item.stem}.json").read_text())
        assert item.row["objective"] == pytest.approx(stored["objective"], rel=REL)
        assert item.row["worst_margin"] == pytest.approx(
            stored["certificate"]["worst_margin"], rel=REL)
        mine = json.loads((runs["api"] / f"{item.stem}.json").read_text())
        assert mine["certificate"]["passed"] == stored["certificate"]["passed"]
    table = [CLOCKS.sub("", line).split()[:-1] for line in runs["report"].table().splitlines()]
    cli = [line.split()[:-1] for line in runs["cli"].stdout.splitlines()[:-1]]
    assert table == cli   # every column but the seconds


def test_a_second_run_reuses_what_is_stored(runs, problems):
    again = run_batch([problems], runs["api"], evaluate=False)
    assert [i.kind for i in again.items] == [ItemKind.BAD_INPUT] + [ItemKind.CACHED] * 3
    assert again.counts["cached"] == 3 and again.exit_code == 2
    assert all(i.files == () for i in again.items)
    assert "cached" in format_table(again.rows)


def test_progress_is_told_each_item(problems, tmp_path):
    class Recorder:
        def __init__(self):
            self.events = []

        def start(self, total):
            self.events.append(("start", total))

        def advance(self, item, report):
            self.events.append((item.stem, report.counts["finished"]))

        def message(self, text):
            self.events.append(("message", text))

    rec = Recorder()
    f = problems / "mrc_lowpass.toml"
    report = run_batch([f, problems / "broken.toml"], tmp_path, evaluate=False, progress=rec)
    assert rec.events == [("start", 2), ("mrc_lowpass", 1), ("broken", 2)]
    assert report.exit_code == 2


def test_interrupted_batch_reports_what_was_done(problems, tmp_path):
    class StopAfterFirst:
        def start(self, total):
            pass

        def advance(self, item, report):
            raise KeyboardInterrupt

        def message(self, text):
            pass

    with pytest.raises(BatchInterrupted) as info:
        run_batch([problems], tmp_path, evaluate=False, progress=StopAfterFirst())
    report = info.value.report
    assert report.interrupted and report.exit_code == 130
    assert [i.stem for i in report.items] == ["broken"]   # the first file found
    assert report.summary().startswith("interrupted: 1/4 problems done in ")
    assert list(tmp_path.iterdir()) == []   # bad input writes nothing, no temporary left


def test_an_item_that_raises_is_an_error_not_a_crash(problems, tmp_path, monkeypatch):
    def boom(*args, **kwargs):
        raise RuntimeError("a bug in a task")

    monkeypatch.setattr("synth.batch.executors.design_one", boom)
    report = run_batch([problems / "mrc_lowpass.toml"], tmp_path, evaluate=False)
    (item,) = report.items
    assert item.kind is ItemKind.ERROR and item.row["status"] == "solver_error"
    assert "RuntimeError: a bug in a task" in item.message and report.exit_code == 1
