"""Task mrc_lowpass on measured stages (seed 001: Li, Gu, Yang, Zhu, IEEE T-ASE 2015).

Eq. (12) and (18) with the loop closed on measured data (``_measured`` checks, the
measured points only, worst over each uncertainty disc), designs whose LPs bound q on the
measured points (``[lowpass] bounds_from``), and the shipped problems
problems/mrc_lowpass_measured*.toml on problems/data/seed001_*.csv.  Designs run without
evaluation and (where the FIR is not the point) with ``fir=False``.
"""

from __future__ import annotations

import copy
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import synth
from synth.filters.lowpass import family_response
from synth.tasks.mrc_lowpass.bounds import LoopResponses

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "mrc_lowpass.toml"
MEASURED = ROOT / "problems" / "mrc_lowpass_measured.toml"
DATA = ROOT / "problems" / "data"


def _raw(path=PROBLEM):
    with open(path, "rb") as fh:
        return tomllib.load(fh)


def _with_data(name, **lowpass):
    """problems/mrc_lowpass.toml with ``[plant.measured]`` = problems/data/<name>, no evaluation."""
    raw = _raw()
    raw.pop("evaluation")
    raw["plant"]["measured"] = {"kind": "frd", "file": str(DATA / name)}
    raw["lowpass"].update(lowpass)
    return raw


@pytest.fixture(scope="module")
def model_design():
    raw = _raw()
    raw.pop("evaluation")
    return synth.synthesize(raw, evaluate=False)


@pytest.fixture(scope="module")
def noise_free():
    """The model design certified also on the model's own noise-free samples."""
    return synth.synthesize(_with_data("seed001_model.csv"), evaluate=False)


def test_noise_free_measured_checks_equal_the_model_checks(model_design, noise_free):
    # acceptance: FRD sampled noise-free from the shipped model -> every _measured
    # value equals the model-based value within 1e-3.  The model checks take the maximum on a
    # 16384-point grid, the _measured ones on the 2000 points 12.5..25000 Hz of
    # seed001_model.csv (1e-10-relative CSV digits): measured difference < 1e-6
    cert = noise_free.certificate
    assert noise_free.values["a"] == model_design.values["a"]  # bounds_from = "model"
    names = [c.name for c in cert.checks if c.name.endswith("_measured")]
    assert names == ["stability_eq12_measured", "robust_stability_eq18_measured",
                     "fir_stability_eq12_measured", "fir_robust_stability_eq18_measured"]
    for name in names:
        model = model_design.certificate[name.removesuffix("_measured")]
        assert cert[name].value == pytest.approx(model.value, abs=1e-3), name
        assert cert[name].passed
        w = cert[name].where
        assert (w["band_lo_hz"], w["band_hi_hz"], w["points"]) == (12.5, 25000.0, 2000)
        assert w["largest_gap_hz"] == pytest.approx(12.5) and w["discs"] is False
        assert "nothing claimed between them" in cert[name].description
    # a measured check never replaces a model check
    for c in model_design.certificate.checks:
        assert cert[c.name].value == c.value


def test_noise_free_measured_equals_the_model_on_the_same_points(noise_free):
    # the same quantity point by point: eq. (12) on data (harness small gain of the CRC loop
    # closed on the samples) against LoopResponses' closed form on the model at those points
    st = noise_free.artifacts["setup"]
    mb = st.measured
    v = noise_free.values
    q = family_response(v["a"], v["i"], mb.omega)
    resp = LoopResponses(st.model, st.controller, st.inverse, mb.omega)
    # 1/L_s (the small gain per unit |q|): at low frequency G - 1 -> 0 and the CSV's 10 digits
    # limit the relative accuracy; absolutely it agrees to 1e-9 (measured 3e-12)
    assert np.allclose(1 / mb.ls, 1 / resp.ls, rtol=1e-6, atol=1e-9)
    assert np.max(resp.stability_ratio(q)) == pytest.approx(
        noise_free.certificate["stability_eq12_measured"].value, rel=1e-8)


@pytest.mark.parametrize("lam", [0.1, 1.0])
def test_design_from_noise_free_data_has_the_model_cutoff(lam):
    # acceptance: the design from the data has the cutoff of the model's within 1 %.  The data
    # alone (bounds_from = "measured": L_s and R only on the 2000 measured points; P_ZPET still
    # from the model, which the data's plant cannot give without a fit).  lam = 0.1: the
    # roll-off binds (a = 0.225025, 9663.36 Hz); lam = 1: the robust bound (18) binds at
    # Nyquist, which the data contain (a = 0.22181, tests/test_mrc_lowpass.py)
    model_raw = _raw()
    model_raw.pop("evaluation")
    model_raw["lowpass"]["lambda"] = lam
    ref = synth.synthesize(model_raw, evaluate=False, fir=False)
    d = synth.synthesize(_with_data("seed001_model.csv", bounds_from="measured", **{"lambda": lam}),
                         evaluate=False, fir=False)
    assert d.status == "optimal" and d.certificate.passed
    assert d.values["cutoff_hz"] == pytest.approx(ref.values["cutoff_hz"], rel=1e-2)
    assert d.values["cutoff_hz"] == pytest.approx(ref.values["cutoff_hz"], rel=1e-6)  # measured
    row = d.values["per_order"][0]
    assert row["binding"] == ("rolloff" if lam < 1 else "robust_measured")
    assert d.values["measured"]["bounds_from"] == "measured"


def test_frd_only_design_runs_on_the_measured_points():
    # kind = "frd" (no model): P_ZPET (eq. 5) is the ZPETC of a rational fit of the data
    # (synth.plant.design_model: noise-free data of the model give it back at order 4), and
    # the whole design and certificate run on the measured points
    raw = _raw()
    raw.pop("evaluation")
    raw["plant"] = {"kind": "frd", "file": str(DATA / "seed001_model.csv"), "fs_hz": 50e3}
    d = synth.synthesize(raw, evaluate=False, fir=False)
    ref = synth.synthesize(_no_eval(), evaluate=False, fir=False)
    assert d.values["model_fit"]["order"] == 4 and d.values["model_fit"]["delay"] == 1
    # the cutoff of a design on the data alone: within 1 % of the model's (issue acceptance)
    assert d.values["cutoff_hz"] == pytest.approx(ref.values["cutoff_hz"], rel=1e-2)
    names = [c.name for c in d.certificate.checks]
    assert names == ["baseline_stability", "rolloff_eq21", "stability_eq12_measured",
                     "robust_stability_eq18_measured"]
    assert d.certificate.passed


def _no_eval():
    raw = _raw()
    raw.pop("evaluation")
    return raw


def test_unmodelled_mode_fails_the_measured_check_and_the_cli_exits_1():
    # acceptance: the data's mode at 20 kHz (problems/data/make_data.py: zeta = 0.01, +10 dB)
    # is missing from eq. (22): the model checks pass, stability_eq12_measured fails there
    # (1.348 at 19962.5 Hz with the 3-std discs of the problem file), `synth design` exits 1
    d = synth.synthesize(MEASURED, evaluate=False)
    cert = d.certificate
    assert all(c.passed for c in cert.checks if not c.name.endswith("_measured"))
    bad = cert["stability_eq12_measured"]
    assert not bad.passed and bad.value == pytest.approx(1.348, abs=1e-3)
    assert 19800.0 <= bad.worst_frequency_hz <= 20000.0
    out = subprocess.run([sys.executable, "-m", "synth.cli", "design", str(MEASURED)],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 1, out.stderr
    # the CLI prints the value with 6 digits: the same to 1e-5 (not its text: another
    # process's rounding may carry the 6th digit across a rounding boundary)
    printed = re.search(r"stability_eq12_measured: (\S+) <=", out.stdout)
    assert printed and float(printed[1]) == pytest.approx(bad.value, rel=1e-5), out.stdout
    assert "worst at 19962.5 Hz" in out.stdout and "FAILED" in out.stdout


def test_design_from_the_measured_stage_is_certified_on_the_data():
    # acceptance: "a design made from the data for that stage is certified on the data":
    # problems/mrc_lowpass_measured_design.toml (bounds_from = "both"); the robust bound on
    # the data binds at the mode and the cutoff falls from 9663 Hz to 8899 Hz
    d = synth.synthesize(ROOT / "problems" / "mrc_lowpass_measured_design.toml",
                         evaluate=False, fir=False)
    assert d.status == "optimal" and d.certificate.passed
    assert d.values["cutoff_hz"] == pytest.approx(8898.95, abs=0.05)
    row = d.values["per_order"][0]
    assert row["binding"] == "robust_measured"
    assert 19800.0 <= row["binding_hz"] <= 20000.0


def test_disc_worst_case_against_a_hand_computation():
    # acceptance: with discs the margin is smaller than without, by the disc's image where it
    # binds.  Eq. (12) on data is |q| |Gamma(P)|, Gamma = (P P_ZPET - z^-m)/(1 + P C): a
    # Moebius map of P, so over |P - P_hat| <= r its maximum is attained on the boundary
    # circle; brute force over 20000 boundary points, and to first order
    # |q| (|Gamma(P_hat)| + |dGamma/dP| r), dGamma/dP = (P_ZPET + C z^-m)/(1 + P C)^2
    raw = _with_data("seed001_measured.csv")
    nominal = synth.synthesize(raw, evaluate=False, fir=False)
    raw["plant"]["measured"]["sigmas"] = 3.0
    discs = synth.synthesize(raw, evaluate=False, fir=False)
    c0 = nominal.certificate["stability_eq12_measured"]
    c3 = discs.certificate["stability_eq12_measured"]
    assert c3.value > c0.value and c3.where["discs"]
    st = discs.artifacts["setup"]
    v = discs.values
    k = int(np.flatnonzero(st.measured.frequency_hz == c3.worst_frequency_hz)[0])
    w, P, r = st.measured.omega[k], st.measured.H[k], st.measured.radius[k]
    z = np.exp(1j * w)
    E = complex(st.inverse.frequency_response(np.array([w]))[0])
    C = complex(st.controller.frequency_response(np.array([w]))[0])
    q = abs(family_response(v["a"], v["i"], np.array([w]))[0])
    edge = P + r * np.exp(2j * np.pi * np.arange(20000) / 20000)
    brute = q * np.max(np.abs((edge * E - z ** -st.m) / (1 + edge * C)))
    assert c3.value == pytest.approx(brute, rel=1e-7)
    nom = q * abs((P * E - z ** -st.m) / (1 + P * C))
    first = nom + q * abs((E + C * z ** -st.m) / (1 + P * C) ** 2) * r
    assert c3.value - nom == pytest.approx(first - nom, rel=1e-2)


def test_bounds_from_needs_what_it_names():
    raw = _no_eval()
    raw["lowpass"]["bounds_from"] = "measured"
    with pytest.raises(synth.ProblemError, match="bounds_from: expected \"model\" for a plant "
                                                  "without a measurement"):
        synth.load_problem(raw)
    raw["lowpass"]["bounds_from"] = "data"
    with pytest.raises(synth.ProblemError, match="bounds_from: expected one of"):
        synth.load_problem(raw)
    raw = copy.deepcopy(raw)
    raw["plant"] = {"kind": "frd", "file": str(DATA / "seed001_model.csv"), "fs_hz": 50e3}
    raw["lowpass"]["bounds_from"] = "both"
    with pytest.raises(synth.ProblemError, match="bounds_from: expected \"measured\" for a "
                                                  "plant given only by its measurement"):
        synth.load_problem(raw)
