"""Measured-data files as labs write them: extra variables, a sampling rate, their own names.

A ``.mat`` file saved from a lab's workspace holds more than the data synth reads (the
sampling rate ``fs``, an operator's notes, the analyser's settings): those are ignored and
named in a note, the sampling rate is checked against the problem's, and every error names
the variable as the file spells it (``txy``, not synth's ``H``).  Records with a constant
input are refused as such, and a ``[plant.fit] band_hz`` reaching past the data is clipped
to the measured band with a note.  The files are written here by :func:`scipy.io.savemat`
(MATLAB v5) and, where h5py is installed, in MATLAB's v7.3 layout
(tests/test_measured_mat73.py's writer).
"""

from __future__ import annotations

import copy
import io
from pathlib import Path

import numpy as np
import pytest
from scipy import io as sio

from synth.errors import ProblemError
from synth.lti import DiscreteTF
from synth.measured import MeasuredResponse, read_frd, read_records
from synth.measured.fit import fit_model
from synth.problem import load_problem, read_toml
from synth.problem.reader import Reader
from synth.problem.sections import parse_fit, parse_plant
from synth.result import Certificate, Design

ROOT = Path(__file__).resolve().parents[1]
FS = 50e3
#: A second-order stage with one sample of delay, sampled at FS (its response is the data).
STAGE = DiscreteTF([0.2, 0.1], [1.0, -0.9, 0.5, 0.0], FS)


def _records(n=4000, seed=0):
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(n)
    return u, 0.5 * u + 0.01 * rng.standard_normal(n)


def _parse(table, tmp_path):
    r = Reader(table, "p.toml", "plant", base_dir=tmp_path)
    return parse_plant(r), r.notes


def _frd(f_hz):
    return STAGE.frequency_response(2 * np.pi * np.asarray(f_hz) / FS)


# -- item: variables synth does not read ----------------------------------------------------

def test_records_mat_with_fs_and_notes_loads_with_a_note(tmp_path):
    u, y = _records()
    sio.savemat(tmp_path / "rec.mat", {"u": u, "y": y, "fs": FS, "notes": "stage B, 3 V",
                                       "operator": "jd"})
    m, notes = _parse({"kind": "records", "file": "rec.mat", "fs_hz": FS,
                       "frequency_samples": 33}, tmp_path)
    src = str(tmp_path / "rec.mat")
    want = (f"{src}: ignored variables notes, operator (not read by synth; it reads u, y and "
            "checks fs)")
    assert m.notes == (want,) and notes == [want]
    # the same records without the extra variables: the same estimate, bit for bit
    sio.savemat(tmp_path / "plain.mat", {"u": u, "y": y})
    plain, plain_notes = _parse({"kind": "records", "file": "plain.mat", "fs_hz": FS,
                                 "frequency_samples": 33}, tmp_path)
    assert plain_notes == [] and np.array_equal(m.H, plain.H)
    assert np.array_equal(m.radius, plain.radius)


def test_frd_mat_of_tfestimate_with_extras(tmp_path):
    f = np.linspace(0.0, 20e3, 41)
    sio.savemat(tmp_path / "tfe.mat", {"f": f, "txy": _frd(f), "Fs": FS,
                                       "cfg": {"window": "hann", "nfft": 80}})
    m = read_frd(tmp_path / "tfe.mat", fs_hz=FS)
    assert np.allclose(m.H, _frd(f), rtol=1e-15, atol=0)
    assert m.notes == (f"{tmp_path / 'tfe.mat'}: ignored variable cfg (not read by synth; it "
                       "reads f, txy and checks Fs)",)


def test_a_continuous_measurement_notes_the_unchecked_rate(tmp_path):
    f = np.linspace(10.0, 2e3, 11)
    sio.savemat(tmp_path / "c.mat", {"f_hz": f, "H": 1.0 / (1 + 1j * f / 500), "fs_hz": FS})
    m = read_frd(tmp_path / "c.mat", fs_hz=None)
    assert m.notes == (f"{tmp_path / 'c.mat'}: fs_hz = 50000 Hz not checked: the measurement "
                       "has no sampling rate here (continuous time, or none given)",)


def test_notes_reach_the_problem_and_the_design_json(tmp_path):
    f = np.linspace(0.0, 25e3, 501)
    sio.savemat(tmp_path / "stage.mat", {"f": f, "txy": _frd(f), "fs": FS, "notes": "lab 3"})
    raw = copy.deepcopy(read_toml(ROOT / "problems" / "compose_measured.toml"))
    raw["plant"]["measured"] = {"kind": "frd", "file": str(tmp_path / "stage.mat")}
    problem = load_problem(raw)
    want = (f"{tmp_path / 'stage.mat'}: ignored variable notes (not read by synth; it reads "
            "f, txy and checks fs)")
    assert problem.notes == (want,)
    d = Design(task=problem.task, method="cvxpy", solver=None, status="optimal",
               objective=None, solve_seconds=0.0, values={}, certificate=Certificate(()),
               problem=problem).to_dict()
    assert d["problem"]["notes"] == [want]


# -- item: the sampling rate of the file ---------------------------------------------------

@pytest.mark.parametrize("name", ["fs", "Fs", "fs_hz"])
def test_a_sampling_rate_other_than_the_problems_is_refused(tmp_path, name):
    u, y = _records()
    sio.savemat(tmp_path / "rec.mat", {"u": u, "y": y, name: 40e3})
    with pytest.raises(ProblemError) as exc:
        _parse({"kind": "records", "file": "rec.mat", "fs_hz": FS, "frequency_samples": 33},
               tmp_path)
    assert str(exc.value) == (
        f"p.toml: plant.file: {tmp_path / 'rec.mat'}: {name}: the file's sampling rate is "
        "40000 Hz, not the problem's fs_hz = 50000 Hz (data measured at another rate, or a "
        "wrong fs_hz)")
    assert isinstance(exc.value, ValueError)


def test_a_matching_rate_to_rounding_is_accepted(tmp_path):
    f = np.linspace(0.0, 20e3, 5)
    # 50e3 (1 + 1e-12): a rate the file stored in single precision would be further off
    sio.savemat(tmp_path / "a.mat", {"f_hz": f, "H": _frd(f), "fs": FS * (1 + 1e-12)})
    assert read_frd(tmp_path / "a.mat", fs_hz=FS).notes == ()


@pytest.mark.parametrize("value, match", [
    (np.array([1.0, 2.0]), r"fs: expected the sampling rate in Hz \(one number\), got shape"),
    (-5.0, r"fs: expected a positive sampling rate in Hz, got -5"),
    (np.nan, r"fs: expected a positive sampling rate in Hz, got nan"),
    ("fast", r"fs: expected the sampling rate in Hz \(one number\)"),
])
def test_a_bad_sampling_rate_is_named(tmp_path, value, match):
    f = np.linspace(0.0, 20e3, 5)
    sio.savemat(tmp_path / "a.mat", {"f_hz": f, "H": _frd(f), "fs": value})
    with pytest.raises(ProblemError, match=match):
        read_frd(tmp_path / "a.mat", fs_hz=FS)


# -- item: errors name the file's own variables ---------------------------------------------

@pytest.mark.parametrize("variables, match", [
    ({"f": np.linspace(0, 20e3, 11), "txy": np.ones(10)},
     r"a\.mat: txy: expected 11 rows \(one per f\), got 10"),
    ({"f": np.array([0.0, 20e3, 10e3]), "txy": np.ones(3)},
     r"a\.mat: f: index 2: expected strictly increasing frequencies"),
    ({"f": np.linspace(0, 30e3, 3), "txy": np.ones(3)},
     r"a\.mat: f: index 2: 30000 Hz is above the Nyquist frequency"),
    ({"f": np.linspace(0, 20e3, 3), "txy": np.ones((3, 2, 2, 2))},
     r"a\.mat: txy: expected shape \(n,\) \(SISO\) or \(n, out, in\)"),
    ({"f": np.ones((3, 2)), "txy": np.ones(3)}, r"a\.mat: f: expected a vector, got shape"),
    ({"f": np.linspace(0, 20e3, 3), "txy": "abc"}, r"a\.mat: txy: expected a numeric array"),
    ({"f": np.linspace(0, 20e3, 3), "f_hz": np.linspace(0, 20e3, 3), "txy": np.ones(3)},
     r"a\.mat: f: give f_hz or f \(both are f_hz\), not both"),
])
def test_mat_errors_name_the_files_variables(tmp_path, variables, match):
    sio.savemat(tmp_path / "a.mat", variables)
    with pytest.raises(ProblemError, match=match):
        read_frd(tmp_path / "a.mat", fs_hz=FS, source="a.mat")


# -- item: a constant input ----------------------------------------------------------------

@pytest.mark.parametrize("suffix", [".mat", ".csv", ".npz"])
def test_a_constant_input_is_named(tmp_path, suffix):
    _, y = _records()
    u = np.full(y.size, 0.75)
    path = tmp_path / f"rec{suffix}"
    if suffix == ".mat":
        sio.savemat(path, {"u": u, "y": y, "fs": FS})
    elif suffix == ".npz":
        np.savez(path, u=u, y=y)
    else:
        rows = (f"{a!r},{b!r}" for a, b in zip(u.tolist(), y.tolist(), strict=True))
        path.write_text("u,y\n" + "\n".join(rows))
    with pytest.raises(ProblemError) as exc:
        _parse({"kind": "records", "file": path.name, "fs_hz": FS, "frequency_samples": 33},
               tmp_path)
    assert str(exc.value) == (f"p.toml: plant.file: input 'u' of {path} is constant (value "
                              "0.75): it excites no frequency")


def test_a_constant_mimo_input_names_its_experiment():
    rng = np.random.default_rng(3)
    u = rng.standard_normal((2, 100, 2))
    u[1, :, 1] = 0.0
    data = io.BytesIO()
    np.savez(data, u=u, y=u)
    with pytest.raises(ProblemError, match=r"input 'u' of r\.npz is constant in experiment 1 "
                                           r"\(u\[1, :, 1\]\) \(value 0\): it excites no"):
        read_records("r.npz", data=data.getvalue())


def test_etfe_says_constant_before_any_spectrum():
    from synth.measured import etfe

    with pytest.raises(ProblemError, match=r"input 0 is constant in experiment 0 \(value 2\): "
                                           "it excites no frequency"):
        etfe(np.full((1, 256, 1), 2.0), np.zeros((1, 256, 1)), fs_hz=FS,
             frequency_samples=33)


# -- item: band_hz clipped to the measured band ----------------------------------------------

def _stage_from(f_lo):
    f = np.concatenate([[f_lo], np.linspace(100.0, 25e3, 250)])
    return MeasuredResponse(f, _frd(f), fs_hz=FS, source="stage.csv")


def test_band_past_the_data_is_clipped_with_a_note():
    m = _stage_from(1.5)
    rf = Reader({"order": 2, "band_hz": [0, 22500]}, "<dict>", "plant.fit")
    opts = parse_fit(rf, m)
    assert opts["band_hz"] == (1.5, 22500.0)
    assert rf.notes == ["plant.fit.band_hz [0, 22500] clipped to the measured band "
                        "[1.5, 22500] Hz of stage.csv"]
    clipped = fit_model(m, **opts)
    given = fit_model(m, order=2, band_hz=(1.5, 22500.0))
    # the same points fitted: the same model, to rounding
    np.testing.assert_allclose(clipped.model.num, given.model.num, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(clipped.model.den, given.model.den, rtol=1e-12, atol=1e-12)
    assert clipped.band_hz == given.band_hz == (1.5, 22500.0)
    # noise-free data of a second-order stage are fitted back at its own order (fit.py)
    assert clipped.fit_error["max"] < 1e-9


def test_a_band_within_the_data_has_no_note():
    rf = Reader({"band_hz": [100, 22500]}, "<dict>", "plant.fit")
    assert parse_fit(rf, _stage_from(1.5))["band_hz"] == (100.0, 22500.0) and rf.notes == []


def test_a_band_outside_the_data_stays_an_error():
    rf = Reader({"band_hz": [30000, 40000]}, "<dict>", "plant.fit")
    with pytest.raises(ProblemError, match=r"plant\.fit\.band_hz: expected a band overlapping "
                                           r"the measured band 1\.5 \.\. 25000 Hz of "
                                           r"stage\.csv, got \[30000, 40000\]"):
        parse_fit(rf, _stage_from(1.5))


def test_a_clipped_band_reaches_the_problem_notes():
    raw = copy.deepcopy(read_toml(ROOT / "problems" / "mrc_lowpass_frd_family.toml"))
    raw["plant"]["fit"] = {"band_hz": [0.0, 30000.0]}
    p = load_problem(raw, source=str(ROOT / "problems" / "mrc_lowpass_frd_family.toml"))
    assert p.spec.plant.fit_options["band_hz"] == (0.0, 25000.0)
    assert len(p.notes) == 1 and p.notes[0].startswith(
        "plant.fit.band_hz [0, 30000] clipped to the measured band [0, 25000] Hz of ")


# -- MATLAB v7.3 (HDF5): the same notes and names -----------------------------------------

def test_mat73_extras_are_named_too(tmp_path, monkeypatch):
    pytest.importorskip("h5py")
    from test_measured_mat73 import write_mat73

    f = np.linspace(0.0, 20e3, 41)
    write_mat73(tmp_path / "v73.mat", {"f": f, "txy": _frd(f), "fs": np.array([FS]),
                                       "notes": "lab 3"})
    m = read_frd(tmp_path / "v73.mat", fs_hz=FS, source="v73.mat")
    assert m.notes == ("v73.mat: ignored variable notes (not read by synth; it reads f, txy "
                       "and checks fs)",)
    # should synth's v7.3 test and scipy's ever disagree, scipy's refusal of a v7.3 file
    # sends it to the same reader
    import synth.measured.matfile as matfile

    monkeypatch.setattr(matfile, "is_mat73", lambda data: False)
    assert read_frd(tmp_path / "v73.mat", fs_hz=FS, source="v73.mat").notes == m.notes
    monkeypatch.undo()
    write_mat73(tmp_path / "bad.mat", {"f": f, "txy": _frd(f)[:-1]})
    with pytest.raises(ProblemError, match=r"bad\.mat: txy: expected 41 rows \(one per f\)"):
        read_frd(tmp_path / "bad.mat", fs_hz=FS, source="bad.mat")
