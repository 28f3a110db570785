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

import ctypes
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from synth.cli import main
from synth.export.loop import export_files, render_loop
from synth.export.rc_chain import c_identifier
from synth.export.tables import render
from synth.harness import simulate
from synth.harness.signals import triangle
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
# part 2-3: the C loop against the harness
# --------------------------------------------------------------------------------------------

#: Test driver: feeds e_m(k) and u_t(k) sample by sample; a timing loop for the report.
DRIVER = r"""
#include <time.h>
#include "%(p)s.h"
static %(p)s_state s;
long run(const double *e, const double *u, double *out, long n)
{
    long k;
    %(p)s_init(&s);
    for (k = 0; k < n; ++k) {
        out[k] = (double)%(p)s_step(&s, (synth_real)e[k]);
        %(p)s_plant_input(&s, (synth_real)u[k]);
    }
    return n;
}
double ns_per_step(const double *e, long n, long reps)
{
    volatile synth_real sink = 0;
    long k, j;
    clock_t t0;
    %(p)s_init(&s);
    t0 = clock();
    for (j = 0; j < reps; ++j)
        for (k = 0; k < n; ++k) sink += %(p)s_step(&s, (synth_real)(e[k] * 1e-6));
    (void)sink;
    return 1e9 * (double)(clock() - t0) / CLOCKS_PER_SEC / ((double)n * (double)reps);
}
"""
_P = ctypes.POINTER(ctypes.c_double)


def build_loop(files: dict, where: Path, prefix: str, *flags: str):
    """Write the exported files and the driver, compile them into a shared library."""
    where.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (where / name).write_text(text)
    (where / "driver.c").write_text(DRIVER % {"p": prefix})
    so = where / "loop.so"
    compile_c([where / "synth_rc.c", where / f"{prefix}.c", where / "driver.c"], so,
              "-O2", "-shared", "-fPIC", *flags)
    lib = ctypes.CDLL(str(so))
    lib.run.restype = ctypes.c_long
    lib.run.argtypes = [_P, _P, _P, ctypes.c_long]
    lib.ns_per_step.restype = ctypes.c_double
    lib.ns_per_step.argtypes = [_P, ctypes.c_long, ctypes.c_long]
    return lib


def run_c(lib, e, u) -> np.ndarray:
    e, u = np.ascontiguousarray(e, float), np.ascontiguousarray(u, float)
    out = np.zeros_like(e)
    lib.run(e.ctypes.data_as(_P), u.ctypes.data_as(_P), out.ctypes.data_as(_P), e.size)
    return out


def simulate_strict(loop, r, noise):
    """The harness's kernel run as plain Python: its own source, IEEE order, no fastmath."""
    mod = sys.modules["synth.harness.simulate"]
    kernel = mod._kernel
    mod._kernel = kernel.py_func
    try:
        return simulate(loop, r, noise=noise)
    finally:
        mod._kernel = kernel


def twenty_periods(task, d, name):
    """The scheme's chain with its schedules over 20 periods, the reference and the noise."""
    ch = rc_chains(task, d)[name]
    fs = ch.loop.fs_hz
    r = triangle(1.0, ch.scan_hz, fs, 20)
    ch = rc_chains(task, d, n=r.size)[name]
    # measurement noise excites every frequency of the RC path, not only the harmonics
    noise = 1e-3 * np.random.default_rng(16).standard_normal(r.size)
    return ch, r, noise


def rel(a, b) -> float:
    """``max |a - b| / max |b|`` over the record."""
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


STEMS = [p.stem for p in PROBLEMS]


@needs_cc
@pytest.mark.parametrize("stem", STEMS)
def test_c_loop_reproduces_the_harness(designs, tmp_path, stem, capsys):
    """Every scheme of every shipped design: C double == harness over 20 periods.

    Against the harness kernel in IEEE order (its own source run without numba's
    fastmath) the C performs the same operations in the same order: 1e-9 relative is the
    acceptance, the measured agreement is ~1e-15.  Against the numba build the bound is
    1e-9 too, unless the harness disagrees with itself by more (its fastmath reassociation
    against its IEEE-order source, on direct-form Butterworth stages): then 10x that spread,
    since no implementation can agree with the harness better than the harness with itself.
    The float build's deviation is reported, not asserted.
    """
    path, d = designs[stem]
    task = get_task(d["task"])
    if not task.provides("rc_chains"):
        with pytest.raises(ValueError, match="has no RC loop to export as C"):
            export_files(task, d)
        r = CliRunner().invoke(main, ["export", str(path), "--format", "c-loop", "--out",
                                      str(tmp_path)])
        assert r.exit_code == 2 and "no RC loop" in r.output
        return
    try:
        chains = rc_chains(task, d)
    except ValueError as exc:
        # a design without [evaluation] (some measured-stage files) names no scan rate (and,
        # for continuous_rc, no DSP rate): the exporter says which key is missing
        assert not d["problem"]["raw"].get("evaluation"), exc
        r = CliRunner().invoke(main, ["export", str(path), "--format", "c-loop", "--out",
                                      str(tmp_path)])
        assert r.exit_code == 2 and ("scan_hz" in r.output or "evaluation" in r.output)
        return
    lines = []
    for name in chains:
        ch, r, noise = twenty_periods(task, d, name)
        res = simulate(ch.loop, r, noise=noise)
        strict = simulate_strict(ch.loop, r, noise)
        prefix = c_identifier(f"{d['problem']['name']}_{name}")
        files = render_loop(ch, prefix, title=d["problem"]["name"], fs_hz=ch.loop.fs_hz)
        lib = build_loop(files, tmp_path / prefix, prefix)
        rel_fast = rel(run_c(lib, res.e_measured, res.u), res.u_rc)
        rel_strict = rel(run_c(lib, strict.e_measured, strict.u), strict.u_rc)
        spread = rel(res.u_rc, strict.u_rc)
        libf = build_loop(files, tmp_path / f"{prefix}_float", prefix, "-DSYNTH_FLOAT")
        rel_float = rel(run_c(libf, res.e_measured, res.u), res.u_rc)
        e = np.ascontiguousarray(res.e_measured)
        reps = max(1, 200_000 // e.size)
        ns = min(lib.ns_per_step(e.ctypes.data_as(_P), e.size, reps) for _ in range(3))
        ns_f = min(libf.ns_per_step(e.ctypes.data_as(_P), e.size, reps) for _ in range(3))
        lines.append(f"{stem:32s} {name:30s} {r.size:6d} samples  C vs harness "
                     f"{rel_fast:.1e} (IEEE-order harness {rel_strict:.1e}, harness spread "
                     f"{spread:.1e})  float {rel_float:.1e}  {ns:.0f} ns/step double, "
                     f"{ns_f:.0f} float")
        assert rel_strict <= 1e-9, (name, rel_strict)
        assert rel_fast <= max(1e-9, 10 * spread), (name, rel_fast, spread)
    with capsys.disabled():
        print("\n" + "\n".join(lines))


@needs_cc
@pytest.mark.parametrize("mutation", ["delay+1", "sign of a", "tap index", "loop sign"])
def test_a_mutated_generator_fails_the_comparison(designs, tmp_path, mutation):
    """One delay, sign or index changed in the generated C: the comparison fails by far.

    seed 000's FDFRC (the IIR C_i, F(z,d), a loop stage): a mutant's correction differs
    from the harness's by more than 1e-3 relative, six orders above the 1e-9 acceptance.
    """
    _, d = designs["fractional_rc"]
    task = get_task(d["task"])
    ch, r, noise = twenty_periods(task, d, "FDFRC")
    res = simulate(ch.loop, r, noise=noise)
    prefix = "fdfrc"
    files = render_loop(ch, prefix, title="mutant", fs_hz=ch.loop.fs_hz)
    lib = build_loop(files, tmp_path / "ok", prefix)
    assert rel(run_c(lib, res.e_measured, res.u), res.u_rc) < 1e-9
    engine, table = files["synth_rc.c"], files[f"{prefix}.c"]
    if mutation == "delay+1":  # the internal model's delay line one sample longer
        stage = [ln for ln in table.splitlines() if ln.strip().startswith("{SYNTH_RC_LOOP")][0]
        f = stage.split(", ")
        f[1], f[7] = str(int(f[1]) + 1), str(int(f[7]) + 1)  # D and the buffer length
        table = table.replace(stage, ", ".join(f))
    else:
        old, new = {"sign of a": ("acc -= a[j] * vh[j - 1]", "acc += a[j] * vh[j - 1]"),
                    "tap index": ("w->head[s] - st->delay - i0;",
                                      "w->head[s] - st->delay - i0 - 1;"),
                    "loop sign": ("val = out + gain * acc;", "val = out - gain * acc;")
                    }[mutation]
        assert engine.count(old) == 1
        engine = engine.replace(old, new)
    bad = build_loop({**files, "synth_rc.c": engine, f"{prefix}.c": table}, tmp_path / "bad",
                     prefix)
    assert rel(run_c(bad, res.e_measured, res.u), res.u_rc) > 1e-3


@needs_cc
def test_run_time_d_moves_the_farrow_taps(designs, tmp_path):
    """``set_d`` re-evaluates F(z,d): the C at d' equals the harness loop built at d'."""
    _, d = designs["fractional_rc"]
    task = get_task(d["task"])
    ch = rc_chains(task, d, scan_hz=1587.3015873015872)["FDFRC"]  # N = 31.5: d = 0.5
    assert ch.n_tilde == 31 and ch.d == pytest.approx(0.5)
    files = render_loop(ch, "fd", title="d", fs_hz=ch.loop.fs_hz)
    assert "#define FD_D 0.5" in files["fd.h"] and "#define FD_HAS_FARROW 1" in files["fd.h"]
    # 31.3 samples per period: same N~, d = 0.3 -- the harness loop at that period
    ch3 = rc_chains(task, d, scan_hz=50e3 / 31.3)["FDFRC"]
    assert ch3.n_tilde == 31 and ch3.d == pytest.approx(0.3)
    r = triangle(1.0, ch3.scan_hz, ch3.loop.fs_hz, 20)
    res = simulate(ch3.loop, r)
    (tmp_path / "d.c").write_text(DRIVER.replace("%(p)s_init(&s);\n    for (k = 0; k < n;",
                                                 "%(p)s_init(&s);\n    fd_set_d(&s, 0.3);\n"
                                                 "    for (k = 0; k < n;", 1) % {"p": "fd"})
    lib = build_loop(files, tmp_path, "fd")
    ctypes_ok = run_c(lib, res.e_measured, res.u)
    assert rel(ctypes_ok, res.u_rc) > 1e-3  # the driver without set_d: still d = 0.5
    (tmp_path / "driver.c").write_text((tmp_path / "d.c").read_text())
    compile_c([tmp_path / "synth_rc.c", tmp_path / "fd.c", tmp_path / "driver.c"],
              tmp_path / "d.so", "-O2", "-shared", "-fPIC")
    lib3 = ctypes.CDLL(str(tmp_path / "d.so"))
    lib3.run.restype = ctypes.c_long
    lib3.run.argtypes = [_P, _P, _P, ctypes.c_long]
    assert rel(run_c(lib3, res.e_measured, res.u), res.u_rc) < 1e-9


def test_c_loop_cli_writes_the_four_files(designs, tmp_path):
    path, _ = designs["mrc_lowpass"]
    out = tmp_path / "fw"
    r = CliRunner().invoke(main, ["export", str(path), "--format", "c-loop", "--out", str(out),
                                  "--scheme", "MRC", "--prefix", "x_axis"])
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in out.iterdir()) == ["synth_rc.c", "synth_rc.h", "x_axis.c",
                                                     "x_axis.h"]
    h = (out / "x_axis.h").read_text()
    assert "#define X_AXIS_USES_PLANT_INPUT 1" in h and "#define X_AXIS_HAS_SCHEDULE 1" in h
    assert "#define X_AXIS_INJECT_REFERENCE 0" in h and "#define X_AXIS_N_TILDE 1000" in h
    for args, msg in [(["--scheme", "ILC"], "scheme: expected one of 'MRC', 'CRC'"),
                      ([], "--format c-loop writes several files: pass --out DIR")]:
        extra = [] if not args else ["--out", str(out)]
        r = CliRunner().invoke(main, ["export", str(path), "--format", "c-loop", *extra,
                                      *args])
        assert r.exit_code == 2 and msg in r.output, r.output


@needs_cc
def test_readme_interrupt_example_compiles(designs, tmp_path):
    """The README's "To the target" example compiles against its own two commands' output."""
    import re

    readme = (ROOT / "README.md").read_text()
    sec = readme[readme.index("## To the target"):]
    sec = sec[:sec.index("\n## ", 5)]
    path, _ = designs["mrc_lowpass"]
    for cmd in re.findall(r"^synth (export .*)$", sec, re.M):
        args = cmd.split()
        args[1] = str(path)
        args[args.index("--out") + 1] = str(tmp_path / args[args.index("--out") + 1])
        r = CliRunner().invoke(main, args)
        assert r.exit_code == 0, r.output
    (tmp_path / "fw" / "isr.c").write_text(re.findall(r"```c\n(.*?)```", sec, re.S)[0])
    for flags in ((), ("-DSYNTH_FLOAT",)):
        compile_c([tmp_path / "fw" / "isr.c"], tmp_path / "isr.o", "-c", *flags)
    # the tables and the loop of one prefix in one translation unit, both used
    (tmp_path / "fw" / "tables.c").write_text(
        '#include "x_axis_tables.h"\n#include "x_axis.h"\n'
        "int main(void) { x_axis_state s; x_axis_init(&s);\n"
        "  return (int)(x_axis_step(&s, x_axis_q_taps[0]) * 0.0) + X_AXIS_N_TILDE - 1000\n"
        "         + X_AXIS_M - 5 + (X_AXIS_FS_HZ == 50000.0 ? 0 : 1); }\n")
    compile_c([tmp_path / "fw" / "tables.c", tmp_path / "fw" / "x_axis.c",
               tmp_path / "fw" / "synth_rc.c"], tmp_path / "tables")
    assert subprocess.run([str(tmp_path / "tables")]).returncode == 0
