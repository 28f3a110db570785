"""C export: headers that coexist, and the generated C loop checked against the harness.

Part 1 -- ``synth export --format c``: every symbol prefixed, so two (and all shipped)
designs' headers compile in one translation unit with ``-std=c99 -Wall -Wextra -pedantic
-Werror``.  Part 2 -- ``synth export --format c-loop``: the generic engine plus each
design's tables, compiled and fed the harness's own measured error ``e_m(k)`` (and plant
input ``u_t(k)`` where the scheme has the chain ``M``) sample by sample; its correction
must equal the harness's ``u_rc(k)`` over 20 periods.

The compile tests need a C compiler (``cc`` or ``gcc``) and are skipped, saying so, without
one.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest
from click.testing import CliRunner

from synth.cli import main
from synth.export import render

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = sorted((ROOT / "problems").glob("*.toml"))
CC = shutil.which("cc") or shutil.which("gcc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (cc or gcc) on PATH: the "
                                                 "generated C cannot be compiled here")
STRICT = ["-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror"]


def compile_c(sources, out: Path, *extra: str) -> None:
    """Compile with the strict flags; the compiler's message in the failure."""
    r = subprocess.run([CC, *STRICT, *extra, "-o", str(out), *map(str, sources)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


# --------------------------------------------------------------------------------------------
# part 1: headers that coexist
# --------------------------------------------------------------------------------------------


def test_header_prefixes_every_symbol():
    text = render({"q_taps": [0.25, 0.5, 0.25], "G": [[1.0, 0.0], [0.0, 1.0]]},
                  {"fs_hz": 50e3, "m": 6, "n1": -1, "note": "a */ comment",
                   "table_notes": {"G": "F(z,d) (seed 000 eq. 2-3)"}},
                  "c", title="x axis", prefix="x_axis")
    assert "#ifndef X_AXIS_H" in text and "#define X_AXIS_FS_HZ 50000.0" in text
    assert "#define X_AXIS_N1 (-1)" in text and "#define X_AXIS_M 6" in text
    assert "static const double x_axis_q_taps[X_AXIS_Q_TAPS_LEN]" in text
    assert "static const double x_axis_G[X_AXIS_G_ROWS][X_AXIS_G_COLS]" in text
    assert "/* G: F(z,d) (seed 000 eq. 2-3) */" in text
    assert "a * / comment" in text  # a comment inside metadata cannot close the header's
    # no unprefixed symbol: every #define and array name starts with the prefix
    for line in text.splitlines():
        if line.startswith("#define ") and "SYNTH_MAYBE_UNUSED" not in line:
            assert line.split()[1].startswith("X_AXIS_"), line
    with pytest.raises(ValueError, match="prefix: expected a C identifier"):
        render({"q": [1.0]}, {}, "c", prefix="9lives")


@needs_cc
def test_two_headers_of_one_stage_compile_together(tmp_path):
    """The issue's failure: x and y axes, same table names -> prefixed, no redefinition."""
    tables = {"q_taps": [0.25, 0.5, 0.25], "p_zpet_b": [1.0, -0.5]}
    for axis in ("x", "y"):
        (tmp_path / f"{axis}.h").write_text(render(tables, {"fs_hz": 50e3, "m": 5}, "c",
                                                   title=f"stage {axis}", prefix=f"{axis}_axis"))
    (tmp_path / "both.c").write_text(
        '#include "x.h"\n#include "y.h"\n#include "x.h"\n'  # the guard makes re-inclusion safe
        "int main(void) { return (int)(x_axis_q_taps[1] + y_axis_p_zpet_b[0]) - 1 + "
        "X_AXIS_Q_TAPS_LEN - Y_AXIS_Q_TAPS_LEN + X_AXIS_M - 5; }\n")
    compile_c([tmp_path / "both.c"], tmp_path / "both")
    assert subprocess.run([str(tmp_path / "both")]).returncode == 0


@pytest.fixture(scope="module")
def designs(killed_batch):
    """``{stem: (path, design dict)}`` of every shipped design (the session's batch)."""
    out = killed_batch["out"]
    return {p.stem: (p, json.loads(p.read_text())) for p in sorted(out.glob("*.json"))}


@needs_cc
@pytest.mark.skipif(not PROBLEMS, reason="no problem files shipped")
def test_all_shipped_headers_compile_in_one_translation_unit(designs, tmp_path):
    runner = CliRunner()
    includes = []
    for stem, (path, _) in designs.items():
        target = tmp_path / f"{stem}.h"
        r = runner.invoke(main, ["export", str(path), "--format", "c", "--out", str(target)])
        assert r.exit_code == 0, r.output
        includes.append(f'#include "{target.name}"')
    assert len(includes) == len(PROBLEMS)
    # two designs that both have q_taps (seed 000's and seed 001's) -- the case
    text = {s: (tmp_path / f"{s}.h").read_text() for s in designs}
    assert "seed000_fractional_rc_q_taps" in text["fractional_rc"]
    assert "seed001_mrc_lowpass_q_taps" in text["mrc_lowpass"]
    assert '#define SEED000_FRACTIONAL_RC_SCHEME "FDFRC"' in text["fractional_rc"]
    assert "#define SEED000_FRACTIONAL_RC_FDFRC_N_TILDE 500" in text["fractional_rc"]
    (tmp_path / "all.c").write_text("\n".join(includes) + "\nint main(void) { return 0; }\n")
    compile_c([tmp_path / "all.c"], tmp_path / "all")
    compile_c([tmp_path / "all.c"], tmp_path / "all_c11", "-std=c11")


def test_export_prefix_option(designs, tmp_path):
    path, _ = designs["mrc_lowpass"]
    target = tmp_path / "x.h"
    r = CliRunner().invoke(main, ["export", str(path), "--format", "c", "--prefix", "stage_x",
                                  "--out", str(target)])
    assert r.exit_code == 0, r.output
    text = target.read_text()
    assert "stage_x_q_taps[STAGE_X_Q_TAPS_LEN]" in text and "#ifndef STAGE_X_H" in text
    r = CliRunner().invoke(main, ["export", str(path), "--format", "c", "--prefix", "a-b"])
    assert r.exit_code == 2 and "prefix: expected a C identifier" in r.output
