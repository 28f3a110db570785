"""Task continuous_rc (seed 003: Eielsen, Gravdahl, Leang; docs/references.md).

The PI-digital problem file is designed once per session with its evaluation (the
paper's set-up: fs = 100 kHz, modified triangles at 25..400 Hz, Table 5).
"""

from __future__ import annotations

import copy
import functools
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

import synth
from synth.filters.analog import analog_chain
from synth.harness import PluginLoop
from synth.harness.signals import modified_triangle
from synth.harness.stages import Stage
from synth.harness.statespace import pi_state_space
from synth.harness.steady_state import periodic_steady_state, sample_period
from synth.lti import ContinuousTF
from synth.problem import load_problem
from synth.tasks.continuous_rc import grids
from synth.tasks.continuous_rc.damping import tune_law
from synth.tasks.continuous_rc.delay import bbd_clock_hz, optimal_delta
from synth.tasks.continuous_rc.digital import digital_loop, dsp_plant, tustin
from synth.tasks.continuous_rc.rcfit import dense_scalar_kT, fit_wt, inner_socp, jt_curve
from synth.tasks.runner import export_tables, recertify

ROOT = Path(__file__).resolve().parents[1] / "problems"
PI_FILE = ROOT / "continuous_rc.toml"
I_FILE = ROOT / "continuous_rc_analog.toml"


@functools.cache
def pi_design():
    return synth.synthesize(PI_FILE)


@functools.cache
def i_design():
    # the closed-form method end to end (the dense (k_T, omega_T) search of Fig. 11)
    return synth.synthesize(I_FILE, method="closed_form", evaluate=False)


@pytest.fixture(scope="module")
def pi():
    return pi_design()


def _tuning(path):
    s = load_problem(path).spec
    return tune_law(s.plant, s.law, s.kp, s.filter_order, ki_range=s.ki_range,
                    cutoff_range_hz=s.cutoff_range_hz, grid=s.tuning_grid,
                    l2_max_hz=s.l2_max_hz, l2_points=s.l2_points)


# --- damping and tracking law (Sec. 4.1) ----------------------------------------------------

@pytest.mark.parametrize("path, ki_ref, fc_ref", [
    (PI_FILE, 8380.0, 744.0),   # seed 003 Table 2, PI control law (digital impl.)
    (I_FILE, 11700.0, 495.0),   # seed 003 Table 2, I control law (analog impl.)
])
def test_jc_tuning_reproduces_table2(path, ki_ref, fc_ref):
    t = _tuning(path)
    # 1 %: the acceptance tolerance we set for Table 2 (it prints 3 significant digits)
    assert t.ki == pytest.approx(ki_ref, rel=0.01)
    assert t.omega_c_rad_s == pytest.approx(2 * np.pi * fc_ref, rel=0.01)
    assert t.max_pole_real < 0                       # the constraint of eq. (20)
    assert t.J_C <= t.grid_J_C                       # refinement never worse than the grid


def test_jc_truncation_insensitive_between_5_and_10khz():
    # Documented truncation: the optimum moves < 0.1 % between 5 and 10 kHz upper limits
    s = load_problem(PI_FILE).spec
    a = tune_law(s.plant, "PI", 1.0, 2, ki_range=s.ki_range, cutoff_range_hz=s.cutoff_range_hz,
                 grid=(11, 11), l2_max_hz=5e3, l2_points=2000)
    b = tune_law(s.plant, "PI", 1.0, 2, ki_range=s.ki_range, cutoff_range_hz=s.cutoff_range_hz,
                 grid=(11, 11), l2_max_hz=10e3, l2_points=4000)
    assert a.ki == pytest.approx(b.ki, rel=1e-3)
    assert a.omega_c_rad_s == pytest.approx(b.omega_c_rad_s, rel=1e-3)


# --- W_T fit (Sec. 4.2.1) -------------------------------------------------------------------

def test_json_interface(pi):
    d = json.loads(json.dumps(pi.to_dict()))
    v = d["design"]
    for key in ("k_i", "omega_c_rad_s", "k_T", "omega_T_rad_s", "J_T"):
        assert isinstance(v[key], float)
    assert [x["f_p_hz"] for x in v["delta_s"]] == [25.0, 50.0, 100.0, 200.0, 400.0]
    names = {c["name"] for c in d["certificate"]["checks"]}
    assert {"rc_stability", "rc_robust_stability", "damping_robust_stability"} <= names
    row = d["evaluation"]["tracking"][0]
    assert {"f_p_hz", "me_um", "rmse_um", "me_rel_pct", "rmse_rel_pct"} <= set(row)


def test_certificate_passes_and_jt_below_one(pi):
    assert pi.status == "optimal"
    # eq. (22): J_T* < 1 is required for robust stability
    assert pi.values["J_T"] < 1.0
    c = pi.certificate
    assert c.passed
    for name in ("rc_stability", "rc_robust_stability", "damping_robust_stability"):
        assert c[name].margin > 0
    s = pi.problem.spec
    assert c["rc_robust_stability"].grid_points == 8 * (s.design_points - 1) + 1
    # the dense certificate grid agrees with the design-grid optimum to 1e-3
    assert c["rc_robust_stability"].value == pytest.approx(pi.values["J_T"], abs=1e-3)


@pytest.mark.parametrize("f_T_hz", [530.0, 551.7, 620.0])  # interior optima (k_T > 0)
def test_cvxpy_inner_matches_dense_search(pi, f_T_hz):
    grid = pi.artifacts["grid"]
    s = pi.problem.spec
    k_cvx, j_cvx, res = inner_socp(grid, 2 * np.pi * f_T_hz, s.k_T_range)
    k_dense, j_dense = dense_scalar_kT(grid, 2 * np.pi * f_T_hz, s.k_T_range, points=2001)
    assert res.status == "optimal" and k_dense > 0.05
    # acceptance: CVXPY and a dense scalar search agree on k_T to 1e-4 relative
    assert k_cvx == pytest.approx(k_dense, rel=1e-4)
    assert j_cvx == pytest.approx(j_dense, rel=1e-7)


def test_optimum_is_a_minimum_of_the_grid_surface(pi):
    # Fig. 11: no point of an exhaustive (k_T, omega_T) grid beats the optimum
    grid = pi.artifacts["grid"]
    ks = np.linspace(0.0, 1.0, 101)
    best = min(jt_curve(grid, ks, 2 * np.pi * f).min() for f in np.linspace(300, 1000, 71))
    assert pi.values["J_T"] <= best + 1e-9


def test_closed_form_method_agrees(pi):
    # the dense (k_T, omega_T) search and the SOCP + outer search find the same optimum
    s = pi.problem.spec
    d = fit_wt(pi.artifacts["grid"], omega_T_range_hz=s.omega_T_range_hz, k_T_range=s.k_T_range,
               omega_T_points=s.omega_T_grid, method="closed_form", k_T_points=s.k_T_grid)
    assert d.J_T == pytest.approx(pi.values["J_T"], rel=1e-6)
    assert d.omega_T_rad_s == pytest.approx(pi.values["omega_T_rad_s"], rel=1e-3)
    assert d.k_T == pytest.approx(pi.values["k_T"], rel=1e-3)
    i = i_design()
    assert i.method == "closed_form" and i.status == "optimal" and i.certificate.passed


@pytest.mark.parametrize("which, k_ref, f_ref", [
    ("PI", 0.41, 580.0),   # seed 003 Table 3, PI control law (digital impl.)
    ("I", 0.24, 530.0),    # seed 003 Table 3, I control law (analog impl.)
])
def test_table3_comparison(which, k_ref, f_ref):
    d = pi_design() if which == "PI" else i_design()
    # Table 3 depends on the unpublished measured w_G (Fig. 4); with our documented
    # over-bound k_T lands within 15 % and omega_T within 10 % (see README)
    assert d.values["k_T"] == pytest.approx(k_ref, rel=0.15)
    assert d.values["omega_T_rad_s"] == pytest.approx(2 * np.pi * f_ref, rel=0.10)
    assert d.certificate.passed


def test_rich_r_beats_butterworth(pi):
    v = pi.values
    rich = v["rich_R"]
    assert rich["status"] == "optimal"
    # the Butterworth W_T family is a special case of the rich R: never worse, here clearly
    assert rich["J_T"] < v["J_T"] - 0.1
    # a wider omega_Q at the Butterworth design's own robustness level
    wider = [s for s in v["q_cutoff_sweep"] if s["J_T_rich"] <= v["J_T"]]
    assert max(s["q_cutoff_hz"] for s in wider) >= 2200.0
    for s in v["q_cutoff_sweep"]:
        assert s["J_T_rich"] <= s["J_T_butterworth"] + 1e-6
    assert pi.certificate["rich_rc_robust_stability"].margin > 0


def test_rich_r_wider_q_tracks_better(pi):
    # beyond the seed: the rich R keeps J_T <= J_T*(Butterworth, 2 kHz) at a wider omega_Q,
    # and the wider Q lowers the steady-state error of every scan (here >= 1.5x)
    wide = pi.values["rich_wider_q"]
    assert wide["q_cutoff_hz"] > pi.problem.spec.q_cutoff_hz
    assert pi.certificate["rich_wide_q_rc_robust_stability"].value <= pi.values["J_T"] + 1e-3
    rows = pi.evaluation["rich_wider_q_tracking"]
    assert rows and all(r["rmse_vs_butterworth"] >= 1.5 for r in rows)


def test_paper_k_T_rows_report_J_T(pi):
    # Table 5 used k_T = 0.45 and 0.35; under this file's (conservative) w_G, k_T = 0.45 at
    # the designed omega_T gives J_T > 1 (not certified robust) and 0.35 gives J_T < 1
    j = {r["k_T"]: r["J_T"] for r in pi.evaluation["tracking"] if r["k_T_source"] != "design"}
    assert j[0.45] > 1.0 > j[0.35]


def test_certify_round_trip(pi):
    d = json.loads(json.dumps(pi.to_dict()))
    again = recertify(synth.tasks.get_task("continuous_rc"), pi.problem, d["design"])
    for c in pi.certificate.checks:
        assert again[c.name].value == pytest.approx(c.value, rel=1e-9)


def test_certificate_of_a_failed_fit(pi):
    # recertify contract: a design whose J_T fit failed (k_T and filters None, as JSON
    # stores them) still gets the checks of the law (eq. 20 constraint, eq. 21)
    d = json.loads(json.dumps(pi.to_dict()))["design"]
    for key in ("k_T", "omega_T_rad_s", "J_T", "Q", "R", "W_T", "rich_R", "rich_wider_q"):
        d[key] = None
    cert = recertify(synth.tasks.get_task("continuous_rc"), pi.problem, d)
    assert [c.name for c in cert.checks] == ["damping_stability", "damping_robust_stability"]
    assert cert["damping_robust_stability"].value == pytest.approx(
        pi.certificate["damping_robust_stability"].value, rel=1e-12)


# --- delay offset (Sec. 4.2.2) --------------------------------------------------------------

@pytest.mark.parametrize("f_p, delta_ref", [
    (25.0, 3.07709e-4), (50.0, 3.08076e-4), (100.0, 3.08384e-4),
    (200.0, 3.08982e-4), (400.0, 3.09129e-4),   # seed 003 Table 4
])
def test_delta_reproduces_table4(pi, f_p, delta_ref):
    got = {x["f_p_hz"]: x["delta_s"] for x in pi.values["delta_s"]}[f_p]
    # 1.5 %: the acceptance tolerance we set for Table 4 (the paper's spline details are not
    # given)
    assert got == pytest.approx(delta_ref, rel=0.015)


def test_delta_near_group_delay_at_low_frequency():
    # invariant: for slow scans delta* tends to the DC group delay of Q (3.8637/omega_Q for
    # the 6th-order Butterworth)
    d = optimal_delta(5.0, 6, 2 * np.pi * 2000)
    assert d == pytest.approx(3.8637033 / (2 * np.pi * 2000), rel=2e-3)


def test_delay_cost_is_the_parseval_sum():
    # Sec. 4.2.2: J(delta)^2 = tau_p sum_k |1 - Q(j k w_p) e^{j k w_p delta}|^2 |c_k|^2 (as an
    # rms over one period); the shared exact steady state gives the same number
    from synth.lti import butterworth
    from synth.tasks.continuous_rc.delay import delay_cost

    q, f_p, n = butterworth(6, 2 * np.pi * 2000), 100.0, 1024
    r = modified_triangle(27.0 / 0.9, f_p, f_p * n, 0.9)
    c = np.fft.rfft(r) / n
    wgt = np.r_[1.0, np.full(c.size - 2, 2.0), 1.0]
    wk = 2 * np.pi * f_p * np.arange(c.size)
    for d in (0.0, 3.0e-4, 3.1e-4):
        z = 1 - q.frequency_response(wk) * np.exp(1j * wk * d)
        series = np.sqrt(np.sum(np.abs(z) ** 2 * np.abs(c) ** 2 * wgt))
        assert delay_cost(d, f_p, q, points=n) == pytest.approx(series, rel=1e-9)
    assert delay_cost([0.0, 3.0e-4], f_p, q, points=n).shape == (2,)


def test_bbd_clock_eq27():
    # eq. (27): tau_p = N / (2 f_cp); N = 1024 (MN3007)
    assert bbd_clock_hz(1 / 50.0, 1024) == pytest.approx(25600.0)


# --- digital implementation (Sec. 5) --------------------------------------------------------

def _row(pi, f_p, lin=27.0, k_T=None):
    k_T = pi.values["k_T"] if k_T is None else k_T
    return next(r for r in pi.evaluation["tracking"]
                if r["f_p_hz"] == f_p and r["linear_range_um"] == lin and r["k_T"] == k_T)


def test_tracking_acceptance(pi):
    r25, r200 = _row(pi, 25.0), _row(pi, 200.0)
    # acceptance (Table 5): steady-state relative RMSE at 25 Hz below 0.1 %
    assert r25["rmse_rel_pct"] < 0.1
    # RC improves on PI alone >= 100x at 25 Hz and >= 10x at 200 Hz (Table 5: ~1000x, ~200x)
    assert r25["pi_only"]["rmse_um"] / r25["rmse_um"] >= 100
    assert r200["pi_only"]["rmse_um"] / r200["rmse_um"] >= 10
    assert not any(r["diverged"] for r in pi.evaluation["tracking"])


def test_pi_alone_matches_table5(pi):
    r = _row(pi, 25.0)["pi_only"]
    # seed 003 Table 5, PI without RC at 25 Hz, 27 um: ME 1.7 um (12 %); 10 %: a measured
    # value from hardware against a linear model
    assert r["me_um"] == pytest.approx(1.7, rel=0.10)
    assert r["me_rel_pct"] == pytest.approx(12.0, rel=0.10)


def test_simulation_matches_frequency_prediction(pi):
    # design notes (the triangle's steady state): the time simulation and the exact
    # periodic steady state of the sampled loop (S on the DFT bins of one sample period)
    # must agree
    loop = pi.artifacts["loops"][(200.0, 27.0, pi.values["k_T"])]
    p, q = sample_period(1e5, 200.0)
    one = modified_triangle(27.0 / 0.9, 200.0, 1e5, 0.9, n_periods=q)
    pred = periodic_steady_state(loop.sensitivity, one, fs_hz=1e5, scan_hz=200.0)
    row = _row(pi, 200.0)
    assert row["rmse_um"] == pytest.approx(pred.e_rms, rel=1e-3)
    assert row["me_um"] == pytest.approx(pred.e_max, rel=1e-3)


def test_bbd_clock_in_evaluation(pi):
    b = {x["f_p_hz"]: x for x in pi.evaluation["bbd"]}
    d = {x["f_p_hz"]: x["delta_s"] for x in pi.values["delta_s"]}
    assert b[25.0]["f_cp_hz"] == pytest.approx(1024 / (2 * (1 / 25.0 - d[25.0])))


def test_plot_and_export(pi):
    fig = pi.plot()
    assert len(fig.axes) >= 4
    tables, meta = export_tables(synth.tasks.get_task("continuous_rc"), pi.to_dict())
    assert tables["Q_den"].size == 7 and meta["k_T"] == pi.values["k_T"]


# --- bad input ------------------------------------------------------------------------------

def _raw():
    with open(PI_FILE, "rb") as fh:
        return tomllib.load(fh)


def _set(raw, path, value):
    keys = path.split(".")
    t = raw
    for k in keys[:-1]:
        t = t[k]
    if value is None:
        del t[keys[-1]]
    else:
        t[keys[-1]] = value
    return raw


@pytest.mark.parametrize("path, value, match", [
    ("plant", {"kind": "discrete", "fs_hz": 1e5, "num": [1.0], "den": [1.0, -0.5]},
     "expected a continuous-time plant"),
    ("control_law.law", "PID", "control_law.law: expected one of"),
    ("control_law.filter_order", 3, "filter_order: expected a number <= 2|filter_order"),
    ("uncertainty.high_cap_hz", 1000.0, "high_cap_hz: expected above high_corner_hz"),
    ("tuning.ki_range", [5000.0, 1000.0], "ki_range: expected \\[low, high\\]"),
    ("rc.q_order", None, "rc.q_order: missing required key"),
    ("rc.bogus", 1, "rc.bogus: unknown key"),
    ("delay.scan_hz", [25.0, -1.0], "delay.scan_hz: expected positive"),
    ("evaluation.implementation", "fpga", "implementation: expected one of"),
    ("tuning.grid", [2, 5], "tuning.grid: expected two integers >= 3"),
])
def test_bad_problem_files(path, value, match):
    raw = _set(copy.deepcopy(_raw()), path, value)
    with pytest.raises(synth.ProblemError, match=match):
        load_problem(raw)


def test_unknown_option():
    with pytest.raises(TypeError, match="unexpected option"):
        synth.synthesize(PI_FILE, evaluate=False, bogus=1)


def test_design_grid_is_log_spaced():
    s = load_problem(PI_FILE).spec
    w = grids.design_grid(s)
    assert w.size == s.design_points and np.allclose(np.diff(np.log(w)), np.log(w[1] / w[0]))


def test_tustin_filters_match_analog(pi):
    # the DSP filters (Tustin at 100 kHz) follow Q(s), R(s): relative error < 1 % up to
    # omega_Q (bilinear warping, ~(pi f/fs)^2/3 per pole), Q within 1e-2 absolute to 5 kHz
    # (it enters eq. 10 additively; the sampled-loop check below bounds the effect)
    def both(name, f):
        tf = ContinuousTF(pi.values[name]["num"], pi.values[name]["den"])
        return (Stage.filter(*tustin(tf, 1e5)).frequency_response(2 * np.pi * f / 1e5),
                tf.frequency_response(2 * np.pi * f))

    f = np.linspace(10.0, 2000.0, 200)
    for name in ("Q", "R"):
        hd, hc = both(name, f)
        assert np.max(np.abs(hd - hc) / np.abs(hc)) < 1e-2
    hd, hc = both("Q", np.linspace(10.0, 5000.0, 200))
    assert np.max(np.abs(hd - hc)) < 1e-2


def test_digital_loop_keeps_rc_stability(pi):
    # eq. (10) on the sampled loop (ZOH plant, Tustin Q/R) stays below 1, close to the
    # continuous-time value of the certificate
    d = pi.evaluation["digital_rc_stability"]
    assert d["value"] < 1.0
    assert d["value"] == pytest.approx(pi.certificate["rc_stability"].value, abs=0.05)


# --- the discrete plant the DSP sees (Sec. 5.2, Fig. 5a) -------------------------------------

def test_dsp_plant_follows_the_continuous_plant(pi):
    # dsp_plant = ZOH sampling of W_r G W_a at fs (seed 003 Fig. 5a, Table 2 filters)
    s, fs = pi.problem.spec, 1e5
    wc = pi.values["omega_c_rad_s"]
    p = dsp_plant(s.plant, filter_order=s.filter_order, omega_c_rad_s=wc, fs_hz=fs)
    f = np.linspace(1.0, 20.0, 20)
    ratio = p.frequency_response(2 * np.pi * f / fs)[:, 0, 0] / s.plant.frequency_response(
        2 * np.pi * f)
    # at low frequency the filters (unity DC gain) and the ZOH vanish: the plant G itself,
    # in modulus, and in phase up to the delay of W_r W_a (2 sqrt(2)/omega_c, eq. 17) and of
    # the ZOH (T/2)
    assert np.max(np.abs(np.abs(ratio) - 1)) < 1e-3
    lag = 2 * np.pi * f * (2 * np.sqrt(2) / wc + 0.5 / fs)
    assert np.allclose(-np.angle(ratio), lag, rtol=1e-2)
    assert abs(ratio[0] - 1) < 1e-2
    # exact sampling of the analog chain: G-bar times the ZOH's half-sample delay, to
    # O((omega T)^2), well below the harmonics' band (2 kHz)
    f = np.linspace(1.0, 2000.0, 100)
    hd = p.frequency_response(2 * np.pi * f / fs)[:, 0, 0]
    hc = analog_chain(s.plant, s.filter_order, wc).frequency_response(2 * np.pi * f)
    assert np.max(np.abs(hd / (hc * np.exp(-1j * np.pi * f / fs)) - 1)) < 1e-3


def test_dsp_plant_loop_is_the_digital_loop(pi):
    s, fs = pi.problem.spec, 1e5
    wc, ki = pi.values["omega_c_rad_s"], pi.values["k_i"]
    own = PluginLoop(dsp_plant(s.plant, filter_order=s.filter_order, omega_c_rad_s=wc,
                               fs_hz=fs), pi_state_space(s.kp, ki, fs), fs_hz=fs)
    ref = digital_loop(analog_chain(s.plant, s.filter_order, wc), s.kp, ki, fs)
    w = np.linspace(1e-4, np.pi, 300)
    assert np.allclose(own.sensitivity(w), ref.sensitivity(w), rtol=1e-12, atol=0)
    assert ref.sensitivity(np.array([1e-6]))[0] == pytest.approx(0.0, abs=1e-3)  # integral


def test_measured_plant_is_refused_for_the_time_simulation(pi):
    # a plant without a model (measured frequency response only) cannot be ZOH-sampled
    class Measured:
        fs_hz = None
        model = None

        def frequency_response(self, omega):
            return pi.problem.spec.plant.frequency_response(omega)

    with pytest.raises(synth.ProblemError, match="needs a parametric model"):
        dsp_plant(Measured(), filter_order=2, omega_c_rad_s=1e4, fs_hz=1e5)
