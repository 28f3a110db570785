"""Task continuous_rc on measured stages (measured stages; seed 003: Eielsen, Gravdahl, Leang).

Data: problems/data/seed003_model.csv (the model of problems/continuous_rc.toml sampled
noise-free, 1500 log points 1 Hz - 50 kHz), seed003_measured.csv (+ a mode at 5.2 kHz, a
3.5 us delay, noise with std) and seed003_mode2k_measured.csv (the same with the mode at
2 kHz, inside the RC's band); all from problems/data/make_data.py.  Designs use the
closed-form inner method (the dense k_T search, which agrees with the SOCP to ~1e-9 in k_T,
tests/test_continuous_rc.py) to keep the suite cheap.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import synth
from synth.cli import main as cli
from synth.lti import ContinuousTF, butterworth
from synth.measured import MeasuredResponse, read_frd
from synth.problem import load_problem, read_toml
from synth.tasks.continuous_rc import setup
from synth.tasks.continuous_rc.damping import controller_chain, loop_responses, rhp_count
from synth.tasks.continuous_rc.evaluate import evaluate
from synth.tasks.continuous_rc.measured import measured_checks
from synth.tasks.continuous_rc.rcfit import r_tf

ROOT = Path(__file__).resolve().parents[1] / "problems"
DATA = ROOT / "data"
MEASURED_FILE = ROOT / "continuous_rc_measured.toml"   # model + [plant.measured] (2 kHz mode)
FRD_FILE = ROOT / "continuous_rc_frd.toml"             # kind = "frd" (2 kHz mode), no model


def _with_measurement(csv: str, **extra) -> dict:
    raw = read_toml(MEASURED_FILE)
    raw["plant"]["measured"] = {"kind": "frd", "file": str(DATA / csv), **extra}
    return raw


def _from_data(csv: str, **extra) -> dict:
    raw = read_toml(FRD_FILE)
    raw["plant"] = {"kind": "frd", "file": str(DATA / csv), **extra}
    return raw


def _rich(raw: dict) -> dict:
    # the rich R and one wider omega_Q (2.3 kHz: continuous_rc.toml's widest kept J_T*)
    raw["rc"]["rich_R"] = True
    raw["rc"]["q_cutoff_sweep_hz"] = [2300.0]
    return raw


@functools.cache
def _design(which: str):
    raw = {"model+model_csv": lambda: _rich(_with_measurement("seed003_model.csv")),
           "data:model_csv": lambda: _rich(_from_data("seed003_model.csv")),
           "model+measured_csv": lambda: _with_measurement("seed003_measured.csv", sigmas=3.0),
           "shipped:measured": lambda: MEASURED_FILE,
           "shipped:frd": lambda: FRD_FILE}[which]()
    return synth.synthesize(raw, method="closed_form", evaluate=False)


def _split(cert):
    model = {c.name: c for c in cert.checks if not c.name.endswith("_measured")}
    data = {c.name: c for c in cert.checks if c.name.endswith("_measured")}
    return model, data


# --- acceptance: noise-free data sampled from the model -------------------------------------

def test_noise_free_measured_checks_equal_the_model_checks():
    # measured-stage acceptance: FRD sampled noise-free from the shipped model -> every _measured
    # value equals the model-based value within 1e-3.  The model checks run on 6393 log
    # points 0.1 Hz - 50 kHz, the data on its 1500 points 1 Hz - 50 kHz (differences seen:
    # <= 6.1e-5 without the rich R, the grids' sampling of the same peaks).
    d = _design("model+model_csv")
    model, data = _split(d.certificate)
    twins = [n for n in data if n.removesuffix("_measured") in model]
    assert set(twins) == {"damping_robust_stability_measured", "rc_stability_measured",
                          "rc_robust_stability_measured", "rich_rc_robust_stability_measured",
                          "rich_wide_q_rc_robust_stability_measured"}
    for name in twins:
        assert data[name].value == pytest.approx(model[name.removesuffix("_measured")].value,
                                                 abs=1e-3), name
    # the pole check has no twin on data: the winding count stands in (0 = no RHP pole)
    assert data["damping_nyquist_measured"].value == pytest.approx(0.0, abs=0.01)
    assert d.certificate.passed


def test_design_from_noise_free_data_matches_the_model_design():
    # measured-stage acceptance: k_i, omega_c within 1 % of the model-based design,
    # itself within 1 % of seed 003 Table 2 (PI: k_i = 8380, f_c = 744 Hz)
    ref, dat = _design("model+model_csv"), _design("data:model_csv")
    for key in ("k_i", "omega_c_rad_s"):
        assert dat.values[key] == pytest.approx(ref.values[key], rel=0.01), key
    assert dat.values["k_i"] == pytest.approx(8380.0, rel=0.01)
    assert dat.values["omega_c_rad_s"] == pytest.approx(2 * np.pi * 744.0, rel=0.01)
    # the W_T fit of eq. (22) on the measured points: same k_T, omega_T to 1e-3, J_T to 1e-4
    assert dat.values["k_T"] == pytest.approx(ref.values["k_T"], rel=1e-3)
    assert dat.values["omega_T_rad_s"] == pytest.approx(ref.values["omega_T_rad_s"], rel=1e-3)
    assert dat.values["J_T"] == pytest.approx(ref.values["J_T"], abs=1e-4)
    # the rich R (one SOCP on the measured points) and the omega_Q sweep: the same designs
    assert dat.values["rich_R"]["J_T"] == pytest.approx(ref.values["rich_R"]["J_T"], abs=1e-3)
    assert dat.values["rich_wider_q"]["q_cutoff_hz"] == ref.values["rich_wider_q"]["q_cutoff_hz"]
    assert dat.values["closed_loop_max_pole_real"] is None            # no poles without a model
    assert dat.values["closed_loop_rhp_count"] == pytest.approx(0.0, abs=0.01)
    assert dat.values["designed_on"]["points"] == 1500
    # certified on the data only, all checks named _measured
    model, data = _split(dat.certificate)
    assert not model and dat.certificate.passed
    assert data["rc_robust_stability_measured"].value == pytest.approx(dat.values["J_T"],
                                                                       abs=1e-9)


# --- acceptance: an unmodelled mode ---------------------------------------------------------

def test_shipped_measured_problem_fails_at_the_unmodelled_mode():
    # the model checks pass; rc_robust_stability_measured (eq. 14) fails at the 2 kHz mode
    d = _design("shipped:measured")
    model, data = _split(d.certificate)
    assert all(c.passed for c in model.values())
    bad = [c for c in data.values() if not c.passed]
    assert [c.name for c in bad] == ["rc_robust_stability_measured"]
    assert bad[0].worst_frequency_hz == pytest.approx(2000.0, rel=0.01)   # the mode
    assert bad[0].value > 1.1                                             # 1.146 seen
    assert "largest gap 359.6 Hz" in bad[0].description
    assert "1-50000 Hz" in bad[0].description


def test_cli_design_exits_1_naming_the_check_and_frequency():
    res = CliRunner().invoke(cli, ["design", str(MEASURED_FILE), "--method", "closed_form",
                                   "--no-evaluate"])
    assert res.exit_code == 1, res.output
    line = next(x for x in res.output.splitlines() if "rc_robust_stability_measured" in x)
    assert "FAILED" in line and "worst at 1999.3 Hz" in line
    assert "rc_robust_stability: " in res.output and "FAILED" not in next(
        x for x in res.output.splitlines() if x.strip().startswith("rc_robust_stability:"))


def test_the_5k2_mode_of_seed003_measured_does_not_violate_a_bound():
    # why the shipped problem uses the 2 kHz variant: at 5.2 kHz the loop has rolled off
    # (|Q| ~ (2/5.2)^6, |L| ~ 1e-6), so the 5.2 kHz mode changes eq. (14) by < 0.03 there;
    # the data's worst point stays at the RC's band (~1.6 kHz, delay and noise), margin ~0.09
    d = _design("model+measured_csv")
    _, data = _split(d.certificate)
    assert d.certificate.passed
    c = data["rc_robust_stability_measured"]
    assert 0.05 < c.margin < 0.1 and 1000.0 < c.worst_frequency_hz < 2100.0


def test_design_from_the_data_with_the_mode_is_certified_on_the_data():
    # acceptance for measured stages: a design made from the data for that stage is certified on it
    d = _design("shipped:frd")
    assert d.status == "optimal" and d.certificate.passed
    model, data = _split(d.certificate)
    assert not model
    assert data["rc_robust_stability_measured"].margin > 0.05      # 0.072 seen (3-std discs)
    # it differs from the model design: the mode costs k_T (0.20 vs 0.375)
    assert d.values["k_T"] < 0.8 * _design("shipped:measured").values["k_T"]


# --- acceptance: discs against a hand computation -------------------------------------------

def _one_point_checks(radius):
    spec = load_problem(MEASURED_FILE).spec
    v = _design("shipped:measured").values
    f = np.array([596.8, 1448.8])                                   # eq. (14), (10) worst
    g = spec.plant.frequency_response(2 * np.pi * f)
    m = MeasuredResponse(f, g, None if radius is None else np.full(2, radius))
    return spec, v, m, {c.name: c for c in measured_checks(spec, v, m)}


def test_disc_margin_against_hand_computation():
    r = 2e-3
    spec, v, m, nom = _one_point_checks(None)
    _, _, _, disc = _one_point_checks(r)
    w = m.omega
    k = controller_chain(spec.law, spec.kp, v["k_i"], spec.filter_order, v["omega_c_rad_s"], w)
    # by hand: 1 + K G ranges over the disc (1 + K g, |K| r); 1/(1 + K G) over the disc of
    # centre conj(w0)/(|w0|^2 - rho^2), radius rho/(|w0|^2 - rho^2); T = 1 - 1/(1 + K G)
    w0, rho = 1 + k * m.H, np.abs(k) * r
    den = np.abs(w0) ** 2 - rho**2
    c_t, r_t = 1 - np.conj(w0) / den, rho / den
    w_g = np.abs(spec.uncertainty.response(w))
    q = butterworth(spec.q_order, v["omega_Q_rad_s"]).frequency_response(w)
    R = r_tf(v["k_T"], v["omega_T_rad_s"], spec.q_order, v["omega_Q_rad_s"]).frequency_response(w)
    eq21 = w_g * (np.abs(c_t) + r_t)
    eq10 = np.abs(q - c_t * R) + np.abs(R) * r_t
    assert disc["damping_robust_stability_measured"].value == pytest.approx(eq21.max(), rel=1e-12)
    assert disc["rc_stability_measured"].value == pytest.approx(eq10.max(), rel=1e-12)
    # the margin shrinks by the disc's contribution where it binds (eq. 10 at 1448.8 Hz):
    # |Q - c_T R| + |R| r_T against |Q - T R|, to first order |R| r_T
    i = int(np.argmax(eq10))
    t_hat, _ = loop_responses(m, spec.law, spec.kp, v["k_i"], spec.filter_order,
                              v["omega_c_rad_s"], w)
    shrink = nom["rc_stability_measured"].margin - disc["rc_stability_measured"].margin
    assert shrink == pytest.approx(eq10[i] - np.abs(q - t_hat * R)[i], rel=1e-9)
    assert shrink == pytest.approx(np.abs(R[i]) * r_t[i], rel=0.05)
    assert shrink > 0
    # brute force over the circle |Delta| = 1 (the maxima of subharmonic functions of G lie
    # on it): eq. 21 and 10 attain the hand values, eq. (14)'s reported value bounds it
    phi = np.linspace(0, 2 * np.pi, 20001)
    gg = m.H[:, None] + r * np.exp(1j * phi)[None, :]
    tt = k[:, None] * gg / (1 + k[:, None] * gg)
    b10 = np.abs(q[:, None] - tt * R[:, None])
    b14 = b10 + np.abs(tt * np.abs((1 - tt) * spec.uncertainty.response(w)[:, None])
                       * R[:, None])
    assert b10.max() == pytest.approx(eq10.max(), rel=1e-6)
    assert (w_g[:, None] * np.abs(tt)).max() == pytest.approx(eq21.max(), rel=1e-6)
    c14 = disc["rc_robust_stability_measured"].value
    assert b14.max() <= c14 <= b14.max() + 2 * r_t.max() * np.abs(R).max() + 1e-12


# --- the Nyquist count ----------------------------------------------------------------------

def test_rhp_count_sees_an_unstable_law():
    # Fig. 9's unstable region: PI with k_i = 8380 and a 100 Hz filter cutoff -- the model's
    # closed-loop poles and the count on the noise-free data agree (2 RHP poles)
    m = read_frd(DATA / "seed003_model.csv", fs_hz=None)
    spec = load_problem(MEASURED_FILE).spec
    from synth.tasks.continuous_rc.damping import closed_loop_poles

    for fc, z in ((744.0, 0), (100.0, 2)):
        poles = closed_loop_poles(spec.plant, "PI", 1.0, 8380.0, 2, 2 * np.pi * fc)
        assert int(np.sum(poles.real > 0)) == z
        assert rhp_count(m, "PI", 1.0, 8380.0, 2, 2 * np.pi * fc) == pytest.approx(z, abs=0.02)
    # a disc reaching the critical point: the data cannot decide
    wide = MeasuredResponse(m.frequency_hz, m.H, np.full(len(m), 1.0))
    assert rhp_count(wide, "PI", 1.0, 8380.0, 2, 2 * np.pi * 744.0) == np.inf


# --- the model need of the simulation, problem files ----------------------------------------

def _one_scan(raw: dict) -> dict:
    """``raw`` with continuous_rc.toml's [evaluation] cut to the 25 Hz scan at 27 um."""
    ev = dict(read_toml(ROOT / "continuous_rc.toml")["evaluation"])
    ev["scan_hz"], ev["extra"] = [25.0], []
    raw["evaluation"] = ev
    return raw


def test_simulation_runs_on_a_fit_of_the_data(monkeypatch):
    # Source: seed003_model.csv is the model of continuous_rc.toml sampled noise-free, so its
    # fit is the model (order 2, relative error 3e-9, tests/test_measured_fit.py) and the
    # simulated 25 Hz steady state on it equals the model's: stated tolerance 1 % on the
    # RMSE and the max error (the loops differ by the fit's 1e-9 relative error only).
    import importlib

    ev_mod = importlib.import_module("synth.tasks.continuous_rc.setup")  # simulation_model's
    calls = []
    real = ev_mod.design_model

    def counting(plant, **kw):
        calls.append(kw["needed_for"])
        return real(plant, **kw)

    monkeypatch.setattr(ev_mod, "design_model", counting)
    values = _design("data:model_csv").values
    st = setup.setup(load_problem(_one_scan(_from_data("seed003_model.csv"))).spec)
    assert len(calls) == 1 and st.simulation[1]["order"] == 2  # the fit, made in setup
    ev, art = evaluate(st, values)
    assert len(calls) == 1  # evaluate and scan_loop reuse the setup's fit
    assert "skipped" not in ev and ev["model_fit"]["order"] == 2
    assert ev["model_fit"]["fit_error"]["max"] < 1e-6
    model_raw = _one_scan(read_toml(ROOT / "continuous_rc.toml"))
    st_model = setup.setup(load_problem(model_raw, source=str(ROOT / "continuous_rc.toml")).spec)
    ev_model, _ = evaluate(st_model, values)
    assert "model_fit" not in ev_model
    on_fit, on_model = ev["tracking"][0], ev_model["tracking"][0]
    assert on_fit["f_p_hz"] == on_model["f_p_hz"] == 25.0
    for key in ("rmse_um", "me_um"):
        assert on_fit[key] == pytest.approx(on_model[key], rel=0.01)
    assert on_fit["rmse_improvement"] > 1  # the RC helps on the fit as on the model


def test_simulation_is_skipped_when_the_data_cannot_be_fitted():
    # a measurement that cannot be fitted (fit_model is SISO only: a 2x2 one) makes the
    # evaluation say why instead of simulating
    st = setup.setup(load_problem(_one_scan(_from_data("seed003_model.csv"))).spec)
    values = _design("data:model_csv").values
    few = MeasuredResponse([10.0, 100.0, 1000.0], np.ones((3, 2, 2)))
    model, fit, why_not = setup.simulation_model(few)
    assert model is None and fit is None and "fitting one to the measured" in why_not
    st_few = setup.Setup(st.spec, st.design_omega_rad_s, st.verification_omega_rad_s,
                           st.measurement, (None, None, why_not))
    ev, art = evaluate(st_few, values)
    assert art == {} and ev["skipped"].startswith("not simulated: ")
    # with a model beside the data the simulation runs on the model, without a fit
    plant = load_problem(MEASURED_FILE).spec.plant
    model, fit, _ = setup.simulation_model(plant)
    assert isinstance(model, ContinuousTF) and fit is None and plant.measurement is not None


@pytest.mark.parametrize("plant, match", [
    ({"kind": "frd", "file": str(DATA / "seed003_model.csv"), "continuous": False,
      "fs_hz": 1e5}, "expected a continuous-time plant"),
    ({"kind": "frd", "file": str(DATA / "seed003_model.csv"), "fs_hz": 1e5},
     "continuous-time measurement .* has no sampling rate"),
])
def test_bad_measured_plants(plant, match):
    raw = read_toml(FRD_FILE)
    raw["plant"] = plant
    with pytest.raises(synth.ProblemError, match=match):
        load_problem(raw)


def test_fewer_measured_points_than_the_design_grid_needs():
    raw = _from_data("seed003_model.csv")
    raw["rc"]["design_points"] = 2000
    with pytest.raises(synth.ProblemError, match=r"seed003_model\.csv: 1500 measured "
                                                 r"frequencies .*rc.design_points = 2000"):
        load_problem(raw)


def test_certify_round_trip_on_data():
    # `synth check`: the certificate on the data from the stored JSON values
    import json

    from synth.tasks import get_task
    from synth.tasks.runner import recertify

    d = _design("shipped:frd")
    stored = json.loads(json.dumps(d.to_dict()))
    cert = recertify(get_task("continuous_rc"), d.problem, stored["design"])
    assert [c.name for c in cert.checks] == [c.name for c in d.certificate.checks]
    for a, b in zip(cert.checks, d.certificate.checks, strict=True):
        assert a.value == pytest.approx(b.value, rel=1e-12)
