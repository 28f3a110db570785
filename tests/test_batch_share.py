"""``synth batch`` designs once for files that differ only in what the evaluation reads.

A scan-rate sweep of the ``vfd`` task (seed 000, ``problems/fractional_rc.toml``) as one file
of 1000 scans and as several files of one scan each must give, scan by scan, the e_rms of a
separate fresh design of that scan alone.  Tolerance: 1e-9 relative -- the evaluation is the
same code on the same design; only the BLAS thread count of the process that designed may
differ (rounding of the QR and of Clarabel's iterates, ~1e-15).
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest
from click.testing import CliRunner

from benchmarks.batch import scan_sweep, write_sweep
from benchmarks.cases import scan_rates
from synth import synthesize
from synth.cli import main
from synth.tasks import get_task
from synth.tasks.runner import design_digest

ROOT = Path(__file__).resolve().parents[1]
RATES = scan_rates(1000)
PICK = (0, 137, 500, 818, 999)  # a handful of the 1000 scans: 100 Hz .. 1587.3 Hz
RTOL = 1e-9


def _tables(rates, *, one_file):
    tables = scan_sweep("fractional_rc.toml", rates, one_file=one_file)
    for t in tables:
        t["evaluation"]["simulate"] = False  # the exact steady state of every scan
    return tables


def _rms(row) -> dict:
    return {name: v["e_rms_pct"] for name, v in row["schemes"].items()}


@pytest.fixture(scope="module")
def fresh():
    """e_rms of each picked scan from its own fresh design (no batch, nothing shared)."""
    out = {}
    for i in PICK:
        d = synthesize(_tables([RATES[i]], one_file=True)[0])
        (row,) = d.evaluation["scans"]
        out[i] = _rms(row)
    return out


def test_one_file_of_1000_scans_matches_fresh_designs(tmp_path, fresh):
    src = tmp_path / "p"
    write_sweep(_tables(RATES, one_file=True), src, "sweep")
    r = CliRunner().invoke(main, ["batch", str(src), "--out", str(tmp_path / "o"), "--quiet"])
    assert r.exit_code == 0, r.output
    (f,) = (tmp_path / "o").glob("*.json")
    rows = json.loads(f.read_text())["evaluation"]["scans"]
    assert [row["scan_hz"] for row in rows] == RATES
    for i in PICK:
        for name, e in _rms(rows[i]).items():
            assert e == pytest.approx(fresh[i][name], rel=RTOL), (i, name)


@pytest.mark.parametrize("workers", [1, 2])
def test_many_files_share_one_design_and_match_fresh_designs(tmp_path, fresh, workers):
    src, out = tmp_path / "p", tmp_path / "o"
    paths = write_sweep(_tables([RATES[i] for i in PICK], one_file=False), src, "scan")
    r = CliRunner().invoke(main, ["batch", str(src), "--out", str(out), "--quiet",
                                  "--workers", str(workers)])
    assert r.exit_code == 0, r.output
    assert f"{len(PICK) - 1} with a shared design" in r.output
    lead = json.loads((out / f"{paths[0].stem}.json").read_text())
    assert "shared_design" not in lead
    for path, i in zip(paths, PICK, strict=True):
        d = json.loads((out / f"{path.stem}.json").read_text())
        if path != paths[0]:  # complete, and says whose design it is
            assert d["shared_design"]["with"] == paths[0].stem
            assert d["design"] == lead["design"] and d["certificate"] == lead["certificate"]
            assert d["problem"]["raw"]["evaluation"]["scan_hz"] == [RATES[i]]
        (row,) = d["evaluation"]["scans"]
        for name, e in _rms(row).items():
            assert e == pytest.approx(fresh[i][name], rel=RTOL), (i, name)


def test_design_digest_rule():
    raw = tomllib.loads((ROOT / "problems" / "fractional_rc.toml").read_text())
    vfd = get_task("vfd")

    def key(t, **kw):
        return design_digest(vfd, t, method=kw.get("method", "cvxpy"), solver="CLARABEL")

    other = json.loads(json.dumps(raw))
    other["name"], other["evaluation"]["scan_hz"] = "another", [321.0]
    other["evaluation"]["simulate"] = False
    assert key(raw) == key(other)  # metadata and [evaluation] only
    other["filter"]["K"] = 9
    assert key(raw) != key(other)  # a design key
    assert key(raw) != key(raw, method="closed_form")
    # a task that does not name its evaluation-only keys never shares
    mrc = tomllib.loads((ROOT / "problems" / "mrc_lowpass.toml").read_text())
    assert design_digest(get_task("mrc_lowpass"), mrc, method="cvxpy", solver="CLARABEL") is None
