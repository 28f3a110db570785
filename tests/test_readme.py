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
    render_keys,
)
from synth.repro import compare_printed, printed_numbers, record_numbers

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


def _stale(block: str, designs: dict) -> str:
    """How the README's generated ``block`` differs from the code's, number by number, each
    to its printed digits (one unit in the last digit: another machine's rounding may carry a
    value across a rounding boundary, and a README regenerated there differs so; any other
    change is a stale table), with the rows in the same order; "" when it does not."""
    printed = {k: v for k, v in record_numbers(README).items() if k[0] == block}
    code = {k: v for k, v in printed_numbers(designs).items() if k[0] == block}
    out = [f"{d.problem}: {d.quantity}: README {d.a}, code {d.b}"
           for d in compare_printed("README", printed, "code", code)]
    if list(dict.fromkeys(k[:3] for k in printed)) != list(dict.fromkeys(k[:3] for k in code)):
        out.append("its rows (or their order) differ from the code's")
    return "\n".join(out)


def test_paper_vs_synth_table_matches_the_code(killed_batch):
    # the designs of the shipped problem files, computed once for the session (with evaluation)
    from conftest import stored_designs

    designs = stored_designs(killed_batch["out"])
    stale = _stale(TABLE, designs)
    assert not stale, ("README's paper-vs-synth table is stale: run `python -m synth.report "
                       f"--write README.md`\n{stale}")


def test_certificate_table_matches_the_code(killed_batch):
    from conftest import stored_designs

    designs = stored_designs(killed_batch["out"])
    stale = _stale(CERTIFICATES, designs)
    assert not stale, ("README's certificate table is stale: run `python -m synth.report "
                       f"--write README.md`\n{stale}")
    # every proven check: the refined worst at or above the grid maximum, within the bound
    for d in designs.values():
        for c in d["certificate"]["checks"]:
            if c["coverage"] == "continuum" and c["proven"]:
                assert c["grid_value"] <= c["value"] <= c["grid_value"] + \
                    c["bound_between_points"] < c["bound"], c["name"]


def test_problem_key_reference_matches_the_code():
    assert extract_block(README, KEYS) == render_keys(Path(ROOT / "problems")), (
        "README's problem-key reference is stale: run `python -m synth.report --write README.md`")
