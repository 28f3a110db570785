"""Measured data of any size (synth.problem.guards.measured_sizes, the chunked evaluation of
synth.certify.measured_checks): the memory guard counts the arrays a design forms from the
measured points and refuses before allocating; the evaluation on them runs in chunks of
frequencies without changing a number; a large file beside seed 000's model runs within the
limit, measured.

Seed 000: Li, Chen, Aphale, Zhu, "Fractional repetitive control of nanopositioning stages for
high-speed scanning using low-pass FIR variable fractional delay filter" (docs/references.md);
its problem with a measurement is problems/fractional_rc_measured.toml.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from synth import synthesize
from synth.certify.grid import check_from_values
from synth.certify.measured_checks import check_from_worst, worst_over_chunks
from synth.errors import ProblemError
from synth.measured import MeasuredResponse
from synth.plant import ModelWithMeasurement
from synth.problem import guards, load_problem
from synth.tasks import get_task
from synth.tasks.runner import recertify

ROOT = Path(__file__).resolve().parents[1]
P = ROOT / "problems"
SEED000_DATA = P / "data" / "seed000_measured.csv"
#: Chunk budget small enough to cut the shipped measured files (501 to 2005 points) into
#: several chunks: 9 rows of vfd's points x d grid (161 d), 3 of compose's (401 d), 260 of
#: small_gain_on_data's temporaries.
SMALL_CHUNK = 1e5
#: Chunking changes the order of nothing within a row; the BLAS products of a chunk may round
#: differently from the whole array's by a few ulps.
RTOL = 1e-12


# -- the reduction ------------------------------------------------------------------------------
def _cases():
    rng = np.random.default_rng(0)
    tie = np.zeros((7, 3))
    tie[[2, 5], 1] = 1.0                                  # the first of two equal maxima
    nan = rng.random((11, 4))
    nan[6, 2], nan[8, 0] = np.nan, np.inf                 # the first non-finite, in C order
    late_inf = rng.random((9, 2))
    late_inf[8, 1] = np.inf
    return [rng.random((13, 5)), tie, nan, late_inf, rng.random((10,)), -rng.random((6, 2, 3))]


@pytest.mark.parametrize("rows", [1, 2, 3, 5, 100])
@pytest.mark.parametrize("case", range(6))
def test_chunked_worst_is_the_whole_arrays_check(case, rows, monkeypatch):
    # invariant: the check of the reduced chunks is check_from_values of the whole array
    v = _cases()[case]
    row_bytes = 8.0 * v[0].size
    monkeypatch.setattr(guards, "CHUNK_BYTES", rows * row_bytes)
    assert guards.chunk_rows(row_bytes) == rows
    f = np.linspace(0.0, 100.0, v.shape[0])
    axes = {f"a{k}": np.arange(n) * 0.5 for k, n in enumerate(v.shape[1:])}
    w = worst_over_chunks(lambda s: v[s], v.shape[0], row_bytes=row_bytes)
    got = check_from_worst("x", w, bound=1.0, frequency_hz=f, other_axes=axes)
    ref = check_from_values("x", v, bound=1.0, frequency_hz=f, other_axes=axes)
    assert got == ref
    assert (math.isnan(w.maximum) and math.isnan(np.max(v))) or w.maximum == np.max(v)


# -- chunking the shipped measured problems changes no number -----------------------------------
def _same(a, b, path=""):
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            _same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{path}[{i}]")
    elif isinstance(a, float) and isinstance(b, float):
        assert a == b or math.isclose(a, b, rel_tol=RTOL) or (math.isnan(a) and math.isnan(b)), \
            f"{path}: {a} != {b}"
    else:
        assert a == b, path


@pytest.mark.slow
@pytest.mark.parametrize("name, columns", [("fractional_rc_family", 161),
                                           ("compose_family", 401)])
def test_chunked_measured_checks_equal_the_unchunked(name, columns, monkeypatch):
    # one design (unchunked), certified twice: every _measured check (worst value, its
    # frequency and d, the points) the same at chunks of a few rows, to rtol 1e-12
    path = P / f"{name}.toml"
    monkeypatch.setattr(guards, "CHUNK_BYTES", math.inf)
    d = synthesize(path, evaluate=False).to_dict()
    problem, task, values = load_problem(path), get_task(d["task"]), d["design"]
    points = [len(m) for m in problem.spec.plant.measurements]
    assert guards.chunk_rows(16 * 4 * columns, budget=SMALL_CHUNK) < min(points) / 4
    whole = recertify(task, problem, values).to_dict()
    monkeypatch.setattr(guards, "CHUNK_BYTES", SMALL_CHUNK)
    chunked = recertify(task, problem, values).to_dict()
    names = [c["name"] for c in whole["checks"] if c["name"].endswith("_measured")]
    assert len(names) >= 3
    _same(chunked, whole)


# -- the guard counts the measured points, for every task that reads them ------------------------
def _big(m: MeasuredResponse, n: int) -> MeasuredResponse:
    """``m`` interpolated onto ``n`` points over its band (radius too)."""
    f = np.linspace(m.frequency_hz[0], m.frequency_hz[-1], n)
    flat = m.H.reshape(len(m), -1)
    h = np.stack([np.interp(f, m.frequency_hz, c.real) + 1j * np.interp(f, m.frequency_hz, c.imag)
                  for c in flat.T], axis=1).reshape((n,) + m.H.shape[1:])
    r = None if m.radius is None else np.interp(f, m.frequency_hz, m.radius)
    return MeasuredResponse(f, h, r, fs_hz=m.fs_hz, source=f"big_{m.source}")


def _with_big_measurement(spec, n):
    plant = spec.plant
    if hasattr(spec, "measurements") and spec.measurements:    # fir_inverse
        return dataclasses.replace(spec, measurement=_big(spec.measurements[0], n), family=())
    if isinstance(plant, ModelWithMeasurement):
        return dataclasses.replace(spec, plant=ModelWithMeasurement(
            plant.model, _big(plant.measurements[0], n)))
    return dataclasses.replace(spec, plant=_big(plant, n))


# (problem, n points, limit GB, the array named): 2e6 points of 12-16 complex arrays each
# are 0.4-0.5 GB; vfd's margin constraints 6 x 2e6 x 161 x 8 B = 15.5 GB
GUARDED = [
    ("fractional_rc_measured.toml", 2_000_000, 0.3, "the arrays of the measured points"),
    ("fractional_rc_frd.toml", 2_000_000, 4.0, "the design's eq. (21) constraints on the "
                                                "measured points x the d grid"),
    ("mrc_lowpass_measured.toml", 2_000_000, 0.3, "the arrays of the measured points"),
    ("continuous_rc_measured.toml", 2_000_000, 0.3, "the arrays of the measured points"),
    ("compose_measured.toml", 2_000_000, 0.3, "the arrays of the measured points"),
    ("mimo_fir_inverse_measured.toml", 200_000, 4.0, "the fit's matrices on the measured"),
]


@pytest.mark.parametrize("name, n, limit, what", GUARDED)
def test_guard_names_the_measured_array(name, n, limit, what):
    problem = load_problem(P / name)
    task = get_task(problem.task)
    spec = _with_big_measurement(problem.spec, n)
    guards.check_sizes(task.sizes(problem.spec), limit_gb=limit)   # the shipped file fits
    pattern = rf"{re.escape(what)}.*\b{n}\b.*GB \(estimate\), above the limit of {limit:g} GB"
    with pytest.raises(ProblemError, match=pattern):
        guards.check_sizes(task.sizes(spec), limit_gb=limit)


# -- a large file beside seed 000's model, in a subprocess, its peak RSS measured ---------------
def _write_dense(path: Path, n: int) -> None:
    """The shipped seed-000 measurement interpolated onto ``n`` points over 0..25 kHz."""
    rows = [x for x in SEED000_DATA.read_text().splitlines() if x and not x.startswith("#")]
    a = np.loadtxt(rows[1:], delimiter=",")   # rows[0]: the header f_hz,re,im,std
    f = np.linspace(0.0, 25000.0, n)
    cols = np.column_stack([f] + [np.interp(f, a[:, 0], a[:, i]) for i in (1, 2, 3)])
    with open(path, "w") as fh:
        fh.write("f_hz,re,im,std\n")
        for s in range(0, n, 100_000):
            b = cols[s:s + 100_000]
            fh.write(("%.10g,%.10g,%.10g,%.6g\n" * len(b)) % tuple(b.ravel().tolist()))


def _problem(tmp: Path, data: Path, *, margin: float | None = None) -> Path:
    text = (P / "fractional_rc_measured.toml").read_text()
    text = text.replace('file = "data/seed000_measured.csv"', f'file = "{data.as_posix()}"')
    if margin is not None:
        text = text.replace("max_gain = 1.0", f"max_gain = 1.0\nsmall_gain_margin = {margin}")
    out = tmp / f"{data.stem}{'' if margin is None else '_margin'}.toml"
    out.write_text(text)
    return out


_PEAK = """import resource, subprocess, sys
r = subprocess.run(sys.argv[1:], capture_output=True, text=True)
sys.stdout.write(r.stderr)
print(r.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
"""


def _design(problem: Path, *args) -> tuple[int, int, str]:
    """``synth design`` in a fresh process: (exit code, peak RSS in bytes, its stderr)."""
    synth_cmd = [sys.executable, "-c", "from synth.cli import main; main()", "design",
                 str(problem), *args]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", _PEAK, *synth_cmd], capture_output=True,
                         text=True, env=env, check=True).stdout
    *err, last = out.rstrip("\n").split("\n")
    rc, kb = (int(x) for x in last.split())
    return rc, kb * 1024, "\n".join(err)


@pytest.mark.slow
def test_300k_points_stay_under_the_limit_measured(tmp_path):
    # exit as the shipped problem (1: small_gain_FDFRC_measured fails at the unmodelled mode,
    # the problem's description), peak RSS under 1 GB + the interpreter's baseline (the
    # same design on the shipped 2005-point file); before the chunks it peaked at 2.2 GB
    data = tmp_path / "dense_300k.csv"
    _write_dense(data, 300_000)
    args = ("--max-memory-gb", "1", "--no-evaluate")   # the simulation reads no measured data
    rc0, base, _ = _design(_problem(tmp_path, SEED000_DATA), *args)
    rc, peak, err = _design(_problem(tmp_path, data), *args)
    assert rc == rc0 == 1 and "Traceback" not in err
    assert peak < 1e9 + base, f"peak {peak / 1e9:.3f} GB, baseline {base / 1e9:.3f} GB"


@pytest.mark.slow
def test_5M_lines_refused_in_one_line(tmp_path):
    # seed 000 beside 5 million measured lines, eq. (21) with margin imposed on the data: the
    # design's constraints per point and d (6 x 5e6 x 161 x 8 B = 38.6 GB) are refused before
    # they are formed: exit 2, one line naming the array, its shape, its GB and the limit
    data = tmp_path / "dense_5M.csv"
    _write_dense(data, 5_000_000)
    rc, peak, err = _design(_problem(tmp_path, data, margin=0.01), "--no-evaluate")
    assert rc == 2 and "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert re.search(r"the design's eq\. \(21\) constraints on the measured points x the d "
                     r"grid \(6 arrays of 5000000 x 161 real values\) needs about 38\.6 GB "
                     r"\(estimate\), above the limit of 4 GB", lines[0]), lines[0]
    assert peak < 4e9   # reading the file is what it takes (about 3.7 GB for 5e6 lines)
