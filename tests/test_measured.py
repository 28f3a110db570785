"""Measured stages: MeasuredResponse, data files, problem tables, digest, uncertainty discs."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import control
import numpy as np
import pytest
from scipy import io as sio
from scipy import signal

from synth.errors import ProblemError
from synth.lti import ContinuousTF, DiscreteTF
from synth.measured import (
    MeasuredResponse,
    coherence_radius,
    etfe,
    loop_discs,
    mobius_disc,
    read_frd,
    worst_affine,
)
from synth.plant import ModelWithMeasurement, Plant, measurement_of, require_model
from synth.problem import load_problem, read_toml
from synth.problem.load import _plants_to_tables
from synth.problem.reader import Reader
from synth.problem.sections import parse_plant

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "tests" / "data" / "measured_plants.toml"
FS = 50e3
PLANT000 = read_toml(ROOT / "problems" / "fractional_rc.toml")["plant"]


def _parse(table, source="<dict>", shape=None, base_dir=None):
    return parse_plant(Reader(table, source, "plant", base_dir=base_dir), shape=shape)


# -- MeasuredResponse and the plant interface ------------------------------------------

def test_measured_response_interface():
    f = np.array([0.0, 100.0, 1000.0])
    m = MeasuredResponse(f, [1.0, 0.9 - 0.1j, 0.1j], radius=[0.0, 0.01, 0.02], fs_hz=4000.0)
    assert isinstance(m, Plant) and m.model is None and m.measurement is m
    assert np.allclose(m.omega, 2 * np.pi * f / 4000.0)
    assert np.array_equal(m.frequency_response(m.omega * (1 + 1e-14)), m.H)
    with pytest.raises(ValueError, match=r"evaluate on plant\.measurement\.omega"):
        m.frequency_response(np.linspace(0, 1, 3))
    with pytest.raises(ValueError, match="known only at its 3 measured frequencies"):
        m.frequency_response(m.omega[:2])
    assert m.band_hz == (0.0, 1000.0) and m.largest_gap_hz == 900.0 and m.shape == (1, 1)
    c = MeasuredResponse(f[1:], [1.0, 0.5])
    assert c.fs_hz is None and np.allclose(c.omega, 2 * np.pi * f[1:])
    with pytest.raises(ProblemError, match="require|parametric model"):
        require_model(m, needed_for="a ZPETC inverse")
    mimo = MeasuredResponse(f, np.ones((3, 2, 3)))
    assert mimo.shape == (2, 3) and mimo.frequency_response(mimo.omega).shape == (3, 2, 3)
    assert MeasuredResponse(f, np.ones((3, 1, 1))).H.shape == (3,)


def test_models_have_no_measurement_and_model_with_measurement():
    g = DiscreteTF([0.5], [1.0, -0.5], FS)
    c = ContinuousTF([1.0], [1.0, 1.0])
    assert g.measurement is None and c.measurement is None and measurement_of(g) is None
    f = np.linspace(0, FS / 2, 11)
    m = MeasuredResponse(f, g.frequency_response(2 * np.pi * f / FS), fs_hz=FS)
    p = ModelWithMeasurement(g, m)
    assert isinstance(p, Plant) and p.model is g and measurement_of(p) is m
    w = np.linspace(0, 1, 7)
    assert np.array_equal(p.frequency_response(w), g.frequency_response(w))  # any grid
    with pytest.raises(ValueError, match="continuous time but the model is in fs = 50000"):
        ModelWithMeasurement(g, MeasuredResponse(f[1:], np.ones(10)))
    with pytest.raises(ValueError, match="fs = 10000 Hz but the model is in fs = 50000"):
        ModelWithMeasurement(g, MeasuredResponse(f[:3], np.ones(3), fs_hz=1e4))
    with pytest.raises(ValueError, match="expected a parametric model"):
        ModelWithMeasurement(m, m)


# -- uncertainty discs: hand computations and brute force ------------------------------

def test_worst_affine_hand_and_brute_force():
    # |a + b G_hat| + |b| r by hand: a = 1, b = 2j, G = 0.5, r = 0.1 -> sqrt(2) + 0.2
    assert worst_affine(1.0, 2j, 0.5, 0.1) == pytest.approx(np.sqrt(2) + 0.2, rel=1e-15)
    rng = np.random.default_rng(0)
    a, b, c = (rng.standard_normal(5) + 1j * rng.standard_normal(5) for _ in range(3))
    r = rng.random(5)
    disc = c[:, None] + r[:, None] * np.exp(1j * np.linspace(0, 2 * np.pi, 20001))
    brute = np.max(np.abs(a[:, None] + b[:, None] * disc), axis=1)
    assert np.allclose(worst_affine(a, b, c, r), brute, rtol=1e-7)


def test_mobius_disc_hand_and_boundary():
    # 1/G of |G - 2| <= 1: the segment [1, 3] maps to [1/3, 1]: centre 2/3, radius 1/3
    cen, rad = mobius_disc(2.0, 1.0, 0, 1, 1, 0)
    assert complex(cen) == pytest.approx(2 / 3) and float(rad) == pytest.approx(1 / 3)
    rng = np.random.default_rng(1)
    for _ in range(20):
        al, be, ga, de, c = rng.standard_normal(5) + 1j * rng.standard_normal(5)
        r = 0.9 * abs(c + de / ga) * rng.random()              # pole outside
        cen, rad = mobius_disc(c, r, al, be, ga, de)
        circle = c + r * np.exp(1j * np.linspace(0, 2 * np.pi, 64))
        img = (al * circle + be) / (ga * circle + de)
        assert np.allclose(np.abs(img - cen), rad, rtol=1e-9)
        interior = (al * c + be) / (ga * c + de)                  # the centre maps inside
        assert abs(interior - cen) < rad
    with pytest.raises(ValueError, match="contains the pole"):
        mobius_disc(-1.0, 0.5, 1, 0, 1, 1.0)                      # pole at G = -1
    cen, rad = mobius_disc([0.0, -1.0], 0.5, 1, 0, 1, 1.0, strict=False)
    assert np.isfinite(rad[0]) and np.isinf(rad[1]) and np.isnan(cen[1])


def test_loop_discs_hand():
    # G in 1 +- 0.5 (real), C = 1: T = G/(1+G) in [1/3, 3/5], S = 1/(1+G) in [2/5, 2/3]
    (sc, sr), (tc, tr) = loop_discs(1.0, 0.5, 1.0)
    assert complex(tc) == pytest.approx((1 / 3 + 3 / 5) / 2) and tr == pytest.approx(2 / 15)
    assert complex(sc) == pytest.approx((2 / 5 + 2 / 3) / 2) and sr == pytest.approx(2 / 15)
    with pytest.raises(ValueError, match="contains the pole"):
        loop_discs(-0.8, 0.5, 1.0)                                # -1/C = -1 in the disc


def test_coherence_radius_and_etfe_coherence():
    assert coherence_radius([2.0], [0.5], 8) == pytest.approx([0.5])  # 2 sqrt(0.5/8)
    rng = np.random.default_rng(2)
    u = rng.standard_normal(20000)
    y = signal.lfilter([0.3, 0.2], [1.0, -0.5], u) + 0.2 * rng.standard_normal(u.size)
    est = etfe(u[None, :, None], y[None, :, None], fs_hz=1000.0, frequency_samples=129,
               coherence=True)
    _, ref = signal.coherence(u, y, fs=1000.0, window="hann", nperseg=256, noverlap=128,
                              detrend=False)
    assert np.allclose(est.coherence[:, 0, 0], ref, rtol=1e-10)
    plain = etfe(u[None, :, None], y[None, :, None], fs_hz=1000.0, frequency_samples=129)
    assert plain.coherence is None and np.array_equal(plain.G, est.G)


# -- formats ---------------------------------------------------------------------------

def test_example_problem_loads_every_format():
    raw = read_toml(EXAMPLE)
    plants = {k: _parse(v, str(EXAMPLE), base_dir=EXAMPLE.parent) for k, v in raw.items()}
    csv = plants["csv"]
    assert csv.fs_hz == FS and len(csv) == 2001 and csv.radius is not None
    model = plants["model_with_measurement"].measurement
    assert np.allclose(csv.radius, 3 * read_frd(ROOT / "problems/data/seed000_measured.csv",
                                                fs_hz=FS).radius)
    assert plants["csv_continuous"].fs_hz is None and plants["csv_continuous"].band_hz[0] == 1.0
    assert plants["npz_mimo"].shape == (2, 2) and plants["npz_mimo"].H.shape == (41, 2, 2)
    assert np.allclose(plants["mat_tfestimate"].H, model.H[::50][1:], rtol=1e-9)
    for key in ("records_npz", "records_csv"):
        rec = plants[key]
        truth = plants["model_with_measurement"].frequency_response(rec.omega)
        k = rec.frequency_hz < 10e3
        assert np.all(np.abs(rec.H - truth)[k] < 4 * rec.radius[k] + 1e-3)
    assert plants["inline"].H[1] == 0.24 - 0.05j
    p = plants["model_with_measurement"]
    assert isinstance(p, ModelWithMeasurement) and p.model.fs_hz == FS
    # the model's response agrees with its noise-free data set
    assert np.allclose(p.frequency_response(model.omega), model.H, rtol=1e-8, atol=1e-12)


def test_csv_polar_and_coherence(tmp_path):
    f = tmp_path / "polar.csv"
    f.write_text("f_hz,mag_db,phase_deg,coherence\n10,0,0,1\n20,-20,-90,0.5\n")
    m = _parse({"kind": "frd", "file": str(f), "continuous": True, "averages": 8})
    assert np.allclose(m.H, [1.0, -0.1j]) and np.allclose(m.radius, [0.0, 0.1 / 4])


def test_mat_npz_names(tmp_path):
    f = np.array([1.0, 2.0, 3.0])
    sio.savemat(tmp_path / "a.mat", {"f_hz": f, "H": f * 1j, "std": 0.1 * f})
    m = _parse({"kind": "frd", "file": str(tmp_path / "a.mat"), "fs_hz": 10.0})
    assert np.allclose(m.H, f * 1j) and np.allclose(m.radius, 0.1 * f)
    np.savez(tmp_path / "a.npz", f_hz=f, H=f + 0j)
    assert _parse({"kind": "frd", "file": str(tmp_path / "a.npz"), "fs_hz": 10.0}).radius is None


# -- bad data: every case names the file, the column and the row -----------------------

GOOD = "f_hz,re,im\n0,1,0\n100,0.5,-0.5\n200,0.1,-0.2\n"

# (file name, content, extra keys, expected shape, message pattern)
BAD_DATA = [
    ("a.csv", GOOD.replace("200,", "100,"), {}, None,
     r"a\.csv: f_hz: line 4: .*strictly increasing.*100 after 100 \(repeated\)"),
    ("a.csv", GOOD.replace("200,", "50,"), {}, None, r"f_hz: line 4: .*\(unsorted\)"),
    ("a.csv", GOOD.replace("0.5,-0.5", "nan,-0.5"), {}, None, r"a\.csv: re: line 3: .*finite"),
    ("a.csv", GOOD.replace("0.1,-0.2", "0.1,inf"), {}, None, r"a\.csv: im: line 4: .*finite"),
    ("a.csv", "f_hz,re,im\n0,1,0\n", {}, None, r"f_hz: expected at least 2"),
    ("a.csv", GOOD.replace("200,", "30000,"), {}, None,
     r"f_hz: line 4: 30000 Hz is above the Nyquist frequency fs/2 = 25000"),
    ("a.csv", GOOD.replace("100,0.5,-0.5", "100,0.5"), {}, None,
     r"a\.csv: line 3: expected 3 fields \(f_hz,re,im\), got 2"),
    ("a.csv", "f_hz,re\n0,1\n100,0.5\n", {}, None, r"a\.csv: missing column 'im'"),
    ("a.csv", GOOD.replace("f_hz,", "freq,"), {}, None, r"unknown column 'freq'"),
    ("a.csv", GOOD.replace("0.5,-0.5", "0.5,x"), {}, None, r"im: line 3: expected a number"),
    ("a.csv", GOOD, {}, (2, 2), r"expected a 2x2 response \(outputs x inputs\), got 1x1"),
    ("a.csv", GOOD.replace("im\n", "im,std\n").replace("0\n1", "0,0.1\n1")
     .replace("-0.5\n", "-0.5,-1\n").replace("-0.2\n", "-0.2,0\n"), {}, None,
     r"std: line 3: expected a finite value >= 0"),
    ("a.csv", GOOD.replace("im\n", "im,coherence\n").replace("0\n1", "0,1\n1")
     .replace("-0.5\n", "-0.5,0.5\n").replace("-0.2\n", "-0.2,0.9\n"), {}, None,
     r"coherence column needs averages"),
    ("a.csv", GOOD, {"averages": 4}, None, r"averages is given but the data have no coherence"),
    ("a.txt", GOOD, {}, None, r"plant\.file: unknown data file extension '\.txt'"),
    ("b.npz", None, {}, None, r"missing array 'H'"),
    ("c.npz", None, {}, None, r"H: expected 3 rows \(one per f_hz\), got 2"),
    ("d.npz", None, {}, (1, 1), r"expected a 1x1 response .*got 2x2"),
    ("e.mat", None, {}, None, r"missing array 'f_hz' \(or tfestimate's f, txy\)"),
    ("r.npz", None, {"kind": "records"}, None, r"y: expected 100 samples \(as u\), got 99"),
    ("r.csv", "u,y\n1,2\n", {"kind": "records", "frequency_samples": 33}, None,
     r"shorter than one Welch segment"),
]


def _write_bad(path: Path, content):
    name = path.name
    if content is not None:
        path.write_text(content)
    elif name == "b.npz":
        np.savez(path, f_hz=np.arange(3.0))
    elif name == "c.npz":
        np.savez(path, f_hz=np.arange(3.0), H=np.ones(2))
    elif name == "d.npz":
        np.savez(path, f_hz=np.arange(3.0), H=np.ones((3, 2, 2)))
    elif name == "e.mat":
        sio.savemat(path, {"freq": np.arange(3.0)})
    elif name == "r.npz":
        np.savez(path, u=np.ones(100), y=np.ones(99))


@pytest.mark.parametrize(("name", "content", "extra", "shape", "match"), BAD_DATA,
                         ids=[f"{c[0]}-{i}" for i, c in enumerate(BAD_DATA)])
def test_bad_data(tmp_path, name, content, extra, shape, match):
    path = tmp_path / name
    _write_bad(path, content)
    table = {"kind": "frd", "file": name, "fs_hz": FS, **extra}
    problem = tmp_path / "p.toml"
    with pytest.raises(ProblemError, match=match) as info:
        _parse(table, str(problem), shape=shape, base_dir=tmp_path)
    assert str(problem) in str(info.value) and "plant.file" in str(info.value)


BAD_TABLES = [
    ({"kind": "frd", "file": "missing.csv", "fs_hz": FS}, r"plant\.file: no such data file"),
    ({"kind": "frd", "file": "x.csv"}, r"plant\.fs_hz: missing required key"),
    ({"kind": "frd", "file": "x.csv", "continuous": True, "fs_hz": FS},
     r"plant\.fs_hz: a continuous-time measurement .* remove fs_hz"),
    ({"kind": "frd", "fs_hz": FS}, r"plant: expected the data: file"),
    ({"kind": "frd", "fs_hz": FS, "f_hz": [0, 1], "re": [1, 2], "im": [0]},
     r"plant\.im: expected the shape of re"),
    ({"kind": "frd", "fs_hz": FS, "f_hz": [1, 0], "re": [1, 2], "im": [0, 0]},
     r"plant\.f_hz: index 1: expected strictly increasing"),
    ({"kind": "frd", "fs_hz": FS, "file": "x.csv", "f_hz": [1, 2]},
     r"plant\.f_hz: give the data in file or inline"),
    ({"kind": "records", "file": "x.npz", "fs_hz": FS, "window": "nope"}, r"plant\.window"),
    ({**PLANT000, "measured": {"kind": "frd", "file": "x.csv", "fs_hz": 1e4}},
     r"plant\.measured: measurement: measured in fs = 10000 Hz"),
]


@pytest.mark.parametrize(("table", "match"), BAD_TABLES)
def test_bad_tables(tmp_path, table, match):
    (tmp_path / "x.csv").write_text(GOOD)
    with pytest.raises(ProblemError, match=match):
        _parse(table, base_dir=tmp_path)


# -- the problem digest covers the data files ------------------------------------------

def test_digest_follows_data_file_content(tmp_path):
    shutil.copy(ROOT / "tests" / "tasks" / "toy_gain" / "problem.toml", tmp_path / "p.toml")
    text = (tmp_path / "p.toml").read_text()
    # replace the toy's [plant] by the seed 000 model with its measurement beside it
    start = text.index("[plant]")
    end = text.index("\n[", start + 1)
    plant = ("[plant]\n" + "\n".join(f"{k} = {v!r}".replace("'", '"')
                                     for k, v in PLANT000.items())
             + '\n\n[plant.measured]\nkind = "frd"\nfile = "stage.csv"\n')
    (tmp_path / "p.toml").write_text(text[:start] + plant + text[end:])
    data = (ROOT / "problems/data/seed000_model.csv").read_text()
    (tmp_path / "stage.csv").write_text(data)
    import os

    env_path = os.environ.get("SYNTH_TASK_PATH")
    os.environ["SYNTH_TASK_PATH"] = str(ROOT / "tests" / "tasks")
    try:
        a = load_problem(tmp_path / "p.toml")
        assert isinstance(a.spec["plant"], ModelWithMeasurement)
        assert a.data_files[0][:2] == ("plant.measured.file", "stage.csv")
        assert load_problem(tmp_path / "p.toml").digest == a.digest      # same content
        (tmp_path / "stage.csv").write_text(data.replace("0,2.", "0,3.", 1))  # in place
        assert load_problem(tmp_path / "p.toml").digest != a.digest
        (tmp_path / "stage.csv").write_text(data)
        assert load_problem(tmp_path / "p.toml").digest == a.digest
    finally:
        if env_path is None:
            os.environ.pop("SYNTH_TASK_PATH")
        else:
            os.environ["SYNTH_TASK_PATH"] = env_path


# -- from Python: python-control objects -----------------------------------------------

def test_python_control_objects_become_tables():
    w = np.array([10.0, 100.0, 1000.0])
    frd = control.frd(control.tf([1.0], [1.0, 1.0]), w)
    t = _plants_to_tables({"plant": frd})["plant"]
    assert t["kind"] == "frd" and t["continuous"] is True
    m = _parse(t)
    assert m.fs_hz is None and np.allclose(m.omega, w)
    assert np.allclose(m.H, 1 / (1j * w + 1))
    dfrd = control.frd(control.tf([0.5], [1.0, -0.5], 2e-5), w)
    md = _parse(_plants_to_tables({"plant": dfrd})["plant"])
    assert md.fs_hz == FS and np.allclose(md.frequency_hz, w / (2 * np.pi))
    ss = control.ss([[-1.0]], [[1.0]], [[2.0]], [[0.0]])
    ts = _plants_to_tables({"plant": ss})["plant"]
    assert ts["kind"] == "continuous" and np.allclose(_parse(ts).dcgain(), 2.0)
    with pytest.raises(ProblemError, match=r"plant: expected a SISO StateSpace"):
        _plants_to_tables({"plant": control.ss(-np.eye(2), np.eye(2), np.eye(2), 0)})
    meas = MeasuredResponse([1.0, 2.0], [1.0, 2j], radius=[0.1, 0.2], fs_hz=10.0)
    back = _parse(_plants_to_tables({"plant": meas})["plant"])
    assert np.array_equal(back.H, meas.H) and np.array_equal(back.radius, meas.radius)


def _make_data():
    """problems/data/make_data.py as a module (it is a script, not part of the package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_data", ROOT / "problems/data/make_data.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_generator_is_deterministic():
    # values, not bytes: the regenerated data equal the shipped files to make_data.RTOL (1e-9)
    # of each column's largest magnitude plus one unit in the last printed digit -- another
    # machine's libm/OpenBLAS rounding moves the 11th significant digit of
    # seed000_measured.csv (make_data.RTOL says why 1e-9)
    out = subprocess.run([sys.executable, str(ROOT / "problems/data/make_data.py"), "--check"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_generator_check_tolerates_rounding_and_catches_changes(tmp_path):
    md = _make_data()
    shipped = ("# a comment\nf_hz,re,std\n0,1.0000000000e+00,4.0592e-04\n"
               "12.5,6.0414836532e-06,4.9816e-04\n")
    f = tmp_path / "x.csv"
    f.write_text(shipped)
    assert md.difference(f, shipped) is None
    # rounding: 4 units in the 11th digit of a value 6e-6 of its column (the case of
    # seed000_measured.csv), one unit in the 5th digit of a %.4e column
    assert md.difference(f, shipped.replace("6.0414836532", "6.0414836528")) is None
    assert md.difference(f, shipped.replace("4.9816e-04", "4.9817e-04")) is None
    # a change: 1e-6 of the column, two units in the last digit, the text around the numbers
    assert "column re" in md.difference(f, shipped.replace("1.0000000000e+00", "1.0000010000e+00"))
    assert "column std" in md.difference(f, shipped.replace("4.9816e-04", "4.9818e-04"))
    assert "line 1" in md.difference(f, shipped.replace("a comment", "another"))
    assert "lines" in md.difference(f, shipped + "25,0,0\n")
    arrays = {"H": np.array([1.0 + 1j, 2e-3]), "n": np.array([3])}
    g = tmp_path / "x.npz"
    g.write_bytes(md._npz_bytes(arrays))
    assert md.difference(g, md._npz_bytes({**arrays, "H": arrays["H"] * (1 + 1e-12)})) is None
    assert "H: differs" in md.difference(g, md._npz_bytes({**arrays, "H": arrays["H"] + 1e-6}))
    assert "n:" in md.difference(g, md._npz_bytes({**arrays, "n": np.array([4])}))


def test_generator_help_writes_nothing():
    data = sorted((ROOT / "problems/data").iterdir()) + sorted((ROOT / "tests/data/measured")
                                                                 .iterdir())
    before = [p.stat().st_mtime_ns for p in data]
    out = subprocess.run([sys.executable, str(ROOT / "problems/data/make_data.py"), "--help"],
                         capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.startswith("usage: make_data.py"), out.stderr
    assert "--check" in out.stdout and "wrote" not in out.stdout
    assert [p.stat().st_mtime_ns for p in data] == before
    bad = subprocess.run([sys.executable, str(ROOT / "problems/data/make_data.py"), "--chek"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "usage: make_data.py" in bad.stderr
    assert [p.stat().st_mtime_ns for p in data] == before


def test_generator_writes_only_with_write():
    """make_data.py without --write or --check is a usage error (exit 2) naming both, and
    writes nothing."""
    data = sorted((ROOT / "problems" / "data").glob("*.csv"))
    before = [p.stat().st_mtime_ns for p in data]
    out = subprocess.run([sys.executable, str(ROOT / "problems/data/make_data.py")],
                         capture_output=True, text=True)
    assert out.returncode == 2 and "--check --write is required" in out.stderr, out.stderr
    assert [p.stat().st_mtime_ns for p in data] == before
