"""Task ``vfd`` on measured stages: the ``_measured`` certificates, the margin
constraint on the measured loop, the unmodelled mode, uncertainty discs.

Sources: seed 000 eq. (21) (the small-gain condition ``|F z^-N (1 - kc z^m C_i T)| < 1``,
docs/references.md); the data of problems/data/ (problems/data/make_data.py: seed 000's
model written with 11 significant digits, and the measured-style set with a zeta = 0.01 mode
at 19 kHz, a 0.35-sample delay and H1 noise with its std column); the disc algebra of
docs/design-notes.md "Measured stages" (the image of a disc under a Moebius map).
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from synth import load_problem, synthesize
from synth.certify.measured_checks import small_gain_on_data
from synth.filters import farrow
from synth.measured import MeasuredResponse, read_frd
from synth.plant import ModelWithMeasurement
from synth.problem import read_toml
from synth.tasks import get_task
from synth.tasks.vfd.schemes import scheme_filter

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "problems" / "data"
PAPER = ROOT / "problems" / "fractional_rc.toml"
WIDE = ROOT / "problems" / "fractional_rc_wideband.toml"
MEASURED = ROOT / "problems" / "fractional_rc_measured.toml"
FS = 50e3
vfd = get_task("vfd")


def _with_measurement(spec, measurement):
    return dataclasses.replace(spec, plant=ModelWithMeasurement(spec.plant, measurement),
                               evaluation=None)


def _checks(cert):
    return {c.name: c for c in cert.checks}


@pytest.fixture(scope="module")
def paper_spec():
    return dataclasses.replace(load_problem(PAPER).spec, evaluation=None)


@pytest.fixture(scope="module")
def paper_values(paper_spec):
    # the seed's unconstrained WLS optimum (closed form; F does not depend on the plant)
    return vfd.design(vfd.setup(paper_spec), method="closed_form").values


# -- noise-free data: every _measured value is the model's -----------------------------------

def test_noise_free_measured_checks_equal_the_model(paper_spec, paper_values):
    # seed000_model.csv: the model on 2001 points 0..25 kHz, 12.5 Hz apart.  The _measured
    # check takes its maximum on those points, the model check on the 801-point verification
    # grid (31.25 Hz apart): the maxima of these smooth functions agree to ~1e-5; 1e-3 is
    # the acceptance tolerance.
    spec = _with_measurement(paper_spec, read_frd(DATA / "seed000_model.csv", fs_hz=FS))
    st = vfd.setup(spec)
    checks = _checks(vfd.certificate(st, paper_values))
    for name in ("small_gain_FDFRC", "small_gain_LIFRC", "small_gain_RC"):
        model, measured = checks[name], checks[name + "_measured"]
        assert measured.value == pytest.approx(model.value, abs=1e-3), name
        assert measured.passed and model.passed
    # point by point on the measured grid the loop factor is the model's (11-digit rounding
    # of the data through the loop: 1e-8)
    np.testing.assert_allclose(st.measured.nominal, st.loop_factor(st.measured.omega),
                               atol=1e-8)


def test_noise_free_margin_design_agrees_with_the_model_design():
    # fractional_rc_wideband.toml imposes eq. (21) with margin 0.12; with the noise-free
    # measurement the constraint is imposed on the measured points too.  G itself is badly
    # conditioned (monomial basis in d, entries ~6.6e3), so the designs are compared by F
    # on the verification grid (1e-3: the measured points lie between the verification
    # grid's, where the constrained optimum may differ by the grid's discretisation) and by
    # the WLS objective (1e-5 relative).
    spec0 = dataclasses.replace(load_problem(WIDE).spec, evaluation=None)
    spec1 = _with_measurement(spec0, read_frd(DATA / "seed000_model.csv", fs_hz=FS))
    sols, certs = [], []
    for spec in (spec0, spec1):
        st = vfd.setup(spec)
        sols.append(vfd.design(st))
        certs.append(_checks(vfd.certificate(st, sols[-1].values)))
    assert [s.status for s in sols] == ["optimal", "optimal"]
    assert sols[1].values["constrained_on_measurement"].endswith("seed000_model.csv")
    omv, dv = farrow.verification_grids(spec0.filter)
    f0, f1 = (farrow.vfd_response(np.asarray(s.values["G"]), spec0.filter.n1, omv, dv)
              for s in sols)
    assert np.abs(f0 - f1).max() < 1e-3
    assert sols[1].objective == pytest.approx(sols[0].objective, rel=1e-5)
    for name in ("small_gain_FDFRC", "small_gain_margin"):
        assert certs[1][name + "_measured"].value == pytest.approx(certs[1][name].value,
                                                                   abs=1e-3)
    assert all(c.passed for c in certs[1].values())


# -- the loop on data is the harness's small gain on data ------------------------------------

def test_measured_small_gain_is_the_harness_on_data(paper_spec, paper_values):
    # eq. (21) on data factorises as |F| times the loop factor closed on the data (F does not
    # depend on the plant); the whole FDFRC loop at 1100 Hz through
    # synth.certify.measured_checks.small_gain_on_data gives the same numbers, discs included
    # (1e-9).
    m = read_frd(DATA / "seed000_measured.csv", fs_hz=FS)
    st = vfd.setup(_with_measurement(paper_spec, m))
    filt = scheme_filter("FDFRC", FS / 1100.0, q_taps=paper_spec.q_taps,
                         G=np.asarray(paper_values["G"]), n1_vfd=paper_values["n1"])
    keep = m.frequency_hz > 0
    out = small_gain_on_data(st.plugin_loop(filt), m.omega[keep], m.H[keep], m.radius[keep])
    mine = st.measured_small_gain(filt.response(st.measured.omega))
    np.testing.assert_allclose(mine.nominal, out.nominal, rtol=1e-9)
    np.testing.assert_allclose(mine.worst, out.worst, rtol=1e-9)



def test_certificate_from_stored_values_equals_the_one_after_the_design(paper_spec):
    # Setup.fdfrc_measured_worst keeps the design's FDFRC eq. (21) on data for the certificate;
    # a setup that never designed (synth check: values read back from JSON, a list G) must
    # give the same checks bit for bit, and the design's small_gain_max_measured is the
    # value of small_gain_FDFRC_measured (the same array; an invariant, tolerance 0).
    m = read_frd(DATA / "seed000_measured.csv", fs_hz=FS)
    spec = _with_measurement(paper_spec, m)
    st = vfd.setup(spec)
    values = vfd.design(st, method="closed_form").values
    after_design = _checks(vfd.certificate(st, values))
    stored = {**values, "G": np.asarray(values["G"]).tolist()}
    fresh = _checks(vfd.certificate(vfd.setup(spec), stored))
    assert fresh == after_design
    assert after_design["small_gain_FDFRC_measured"].value == values["small_gain_max_measured"]
    kept = st.fdfrc_measured_worst(values["G"], values["n1"])
    assert st.fdfrc_measured_worst(stored["G"], values["n1"]) is kept  # the same G: kept
    other = 0.5 * np.asarray(values["G"])  # another G: computed, not the design's result
    half = st.fdfrc_measured_worst(other, values["n1"])[0]
    assert half.value == 0.5 * kept[0].value and half.index == kept[0].index

# -- the unmodelled mode -----------------------------------------------------------------------

def test_unmodelled_mode_fails_the_measured_check_and_the_cli_exits_1():
    # problems/fractional_rc_measured.toml: F(z,d) unity to 0.9 pi with |F| <= 1.  The model's
    # loop factor |1 - kc z^m C_i T| stays below 1 (0.978 at 19.7 kHz), so every model check
    # passes; closed on the measurement it exceeds 1 at the unmodelled mode (19 kHz, data
    # generator), and small_gain_FDFRC_measured fails there (1.0010 at 19262.5 Hz, d = 0).
    proc = subprocess.run([sys.executable, "-m", "synth.cli", "design", str(MEASURED)],
                          capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    lines = {ln.split(":")[0].strip(): ln for ln in proc.stdout.splitlines() if ":" in ln}
    fdfrc = lines["small_gain_FDFRC_measured"]
    assert "FAILED" in fdfrc and "worst at 19262.5 Hz" in fdfrc
    for name in ("baseline_stability", "small_gain_FDFRC", "small_gain_LIFRC",
                 "small_gain_RC", "kc_range", "max_gain", "small_gain_RC_measured",
                 "small_gain_LIFRC_measured"):
        assert lines[name].endswith(" ok"), lines[name]


def test_design_from_the_data_is_certified_on_the_data():
    # The same problem with small_gain_margin = 0.01: eq. (21) is imposed on the measured loop
    # (worst over each disc) at the measured frequencies besides the model's grid, and the
    # design passes every check, the measured FDFRC one at 1 - 0.01 (GAIN_TOL = 1e-6).
    d = synthesize(load_problem(MEASURED), small_gain_margin=0.01, evaluate=False)
    assert d.status == "optimal"
    checks = _checks(d.certificate)
    assert d.certificate.passed, [c.name for c in d.certificate.checks if not c.passed]
    c = checks["small_gain_FDFRC_measured"]
    assert c.value <= 0.99 + 1e-6
    assert c.worst_frequency_hz == pytest.approx(19262.5)
    assert c.where["measured_band_lo_hz"] == 0.0 and c.where["measured_band_hi_hz"] == 25e3
    assert c.where["measured_largest_gap_hz"] == 12.5
    assert "nothing claimed between the measured points" in c.description
    assert checks["small_gain_margin_measured"].passed
    assert d.values["small_gain_max_measured"] == pytest.approx(c.value, abs=1e-12)


# -- uncertainty discs against a hand computation --------------------------------------------

def test_disc_margin_against_a_hand_computation(paper_spec, paper_values):
    # One-std discs of seed000_measured.csv against the same data without radii.  Where the
    # FDFRC check binds (14587.5 Hz, d = 0 for the paper's F), the margin shrinks by
    # |F| |kc z^m C_i| r_T, r_T the radius of T's disc: with w = 1 + C G over the disc
    # |G - G_hat| <= r (centre w0 = 1 + C G_hat, radius rho = |C| r), 1/w covers the disc of
    # radius rho/(|w0|^2 - rho^2), and T = 1 - 1/w.  Hand formula and the certificate agree
    # to 1e-12; a brute-force sweep of the disc's boundary (20001 points) to 1e-9.
    m = read_frd(DATA / "seed000_measured.csv", fs_hz=FS)
    bare = MeasuredResponse(m.frequency_hz, m.H, None, fs_hz=FS, source=m.source)
    st_d, st_0 = (vfd.setup(_with_measurement(paper_spec, x)) for x in (m, bare))
    c_d = _checks(vfd.certificate(st_d, paper_values))["small_gain_FDFRC_measured"]
    c_0 = _checks(vfd.certificate(st_0, paper_values))["small_gain_FDFRC_measured"]
    assert c_d.margin < c_0.margin
    assert c_d.worst_frequency_hz == c_0.worst_frequency_hz == pytest.approx(14587.5)
    assert c_d.where["d"] == c_0.where["d"] == 0.0
    # the hand computation at the binding point
    k = int(np.flatnonzero(m.frequency_hz == c_d.worst_frequency_hz)[0])
    w, g, r = m.omega[k], m.H[k], m.radius[k]
    z = np.exp(1j * w)
    spec = paper_spec
    C = spec.kp + spec.ki / FS / (z - 1.0)
    led = st_d.inverse.led_response(w)                      # z^m C_i
    f_abs = abs(farrow.vfd_response(np.asarray(paper_values["G"]), paper_values["n1"], [w],
                                 [0.0])[0, 0])
    w0, rho = 1.0 + C * g, abs(C) * r
    q = abs(w0) ** 2 - rho ** 2
    c_t, r_t = 1.0 - np.conj(w0) / q, rho / q                 # T's disc
    t_hat = C * g / (1.0 + C * g)
    nominal = f_abs * abs(1.0 - spec.kc * led * t_hat)
    worst = f_abs * (abs(1.0 - spec.kc * led * c_t) + abs(spec.kc * led) * r_t)
    assert c_0.value == pytest.approx(nominal, abs=1e-12)
    assert c_d.value == pytest.approx(worst, abs=1e-12)
    # the margin shrinks by the disc's radius term |F| |kc z^m C_i| r_T, plus the shift of
    # the image's centre (second order in rho: here 1.7e-5 of the radius term)
    radius_term = f_abs * abs(spec.kc * led) * r_t
    assert c_0.margin - c_d.margin == pytest.approx(radius_term, rel=1e-4)
    assert radius_term == pytest.approx(7.4726e-5, rel=1e-4)
    # brute force: the largest |F (1 - kc z^m C_i T(G))| on the disc's boundary
    theta = np.linspace(0.0, 2 * np.pi, 20001)
    gb = g + r * np.exp(1j * theta)
    brute = f_abs * np.abs(1.0 - spec.kc * led * C * gb / (1.0 + C * gb)).max()
    assert c_d.value == pytest.approx(brute, abs=1e-9)


# -- a stage known only by its measurement -----------------------------------------------------

def test_frd_only_plant_is_designed_on_a_fit_and_certified_on_the_data():
    # The ZPETC inverse of seed 000 eq. (17-18) needs polynomials: for a stage known only by
    # its data it is the ZPETC of a rational fit (synth.plant.design_model; noise-free data of
    # eq. (26) come back at order 5, delay 1), and the certificate is the data's
    raw = read_toml(PAPER)
    raw["plant"] = {"kind": "frd", "fs_hz": FS, "file": str(DATA / "seed000_model.csv")}
    raw.pop("evaluation")
    d = synthesize(load_problem(raw), method="closed_form")
    fit = d.values["model_fit"]
    assert (fit["order"], fit["delay"]) == (5, 1) and fit["fit_error"]["max"] < 1e-6
    ref = synthesize(load_problem(PAPER), method="closed_form", evaluate=False)
    cert = {c.name: c.value for c in d.certificate.checks}
    model_cert = {c.name: c.value for c in ref.certificate.checks}
    # on noise-free data the data's FDFRC small gain is the model's (issue acceptance: 1e-3)
    assert cert["small_gain_FDFRC_measured"] == pytest.approx(model_cert["small_gain_FDFRC"],
                                                              abs=1e-3)
    assert d.certificate.passed


def test_shipped_data_only_stage_is_certified_on_the_data_and_on_its_fit(killed_batch):
    # problems/fractional_rc_frd.toml: the measurement with the 19 kHz mode and no model;
    # the ZPETC is a fit of the data below 0.9 fs/2 ([plant.fit] band_hz), eq. (21) imposed
    # with small_gain_margin = 0.04 on the measured loop (worst over the one-std discs)
    from conftest import stored_designs

    d = stored_designs(killed_batch["out"])["fractional_rc_frd"]
    assert d["status"] == "optimal" and d["certificate"]["passed"]
    fit = d["design"]["model_fit"]
    assert fit["band_hz"] == [0.0, 22500.0] and fit["criterion"] == "bic"
    assert fit["order"] > 5            # more than eq. (26)'s 5 poles: the mode, the delay
    checks = {c["name"]: c for c in d["certificate"]["checks"]}
    c = checks["small_gain_FDFRC_measured"]
    assert c["value"] <= 0.96 + 1e-6 and c["grid_points"] == 2000 * 161
    # the fit's own eq. (21), over the continuum, proven
    assert checks["small_gain_FDFRC"]["coverage"] == "continuum"
    assert checks["small_gain_FDFRC"]["proven"] and checks["small_gain_FDFRC"]["passed"]


def test_without_a_measurement_nothing_changes(paper_spec, paper_values):
    # a problem without measurements has no _measured check and no new design values
    st = vfd.setup(paper_spec)
    assert st.measured is None
    names = [c.name for c in vfd.certificate(st, paper_values).checks]
    assert not any(n.endswith("_measured") for n in names)
    assert "small_gain_max_measured" not in paper_values
