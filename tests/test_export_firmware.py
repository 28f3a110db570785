"""Firmware-grade exports: realisations that survive float32 and fixed point, the
rounded-coefficient certificate, the deviation tolerance, --verify, --force, CMSIS-DSP.

Designs are the session's batch of the shipped problems (tests/conftest.py ``killed_batch``):
seed 000 (Li et al., IEEE/ASME Trans. Mechatronics, FDFRC), seed 001 (C.-X. Li et al., IEEE
T-ASE 2015, MRC), seed 003 (Eielsen et al., continuous-time RC) and the compositions.
"""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest
from click.testing import CliRunner
from scipy import signal

from synth.cli import main
from synth.export.cmsis import cmsis_coefficients, df1_q31, df2t_f32
from synth.export.firmware import export_loop
from synth.export.host import STRICT
from synth.tasks import get_task
from synth.tasks.runner import rc_chains

CC = shutil.which("cc") or shutil.which("gcc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (cc or gcc) on PATH")


@pytest.fixture(scope="module")
def designs(killed_batch):
    out = killed_batch["out"]
    return {p.stem: (p, json.loads(p.read_text())) for p in sorted(out.glob("*.json"))}


def _task(designs, stem):
    path, d = designs[stem]
    return path, d, get_task(d["task"])


#: The seed designs of the acceptance: they verify in float32 (against the 6e2 to 1e5
#: relative deviations of the former single direct-form export), two of them in q31.
FLOAT32_SEEDS = [("fractional_rc", "FDFRC"), ("mrc_lowpass", "MRC"), ("continuous_rc", "RC"),
                 ("compose_continuous_stage", "Thiran+Butterworth")]
Q31_SEEDS = [("fractional_rc", "FDFRC"), ("mrc_lowpass", "MRC")]


@pytest.mark.parametrize("stem, scheme", FLOAT32_SEEDS)
def test_seed_designs_verify_in_float32(designs, stem, scheme):
    """The rounded-coefficient certificate passes and the correction stays within its
    tolerance; the deviation is below 1e-3 of the correction where it was 2.2e3 (seed 003)
    and 9.6e4 (the Thiran+Butterworth composition) with one direct form in float."""
    _, d, task = _task(designs, stem)
    x = export_loop(task, d, scheme=scheme, numeric="float32", use_compiler=False)
    f = x.fidelity
    assert x.refused is None, x.refused
    assert f.certificate["passed"] and f.deviation_abs <= f.tolerance_abs
    assert f.deviation_rel < 1e-3
    # the certificate as stored moves by float32's rounding, not more
    assert abs(f.certificate["rho_rounded"] - f.certificate["rho_design"]) < 1e-4


@pytest.mark.parametrize("scheme", ["FDFRC", "LIFRC", "RC"])
def test_fixed_zeros_paired_with_poles_near_one(designs, scheme):
    """The rigid-body stage's learning filter C_i (two poles at 0.9885 that its own ZPETC
    numerator nearly cancels), given as F(z,d) (or fixed taps) times that numerator: the
    zeros nearest the poles share their sections, and float32 stays below 1e-4 of the
    correction -- as an FIR followed by all-pole sections it lost 1.3e-3 (FDFRC) and its
    noise bound, 2.4e-2, was above the 1 % cap."""
    _, d, task = _task(designs, "rigid_body_fdfrc")
    x = export_loop(task, d, scheme=scheme, numeric="float32", use_compiler=False)
    assert x.refused is None, x.refused
    assert x.fidelity.deviation_rel < 1e-4
    reasons = [r.reason for r in x.fidelity.program.realisations]
    assert any("paired with them" in r and "0.98" in r for r in reasons), reasons


@pytest.mark.parametrize("stem, scheme", Q31_SEEDS)
def test_seed_designs_verify_in_q31(designs, stem, scheme):
    _, d, task = _task(designs, stem)
    x = export_loop(task, d, scheme=scheme, numeric="q31", use_compiler=False)
    f = x.fidelity
    assert x.refused is None, x.refused
    assert f.deviation_abs <= f.tolerance_abs and f.deviation_rel < 1e-6
    # the full scale 2^(31 - F) holds twice the largest signal: the correction included
    assert not f.saturated and 2.0 ** (31 - f.target.frac) >= 2 * np.max(np.abs(x.run["u_rc"]))


def test_fixed_point_deviations_of_every_shipped_design(designs, capsys):
    """q31 and q15 for the first scheme of every shipped design (the emulation, bit-true):
    each verifies within its tolerance with its certificate passing, or is refused naming
    the stage; the figures are printed.  A loop with poles crowding z = 1 at 100 kHz (seed
    003's Q filter) is refused in q31: one Q format for every signal of the loop cannot
    hold its internal gains to 1 %."""
    lines, refused = [], {}
    for stem, (_, d) in designs.items():
        task = get_task(d["task"])
        try:
            name = next(iter(rc_chains(task, d)))
        except (ValueError, StopIteration):
            continue
        for numeric in ("q31", "q15"):
            x = export_loop(task, d, scheme=name, numeric=numeric, use_compiler=False)
            f = x.fidelity
            if x.refused is None:
                assert f.certificate["passed"] and f.deviation_abs <= f.tolerance_abs
            else:
                assert " stage " in x.refused, x.refused
                refused[(stem, numeric)] = x.refused
            lines.append(f"{stem:28s} {name:22s} {numeric:4s} dev {f.deviation_rel:.1e} tol "
                         f"{f.tolerance_rel:.1e} " + ("verified" if x.refused is None
                                                      else "refused: " + x.refused))
    assert ("continuous_rc", "q31") in refused and ("mrc_lowpass", "q31") not in refused
    with capsys.disabled():
        print("\n" + "\n".join(lines))


@needs_cc
@pytest.mark.parametrize("numeric", ["q31", "q15", "float32"])
def test_compiled_c_equals_the_emulation_bit_for_bit(designs, numeric):
    _, d, task = _task(designs, "mrc_lowpass")
    f = export_loop(task, d, scheme="MRC_FIR", numeric=numeric).fidelity
    assert f.engine.startswith("the C compiled with")
    assert f.deviation_abs == f.emulation_abs


def test_float64_rounded_certificate_equals_the_design(designs):
    """Rounding to double changes nothing the certificate can see (an invariant)."""
    _, d, task = _task(designs, "continuous_rc")
    c = export_loop(task, d, numeric="float64", use_compiler=False).fidelity.certificate
    assert c["passed"] and abs(c["rho_rounded"] - c["rho_design"]) < 1e-12


def test_q15_that_breaks_the_certificate_is_refused_naming_the_stage(designs):
    """seed 003's Q (poles at 0.968, 100 kHz) in 16-bit words: rho goes above 1."""
    _, d, task = _task(designs, "continuous_rc")
    x = export_loop(task, d, numeric="q15", use_compiler=False)
    assert x.files == {}
    assert x.fidelity.certificate["rho_rounded"] > 1.0
    assert "rounded coefficients fail the certificate" in x.refused and "stage rc[" in x.refused


def test_sections_where_one_direct_form_fails_in_float32(designs):
    """seed 003's eighth-order Q: as one b/a in float32 its response is lost (a relative
    error above 1e-1 on the step), as the sections the export runs it is 1e-5."""
    _, d, task = _task(designs, "continuous_rc")
    ch = next(iter(rc_chains(task, d).values()))
    q = [s for _, _, s in ch.stages() if s.kind == "filter"][0]
    x = np.ones(20000)
    ref = signal.lfilter(q.b, q.a, x)
    direct = signal.lfilter(q.b.astype(np.float32), q.a.astype(np.float32), x.astype(np.float32))
    from synth.export.realise import realise_stage

    r = realise_stage(q)
    assert r.method == "sos" and r.n_sections == 4
    sos = np.column_stack([r.sos[:, :3], np.ones(r.n_sections), r.sos[:, 3:]]).astype(np.float32)
    sec = signal.sosfilt(sos, (r.fir[0] * x).astype(np.float32))
    scale = np.max(np.abs(ref))
    assert np.max(np.abs(direct - ref)) / scale > 1e-1
    assert np.max(np.abs(sec - ref)) / scale < 1e-5


def _export(args):
    return CliRunner().invoke(main, ["export", *args])


@needs_cc
def test_verify_writes_vectors_and_a_mutated_table_fails(designs, tmp_path):
    path, _, _ = _task(designs, "fractional_rc")
    out = tmp_path / "fw"
    r = _export([str(path), "--format", "c-loop", "--numeric", "float32", "--out", str(out),
                 "--verify"])
    assert r.exit_code == 0, r.output
    assert "verify seed000_fractional_rc_fdfrc (float32)" in r.output and "passed" in r.output
    csv = (out / "seed000_fractional_rc_fdfrc_vectors.csv").read_text().splitlines()
    assert "# numeric = float32" in csv and csv[csv.index("k,e,u_t,u_rc") - 1].startswith(
        "# samples = 2000")  # four periods of 100 Hz at 50 kHz
    assert len(csv) == 2000 + 1 + csv.index("k,e,u_t,u_rc")
    ok = CliRunner().invoke(main, ["verify", str(out)])
    assert ok.exit_code == 0 and "passed" in ok.output
    # one number of the design's stored table changed: the check fails
    c = out / "seed000_fractional_rc_fdfrc.c"
    text = c.read_text()
    table = text[text.index("seed000_fractional_rc_fdfrc_sos[5]"):]
    a1 = table[table.index("{") + 1:table.index("}")].split(",")[3].strip()  # C_i's pole -0.2
    assert a1 == "0.2f"
    row = table[table.index("{") + 1:table.index("}")]
    c.write_text(text.replace(row, row.replace("0.2f", "0.25f", 1), 1))
    bad = CliRunner().invoke(main, ["verify", str(out)])
    assert bad.exit_code == 1 and "FAILED" in bad.output, bad.output


def test_a_refused_export_writes_nothing_unless_forced(designs, tmp_path):
    path, _, _ = _task(designs, "continuous_rc")
    out = tmp_path / "fw"
    r = _export([str(path), "--format", "c-loop", "--numeric", "q31", "--out", str(out)])
    assert r.exit_code == 1 and "refused: q31" in r.output and "stage rc[0]" in r.output
    assert list(out.iterdir()) == []
    r = _export([str(path), "--format", "c-loop", "--numeric", "q31", "--out", str(out),
                 "--force"])
    assert r.exit_code == 1 and "UNCERTIFIED" in r.output
    h = (out / "seed003_pi_digital_rc.h").read_text()
    assert " * UNCERTIFIED (exported with --force): q31:" in h
    assert "#define SEED003_PI_DIGITAL_RC_CERTIFIED 0" in h


@pytest.mark.parametrize("args, msg", [
    (["--format", "c", "--numeric", "q31"], "are options of --format c-loop"),
    (["--format", "c-loop", "--numeric", "q15", "--cmsis"], "CMSIS-DSP's biquad layout"),
    (["--format", "c-loop", "--numeric", "q7"], "Invalid value for '--numeric'")])
def test_bad_export_options_are_bad_input(designs, tmp_path, args, msg):
    path, _, _ = _task(designs, "mrc_lowpass")
    r = _export([str(path), *args, "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and msg in r.output, r.output


def test_a_scan_too_slow_for_the_delay_lines_is_bad_input(designs, tmp_path):
    """--scan-hz 1e-300 would ask for a period of 5e304 samples: refused before any run."""
    path, _, _ = _task(designs, "mrc_lowpass")
    r = _export([str(path), "--format", "c-loop", "--scan-hz", "1e-300", "--out",
                 str(tmp_path / "o")])
    assert r.exit_code == 2 and "scan_hz: a scan of 1e-300 Hz" in r.output, r.output


def test_verify_of_a_folder_without_vectors_is_bad_input(tmp_path):
    r = CliRunner().invoke(main, ["verify", str(tmp_path)])
    assert r.exit_code == 2 and "no *_vectors.csv" in r.output


@needs_cc
def test_two_designs_of_different_formats_compile_and_run_together(designs, tmp_path):
    """seed 001's MRC in q31 and seed 000's FDFRC in float32, both engines, one program,
    ``-std=c99 -Wall -Wextra -pedantic -Werror``."""
    out = tmp_path / "fw"
    for stem, numeric, prefix in (("mrc_lowpass", "q31", "x_axis"),
                                  ("fractional_rc", "float32", "y_axis")):
        path, _, _ = _task(designs, stem)
        r = _export([str(path), "--format", "c-loop", "--numeric", numeric, "--prefix", prefix,
                     "--out", str(out)])
        assert r.exit_code == 0, r.output
    (out / "main.c").write_text(
        '#include "x_axis.h"\n#include "y_axis.h"\n'
        "static x_axis_state x;\nstatic y_axis_state y;\n"
        "int main(void)\n{\n    synth_q31_word ux;\n    float uy;\n"
        "    x_axis_init(&x);\n    y_axis_init(&y);\n"
        "    ux = x_axis_step(&x, (synth_q31_word)(1 << 20));\n"
        "    x_axis_plant_input(&x, ux);\n    uy = y_axis_step(&y, 0.001f);\n"
        "    return (ux == 0 && uy == 0.0f) ? 0 : 1;\n}\n")  # both start from rest
    srcs = [out / n for n in ("main.c", "x_axis.c", "y_axis.c", "synth_rc_q31.c",
                              "synth_rc_f32.c")]
    r = subprocess.run([CC, *STRICT, "-o", str(tmp_path / "both"), *map(str, srcs)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert subprocess.run([str(tmp_path / "both")]).returncode == 0


def test_cmsis_layout_reproduces_the_sections(designs, tmp_path):
    """The Thiran+Butterworth composition's nine sections in CMSIS-DSP's layout, run by its
    documented recurrences: df2T_f32 equals our float32 DF2T bit for bit (its a1, a2 negated
    and added is our subtraction); df1_q31 with its post-shift equals the double cascade to
    2^-20 of full scale on a signal scaled into CMSIS's recommended [-0.25, 0.25)."""
    path, d, task = _task(designs, "compose_continuous_stage")
    x = export_loop(task, d, numeric="float32", use_compiler=False, cmsis=True)
    program, target = x.fidelity.program, x.fidelity.target
    k = int(np.argmax(program.stages["nsec"]))
    n = int(program.stages["nsec"][k])
    c0 = int(program.stages["sec_off"][k])
    sos32 = target.rounded["sos"][c0:c0 + 5 * n].reshape(-1, 5)
    u = 0.2 * np.sin(0.01 * np.arange(3000)) + 0.02 * np.random.default_rng(3).standard_normal(
        3000)
    ours = u.astype(np.float32)
    for b0, b1, b2, a1, a2 in sos32.astype(np.float32):
        s1 = s2 = np.float32(0)
        y = np.empty_like(ours)
        for i, w in enumerate(ours):
            y[i] = b0 * w + s1
            s1 = b1 * w - a1 * y[i] + s2
            s2 = b2 * w - a2 * y[i]
        ours = y
    coeffs, _ = cmsis_coefficients(sos32, "float32")
    assert np.array_equal(df2t_f32(coeffs, u), ours)
    h = x.files[f"{x.prefix}_cmsis.h"]
    assert f"_S{k}_NUM_STAGES {n}" in h and "arm_biquad_cascade_df2T_f32" in h
    sos = program.sos[c0:c0 + 5 * n].reshape(-1, 5)
    words, shift = cmsis_coefficients(sos, "q31")
    assert shift == 1  # a1 near -1.9: one bit of post-shift
    full = np.column_stack([sos[:, :3], np.ones(n), sos[:, 3:]])
    # scaled so that every section's output stays in [-0.25, 0.25), as CMSIS-DSP asks
    peak = max(np.max(np.abs(signal.sosfilt(full[:j], u))) for j in range(1, n + 1))
    u = u * 0.2 / peak
    ref = signal.sosfilt(full, u)
    got = df1_q31(words, shift, np.round(u * 2 ** 31)) * 2.0 ** -31
    assert np.max(np.abs(got - ref)) < 2.0 ** -20  # of the words' full scale, 1
