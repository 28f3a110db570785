"""Stored designs travel: ``synth check`` of a batch's measured design works from any
directory (the problem file and its data found relative to the JSON), and a data file
changed since the design was stored is bad input naming the file's key."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from click.testing import CliRunner

from synth import synthesize
from synth.cli import main

ROOT = Path(__file__).resolve().parents[1]
NAME = "fractional_rc_measured"


def _tree(tmp_path, monkeypatch):
    """problems/<NAME>.toml and its data copied under tmp/tree; its design stored in
    tmp/tree/designs as a batch run in tmp/tree stores it (source relative to that cwd)."""
    tree = tmp_path / "tree"
    (tree / "problems" / "data").mkdir(parents=True)
    shutil.copy(ROOT / "problems" / f"{NAME}.toml", tree / "problems")
    shutil.copy(ROOT / "problems" / "data" / "seed000_measured.csv",
                tree / "problems" / "data")
    monkeypatch.chdir(tree)
    d = synthesize(f"problems/{NAME}.toml", evaluate=False).to_dict()
    assert d["problem"]["source"] == f"problems/{NAME}.toml"
    assert d["problem"]["data_files"][0][:2] == ["plant.measured.file",
                                                 "data/seed000_measured.csv"]
    (tree / "designs").mkdir()
    stored = tree / "designs" / f"{NAME}.json"
    stored.write_text(json.dumps(d))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    return tree, stored


def test_check_from_another_directory(tmp_path, monkeypatch):
    """From another directory the stored measured design is re-certified (exit 1: its
    measured eq. 21 fails at the 19 kHz mode, as designed), not refused for a missing
    data file (exit 2)."""
    _, stored = _tree(tmp_path, monkeypatch)
    r = CliRunner().invoke(main, ["check", str(stored)])
    assert r.exit_code == 1, r.output
    assert "small_gain_FDFRC_measured" in r.output and "no such data file" not in r.output


def test_a_changed_data_file_is_named(tmp_path, monkeypatch):
    tree, stored = _tree(tmp_path, monkeypatch)
    data = tree / "problems" / "data" / "seed000_measured.csv"
    data.write_text(data.read_text().replace("1.0000000000e+00", "1.0000000001e+00", 1)
                    + "\n")
    r = CliRunner().invoke(main, ["check", str(stored)])
    assert r.exit_code == 2, r.output
    assert "plant.measured.file = 'data/seed000_measured.csv' changed" in r.output
