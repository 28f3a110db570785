"""C export: headers that coexist, and the generated C loop checked against the harness.

Part 1 -- ``synth export --format c``: every symbol prefixed, so two (and all shipped)
designs' headers compile in one translation unit with ``-std=c99 -Wall -Wextra -pedantic
-Werror``.  Part 2 -- ``synth export --format c-loop``: the generic engine plus each
design's tables in a numeric format, compiled and fed the harness's own measured error
``e_m(k)`` (and plant input ``u_t(k)`` where the scheme has the chain ``M``) sample by
sample; its correction must equal the harness's ``u_rc(k)`` over 20 periods within the
export's tolerance (synth.export.fidelity), and the C must equal its emulation bit for bit.

The compile tests need a C compiler (``cc`` or ``gcc``) and are skipped, saying so, without
one.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from synth.cli import main
from synth.export.firmware import evaluation_run, export_loop
from synth.export.host import compile_and_run
from synth.export.tables import render
from synth.tasks import get_task
from synth.tasks.runner import rc_chains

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


# --------------------------------------------------------------------------------------------
# part 2-3: the C loop against the harness, in every numeric format
# --------------------------------------------------------------------------------------------

def rel(a, b) -> float:
    """``max |a - b| / max |b|`` over the record."""
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


STEMS = [p.stem for p in PROBLEMS]
#: The formats every shipped scheme is exported in here (q31 and q15 by emulation in
#: tests/test_export_firmware.py, which also holds the C equal to it bit for bit).
FLOATS = ("float64", "float32")


def export_or_skip(task, d, tmp_path, path):
    """The task's chains, or the CLI's exit 2 for a design without RC loop / evaluation."""
    if not task.provides("rc_chains"):
        with pytest.raises(ValueError, match="has no RC loop to export as C"):
            rc_chains(task, d)
        r = CliRunner().invoke(main, ["export", str(path), "--format", "c-loop", "--out",
                                      str(tmp_path)])
        assert r.exit_code == 2 and "no RC loop" in r.output
        return None
    try:
        return rc_chains(task, d)
    except ValueError as exc:
        # a design without [evaluation] (some measured-stage files) names no scan rate (and,
        # for continuous_rc, no DSP rate): the exporter says which key is missing
        assert not d["problem"]["raw"].get("evaluation"), exc
        r = CliRunner().invoke(main, ["export", str(path), "--format", "c-loop", "--out",
                                      str(tmp_path)])
        assert r.exit_code == 2 and ("scan_hz" in r.output or "evaluation" in r.output)
        return None


@needs_cc
@pytest.mark.parametrize("stem", STEMS)
def test_c_loop_reproduces_the_harness(designs, tmp_path, stem, capsys):
    """Every scheme of every shipped design in float64 and float32: the compiled C equals its
    emulation bit for bit (the same operations in the same order), and either its worst
    deviation from the harness's correction over 20 periods is within the export's tolerance
    (the stored coefficients' effect + 8 sigma of rounding noise + twice the double
    realisation's distance to the harness) with the rounded-coefficient certificate passing:
    every shipped scheme verifies in float32 since the fixed numerators are paired with
    their poles (the rigid-body learning filter's two poles at 0.9885)."""
    path, d = designs[stem]
    task = get_task(d["task"])
    chains = export_or_skip(task, d, tmp_path, path)
    if chains is None:
        return
    lines = []
    for name in chains:
        for numeric in FLOATS:
            x = export_loop(task, d, scheme=name, numeric=numeric)
            f = x.fidelity
            assert f.engine.startswith("the C compiled with")
            assert f.deviation_abs == f.emulation_abs  # bit for bit
            # every shipped scheme verifies in both (docs/export-numerics.md); a refusal
            # would name the stage
            assert x.refused is None, x.refused
            assert f.certificate["passed"] and f.deviation_abs <= f.tolerance_abs
            lines.append(f"{stem:28s} {name:30s} {numeric:8s} dev {f.deviation_rel:.1e} "
                         f"tol {f.tolerance_rel:.1e} rho {f.certificate['rho_design']:.6f}->"
                         f"{f.certificate['rho_rounded']:.6f} "
                         + ("verified" if x.refused is None else "refused"))
    with capsys.disabled():
        print("\n" + "\n".join(lines))


def _fdfrc(designs):
    _, d = designs["fractional_rc"]
    task = get_task(d["task"])
    ch, run = evaluation_run(task, d, "FDFRC", None)
    return task, d, ch, run


@needs_cc
@pytest.mark.parametrize("mutation", ["delay+1", "sign of a1", "tap index", "loop sign"])
def test_a_mutated_generator_fails_the_comparison(designs, mutation):
    """One delay, sign or index changed in the generated C: the deviation from the harness
    exceeds the export's tolerance by orders of magnitude.

    seed 000's FDFRC (F(z,d), the learning filter's pole as a section, a loop stage) in
    float32: the unmutated C deviates by ~7e-6 relative, within its ~4e-5; each mutant by
    more than 1e-3.
    """
    task, d, ch, run = _fdfrc(designs)
    x = export_loop(task, d, scheme="FDFRC", numeric="float32")
    f = x.fidelity
    assert x.refused is None and f.deviation_abs <= f.tolerance_abs
    files = dict(x.files)
    engine, table = files["synth_rc_f32.c"], files[f"{x.prefix}.c"]
    if mutation == "delay+1":  # the internal model's delay line one sample longer
        stage = [ln for ln in table.splitlines() if ln.strip().startswith("{SYNTH_F32_LOOP")][0]
        fld = stage.split(", ")
        fld[1], fld[6] = str(int(fld[1]) + 1), str(int(fld[6]) + 1)  # D and the buffer length
        table = table.replace(stage, ", ".join(fld))
    else:
        old, new = {"sign of a1": ("q[0] = c[1] * x - c[3] * y + q[1];",
                                   "q[0] = c[1] * x + c[3] * y + q[1];"),
                    "tap index": ("idx = h - st->delay;", "idx = h - st->delay - 1;"),
                    "loop sign": ("val = val + gain * x;", "val = val - gain * x;")}[mutation]
        assert engine.count(old) == 1
        engine = engine.replace(old, new)
    out = compile_and_run({**files, "synth_rc_f32.c": engine, f"{x.prefix}.c": table},
                          x.prefix, "float32", run["e"], run["u_t"])
    dev = float(np.max(np.abs(out - run["u_rc"])))
    assert dev > 100 * f.tolerance_abs and rel(out, run["u_rc"]) > 1e-3


@needs_cc
def test_run_time_d_moves_the_farrow_taps(designs, tmp_path):
    """``set_d`` re-evaluates F(z,d): the C exported at d = 0.5 and set to 0.3 equals the
    harness loop built at d = 0.3 (float64, to the export's tolerance at 0.3)."""
    _, d = designs["fractional_rc"]
    task = get_task(d["task"])
    x = export_loop(task, d, scheme="FDFRC", scan_hz=1587.3015873015872)  # N = 31.5
    assert "#define SEED000_FRACTIONAL_RC_FDFRC_D 0.5" in x.files[f"{x.prefix}.h"]
    x3 = export_loop(task, d, scheme="FDFRC", scan_hz=50e3 / 31.3)  # same N~, d = 0.3
    run = x3.run
    out_05 = compile_and_run(x.files, x.prefix, "float64", run["e"], run["u_t"])
    assert rel(out_05, run["u_rc"]) > 1e-3  # still d = 0.5
    files = dict(x.files)
    c = files[f"{x.prefix}.c"]
    load = ("    for (i = 0; i < SEED000_FRACTIONAL_RC_FDFRC_TAPS_LEN; ++i) s->taps[i] = "
            "seed000_fractional_rc_fdfrc_taps0[i];\n")
    assert c.count(load) == 1
    # the driver's init, then set_d(0.3): what a firmware does when the scan rate changes
    files[f"{x.prefix}.c"] = c.replace(load, load + "    (void)seed000_fractional_rc_fdfrc_"
                                       "set_d(s, 0.3);\n")
    out_03 = compile_and_run(files, x.prefix, "float64", run["e"], run["u_t"])
    assert float(np.max(np.abs(out_03 - run["u_rc"]))) <= x3.fidelity.tolerance_abs


def test_c_loop_cli_writes_the_four_files(designs, tmp_path):
    path, _ = designs["mrc_lowpass"]
    out = tmp_path / "fw"
    r = CliRunner().invoke(main, ["export", str(path), "--format", "c-loop", "--out", str(out),
                                  "--scheme", "MRC", "--prefix", "x_axis"])
    assert r.exit_code == 0, r.output
    assert "export report (float64, scheme MRC" in r.output
    assert sorted(p.name for p in out.iterdir()) == ["synth_rc_f64.c", "synth_rc_f64.h",
                                                     "x_axis.c", "x_axis.h"]
    h = (out / "x_axis.h").read_text()
    assert "#define X_AXIS_USES_PLANT_INPUT 1" in h and "#define X_AXIS_HAS_SCHEDULE 1" in h
    assert "#define X_AXIS_INJECT_REFERENCE 0" in h and "#define X_AXIS_N_TILDE 1000" in h
    assert '#define X_AXIS_NUMERIC "float64"' in h and "#define X_AXIS_CERTIFIED 1" in h
    for args, msg in [(["--scheme", "ILC"], "scheme: expected one of 'MRC', 'CRC'"),
                      ([], "--format c-loop writes several files: pass --out DIR")]:
        extra = [] if not args else ["--out", str(out)]
        r = CliRunner().invoke(main, ["export", str(path), "--format", "c-loop", *extra,
                                      *args])
        assert r.exit_code == 2 and msg in r.output, r.output


@needs_cc
def test_readme_to_the_target_path(designs, tmp_path):
    """The README's "To the target" section, run: its export commands (on the session's
    stored design), its verify, and its interrupt routine compiled against their output."""
    import re

    readme = (ROOT / "README.md").read_text()
    sec = readme[readme.index("## To the target"):]
    sec = sec[:sec.index("\n## ", 5)]
    path, _ = designs["mrc_lowpass"]
    cmds = re.findall(r"^synth (export .*|verify .*)$", sec, re.M)
    assert [c.split()[0] for c in cmds] == ["export", "export", "verify"]
    for cmd in cmds:
        args = cmd.split()
        if args[0] == "export":
            args[1] = str(path)
            args[args.index("--out") + 1] = str(tmp_path / args[args.index("--out") + 1])
        else:
            args[1] = str(tmp_path / args[1])
        r = CliRunner().invoke(main, args)
        assert r.exit_code == 0, r.output
    assert "verify x_axis (float32)" in r.output and "passed" in r.output
    fw = tmp_path / "fw"
    assert (fw / "x_axis_vectors.csv").is_file() and (fw / "synth_rc_f32.c").is_file()
    (fw / "isr.c").write_text(re.findall(r"```c\n(.*?)```", sec, re.S)[0])
    compile_c([fw / "isr.c"], tmp_path / "isr.o", "-c")
    # the tables and the loop of one prefix in one translation unit, both used
    (fw / "tables.c").write_text(
        '#include "x_axis_tables.h"\n#include "x_axis.h"\n'
        "int main(void) { x_axis_state s; x_axis_init(&s);\n"
        "  return (int)(x_axis_step(&s, (float)x_axis_q_taps[0]) * 0.0f) + X_AXIS_N_TILDE\n"
        "         - 1000 + X_AXIS_M - 5 + (X_AXIS_FS_HZ == 50000.0 ? 0 : 1); }\n")
    compile_c([fw / "tables.c", fw / "x_axis.c", fw / "synth_rc_f32.c"], tmp_path / "tables")
    assert subprocess.run([str(tmp_path / "tables")]).returncode == 0
