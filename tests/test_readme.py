"""The README runs and cannot disagree with the code (cvxpylayers' test_readme_examples)."""

from __future__ import annotations

import contextlib
import io
import os
import re
from pathlib import Path

import pytest
from conftest import ROOT

from synth.report import (
    CERTIFICATES,
    KEYS,
    TABLE,
    extract_block,
    render_certificates,
    render_keys,
    render_table,
)

README = (ROOT / "README.md").read_text()
BLOCKS = re.findall(r"```python\n(.*?)```", README, re.S)


@pytest.mark.parametrize("code", BLOCKS, ids=[f"block{i}" for i in range(len(BLOCKS))])
def test_readme_python_blocks_run(code):
    cwd = os.getcwd()
    os.chdir(ROOT)  # the examples use paths relative to the repository root
    try:
        with contextlib.redirect_stdout(io.StringIO()) as out:
            exec(compile(code, "README.md", "exec"), {"__name__": "__readme__"})
    finally:
        os.chdir(cwd)
    assert out.getvalue().strip()  # every example prints what it shows


def test_readme_has_python_examples():
    assert len(BLOCKS) >= 2


def test_paper_vs_synth_table_matches_the_code(killed_batch):
    # the designs of the shipped problem files, computed once for the session (with evaluation)
    from conftest import stored_designs

    designs = stored_designs(killed_batch["out"])
    assert extract_block(README, TABLE) == render_table(designs), (
        "README's paper-vs-synth table is stale: run `python -m synth.report --write README.md`")


def test_certificate_table_matches_the_code(killed_batch):
    from conftest import stored_designs

    designs = stored_designs(killed_batch["out"])
    table = render_certificates(designs)
    assert extract_block(README, CERTIFICATES) == table, (
        "README's certificate table is stale: run `python -m synth.report --write README.md`")
    # every proven check: the refined worst at or above the grid maximum, within the bound
    for d in designs.values():
        for c in d["certificate"]["checks"]:
            if c["coverage"] == "continuum" and c["proven"]:
                assert c["grid_value"] <= c["value"] <= c["grid_value"] + \
                    c["bound_between_points"] < c["bound"], c["name"]


def test_problem_key_reference_matches_the_code():
    assert extract_block(README, KEYS) == render_keys(Path(ROOT / "problems")), (
        "README's problem-key reference is stale: run `python -m synth.report --write README.md`")
