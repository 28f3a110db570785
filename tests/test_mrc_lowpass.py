"""Task mrc_lowpass (seed 001: Li, Gu, Yang, Zhu, IEEE T-ASE 2015; docs/references.md).

The paper-size design (2049-point design grid, i = 1..12, M = 8) runs once per
module; the simulations are the problem file's (Table I / Fig. 11 / Fig. 12 set-up).
"""

from __future__ import annotations

import copy
import functools
import tomllib
from pathlib import Path

import numpy as np
import pytest

import synth
from synth.certify.grid import refine_count
from synth.filters.lowpass import family_cutoff, family_response, fir_response
from synth.tasks import get_task
from synth.tasks.mrc_lowpass import certify, design, setup
from synth.tasks.mrc_lowpass.bounds import LoopResponses, worst_phase_T
from synth.tasks.mrc_lowpass.evaluate import merged_modes_at_zero, mrc_loop
from synth.tasks.mrc_lowpass.family import FamilyLP, family_closed_form

PROBLEM = Path(__file__).resolve().parents[1] / "problems" / "mrc_lowpass.toml"


@pytest.fixture(scope="module")
def raw():
    with open(PROBLEM, "rb") as fh:
        return tomllib.load(fh)


@functools.cache
def paper_design():
    """The problem file's design with evaluation, computed once per session."""
    return synth.synthesize(PROBLEM)


@pytest.fixture(scope="module")
def designed():
    return paper_design()


@pytest.fixture(scope="module")
def st(designed):
    return designed.artifacts["setup"]


# --- the loop -------------------------------------------------------------------------------


def test_phase_lead_and_zpet(st):
    # seed 001 eq. (6): the four zeros of eq. (22) are all unstable, relative degree 1 (the
    # seed's d), so m = d + n_u = 5
    assert (st.inverse.n_u, st.inverse.r, st.inverse.m) == (4, 1, 5)
    # eq. (5) with B_u(1)^2: P P_ZPET = z^-m |B_u|^2 / B_u(1)^2 has unity DC gain
    w = np.array([0.0, 0.3, 1.7])
    pp = (st.spec.plant.frequency_response(w) * st.inverse.frequency_response(w)
          * np.exp(1j * w * st.m))
    assert np.allclose(pp.imag, 0.0, atol=1e-9)
    assert pp.real[0] == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("beta, expected", [(0.0, 2.0), (0.9, 1.053)])
def test_max_numerator_is_2_over_1_plus_beta(st, beta, expected):
    # seed 001 eq. (9), Fig. 3(b), Sec. II-B: max |1 - z^-m Q| = 2/(1 + beta), 2 at beta = 0 and
    # "only 1.053" at beta = 0.9 (N = 500, m = 5, q = 1).  1.053 is printed to 3 decimals.
    n = 500
    loop = mrc_loop(st.loop, st.inverse, [1.0], 0, n, "MRC", beta)
    w = np.linspace(0.0, np.pi, 64 * n + 1)  # contains the peaks at odd multiples of pi/N
    num = 1.0 - loop.rc_response(w) * np.exp(-1j * w * st.m)
    assert np.max(np.abs(num)) == pytest.approx(2.0 / (1.0 + beta), rel=1e-12)
    assert np.max(np.abs(num)) == pytest.approx(expected, abs=5e-4)


def test_harness_sensitivity_is_eq8(st, designed):
    # seed 001 eq. (8), exact form, with Q of eq. (11) evaluated independently of the harness
    v = designed.values
    n, beta = 100, 0.9
    w = np.linspace(1e-3, np.pi, 3001)
    loop = mrc_loop(st.loop, st.inverse, v["q_taps"], v["n_q"], n, "MRC", beta)
    p = st.spec.plant.frequency_response(w)
    pc = p * st.controller.frequency_response(w)
    q = family_response(v["a"], v["i"], w)
    zq = (1 - beta) * np.exp(-1j * w * (n - st.m)) * q / (1 - beta * np.exp(-1j * w * n))
    s = (1 - np.exp(-1j * w * st.m) * zq) / (1 + pc + (p * st.inverse.frequency_response(w)
                                                       - np.exp(-1j * w * st.m)) * zq)
    assert np.allclose(loop.sensitivity(w), s, rtol=1e-9, atol=1e-12)


def test_worst_phase_T_is_the_supremum_over_N(st):
    # eq. (13): sup over the phase of z^-N of |T| (Moebius image of the unit circle) against
    # brute force over 20001 phases; tolerance 1e-5 = the sampling error of the sharp peak near
    # phi = 1 at beta = 0.9 (measured 1.1e-6 relative)
    w = np.array([0.2, 1.1, 2.0, 2.9])
    resp = LoopResponses(st.spec.plant, st.controller, st.inverse, w)
    phi = np.exp(-1j * np.linspace(0, 2 * np.pi, 20001))[:, None]
    for beta in (0.0, 0.5, 0.9):
        for x in (-0.6, 0.3, 1.0):
            ww = (1 - beta) * phi / (1 - beta * phi)
            t = (resp.pc + resp.g * x * ww) / (1 + resp.pc + (resp.g - 1) * x * ww)
            brute = np.abs(t).max(axis=0)
            exact = worst_phase_T(resp.pc, resp.g, np.full(w.size, x), beta)
            assert np.all(exact >= brute - 1e-12)
            assert np.allclose(exact, brute, rtol=1e-5)


# --- the design -----------------------------------------------------------------------------


def test_lp_and_closed_form_agree_for_every_i(st):
    # acceptance: per i, the LP (Clarabel) and the closed-form interval end agree on a to 1e-6
    sp = st.spec
    omega = np.linspace(0.0, np.pi, sp.grid_points)[1:]
    _, _, r = design.model_bounds(st, omega)
    bound = r * (1 - sp.margin)
    lam = sp.rolloff_lambda * (1 - sp.margin)
    lp = FamilyLP(omega, st.omega_h())
    for i in range(1, sp.i_max + 1):
        res, a = lp.solve(bound, i, lam, solver="CLARABEL")
        cf = family_closed_form(bound, omega, i, lam, st.omega_h())
        assert res.status == "optimal" and cf["feasible"]
        assert a == pytest.approx(cf["a"], abs=1e-6), i


def test_optimum_and_per_order_table(designed):
    v = designed.values
    assert designed.status == "optimal"
    rows = v["per_order"]
    assert [r["i"] for r in rows] == list(range(1, 13))
    assert all({"i", "a", "cutoff_hz", "feasible"} <= set(r) for r in rows)
    # eq. (21) picks the largest cutoff of the table
    best = max((r for r in rows if r["feasible"]), key=lambda r: r["cutoff_hz"])
    assert (v["i"], v["a"], v["cutoff_hz"]) == (best["i"], best["a"], best["cutoff_hz"])
    assert v["b"] == pytest.approx(1 - 2 * v["a"], abs=1e-15)  # 2a + b = 1 (eq. 21)
    # by hand: i = 1 with the roll-off binding at Nyquist, |1 - 4a| = 0.1 (1 - 0.001), so
    # a = 0.225025 and cos(omega_c) = 1 - 0.293/(2a): 9663.4 Hz (problem file's lambda, margin)
    assert v["i"] == 1
    assert v["a"] == pytest.approx(0.225025, abs=1e-7)
    assert v["cutoff_hz"] == pytest.approx(9663.36, abs=0.05)


def test_paper_filter_cutoff_is_9_1_khz():
    # seed 001 Sec. III-C: "a cutoff frequency of 9.1 kHz"; (z^-1 + 2 + z)/4 = cos^2(w/2),
    # i.e. a = 1/4, b = 1/2, i = 1, falls to 0.707 at 9.103 kHz (rounding of the paper: 0.05 kHz)
    assert family_cutoff(0.25, 1) * 50e3 / (2 * np.pi) == pytest.approx(9100.0, abs=50.0)


def test_paper_filter_meets_the_bounds(designed):
    # the seed's q (a = 1/4, b = 1/2, i = 1) lies inside the feasible interval of eq. (21) under
    # the problem file's bounds, 560 Hz below the optimum the roll-off lambda = 0.1 allows
    p = designed.values["paper_filter"]
    assert p["feasible"]
    assert p["cutoff_hz"] == pytest.approx(9103.3, abs=0.05)
    assert designed.values["cutoff_hz"] > p["cutoff_hz"]


def test_certificate_on_dense_grid(designed):
    cert = designed.certificate
    assert cert.passed
    n = refine_count(designed.values["grid_points"])
    for name in ("stability_eq12", "robust_stability_eq18", "fir_stability_eq12",
                 "fir_robust_stability_eq18"):
        c = cert[name]
        assert c.grid_points == n - 1 >= 8 * (designed.values["grid_points"] - 1)
        assert c.margin > 0, name
    assert cert["rolloff_eq21"].value <= 0.1


def test_robust_bound_at_beta_0_covers_the_schedule(st, designed):
    # bounds.robust_bound: the circle of z^-m Q at beta = 0.9 lies inside the one at beta = 0,
    # so sup|T| at 0.9 never exceeds sup|T| at 0 for the designed q (verification grid)
    omega = np.linspace(0.0, np.pi, refine_count(designed.values["grid_points"]))[1:]
    resp = LoopResponses(st.spec.plant, st.controller, st.inverse, omega)
    q = family_response(designed.values["a"], designed.values["i"], omega)
    t0 = worst_phase_T(resp.pc, resp.g, q, 0.0)
    t9 = worst_phase_T(resp.pc, resp.g, q, 0.9)
    assert np.all(t9 <= t0 * (1 + 1e-12))


def test_general_fir_beats_the_family(designed):
    v = designed.values
    fir = v["fir"]
    taps = np.asarray(fir["taps"])
    assert taps.size == 2 * 8 + 1
    assert np.allclose(taps, taps[::-1])  # zero phase
    assert taps.sum() == pytest.approx(1.0, abs=1e-7)  # q(1) = 1
    # acceptance: cutoff >= the family's best under identical bounds, certificate passing
    assert fir["cutoff_hz"] >= v["cutoff_hz"]
    half = taps[8:]
    w = np.linspace(0, 2 * np.pi * fir["cutoff_hz"] / 50e3, 2000)
    assert np.all(fir_response(half, w) >= 0.707 - 1e-4)
    # dominate_family = true: at least the family's gain below the family's cutoff (design
    # grid; 1e-4 covers the interpolation between grid points of a degree-8 cosine series)
    w = np.linspace(0, 2 * np.pi * v["cutoff_hz"] / 50e3, 4000)
    assert np.all(fir_response(half, w) >= family_response(v["a"], v["i"], w) - 1e-4)


def test_closed_form_method_matches(raw):
    d = synth.synthesize(raw, method="closed_form", evaluate=False, fir=False)
    v = d.values
    assert v["fir"]["taps"] is None and v["fir"]["status"] == "skipped"
    assert d.status == "optimal" and d.certificate.passed
    assert v["a"] == pytest.approx(0.225025, abs=1e-9)


def test_infeasible_bounds_give_a_status(raw):
    bad = copy.deepcopy(raw)
    bad["uncertainty"]["unity_hz"] = 800.0  # 100 % uncertainty already at 800 Hz
    d = synth.synthesize(bad, evaluate=False, fir=False)
    assert d.status == "infeasible"
    assert d.values["a"] is None and not any(r["feasible"] for r in d.values["per_order"])
    assert d.message == design.MESSAGES["infeasible"] and d.objective is None
    # a failed design is still certified as far as it goes: the baseline loop (Theorem 1),
    # also from its JSON values (synth check)
    assert [c.name for c in d.certificate.checks] == ["baseline_stability"]
    import json

    from synth.tasks.runner import recertify

    stored = json.loads(json.dumps(d.to_dict()))["design"]
    assert [c.name for c in recertify(get_task("mrc_lowpass"), d.problem, stored).checks] == \
        ["baseline_stability"]


def test_unstable_baseline_is_a_problem_error(raw):
    # seed 001 Theorem 1 assumes a stable PI loop: kp = 50 on eq. (22) is not, and the
    # setup stops before any solve (contract.baseline_loop)
    bad = copy.deepcopy(raw)
    bad["controller"]["kp"] = 50.0
    with pytest.raises(synth.ProblemError, match="PI baseline loop of seed 001 is unstable"):
        synth.synthesize(bad, evaluate=False)


def test_setup_design_solution(raw):
    # the contract's steps by hand: setup(spec, fir=False) -> design -> Solution; the cutoff
    # 9663.36 Hz of the closed-form optimum (problem file's lambda and margin) is the objective
    from synth.tasks.contract import Solution

    st = setup.setup(synth.load_problem(raw).spec, fir=False)
    assert st.baseline_check.name == "baseline_stability" and st.baseline_check.passed
    assert st.model is st.spec.plant  # a DiscreteTF is its own model (synth.plant)
    sol = design.design(st, method="closed_form", solver="CLARABEL", solver_options=None)
    assert isinstance(sol, Solution) and sol.status == "optimal" and sol.message == ""
    assert sol.objective == sol.values["cutoff_hz"] == pytest.approx(9663.36, abs=0.05)
    assert sol.values["fir"]["status"] == "skipped"
    cert = certify.certificate(st, sol.values)
    assert cert.passed and cert["baseline_stability"] == st.baseline_check


def test_relative_degree_is_stored_as_r(designed):
    # seed 001 eq. (6): m = d + n_u with the seed's d the relative degree of eq. (22); stored as
    # "r" (the toolkit's d is the fractional delay of seed 000)
    v = designed.values
    assert (v["r"], v["n_u"], v["m"]) == (1, 4, 5) and "d" not in v


def test_mrc_loop_is_built_from_the_baseline(st):
    # Fig. 2: PI is the baseline loop itself; CRC / MRC plug Q in at the plant input of the
    # same plant and PI
    assert mrc_loop(st.loop, st.inverse, [1.0], 0, 100, "PI") is st.loop
    crc = mrc_loop(st.loop, st.inverse, [0.25, 0.5, 0.25], 1, 100, "CRC")
    assert crc.plant is st.loop.plant and crc.controller is st.loop.controller
    assert crc.inject == "plant_input" and not st.loop.has_rc
    with pytest.raises(ValueError, match="expected the loop without RC"):
        mrc_loop(crc, st.inverse, [1.0], 0, 100, "CRC")
    with pytest.raises(ValueError, match="shorter than m \\+ n_q"):
        mrc_loop(st.loop, st.inverse, [1.0], 0, 4, "CRC")


@pytest.mark.parametrize("period", [40, 50])
def test_merged_mrc_loop_has_the_same_poles(st, designed, period):
    """Invariant: MRC's RC path as one rational filter (the certificate's pole checks) is the
    same transfer function; its poles and merged_modes_at_zero zeros are the poles of the
    two-stage loop the simulations run (largest modulus to 1e-12; the count exactly)."""
    v = designed.values
    w = np.linspace(0.01, np.pi, 97)
    for taps, n_q in ((v["q_taps"], v["n_q"]), (v["fir"]["taps"], v["fir"]["half_length"])):
        full = mrc_loop(st.loop, st.inverse, taps, n_q, period, "MRC", 0.9)
        merged = mrc_loop(st.loop, st.inverse, taps, n_q, period, "MRC", 0.9, merged=True)
        pf, pm = full.poles(), merged.poles()
        assert pf.size == pm.size + merged_modes_at_zero(len(taps), n_q, st.m, period)
        assert np.max(np.abs(pm)) == pytest.approx(np.max(np.abs(pf)), abs=1e-12)
        np.testing.assert_allclose(merged.sensitivity(w), full.sensitivity(w), rtol=1e-9)


def test_without_rolloff_the_robust_bound_binds(raw):
    # lambda = 1 switches the roll-off off: for i = 1 the robust bound (18) takes over, at the
    # a_min_by["robust"] of the paper-size table (0.22181, i.e. |1 - 4a| = R(Nyquist) = 0.113)
    loose = copy.deepcopy(raw)
    loose["lowpass"]["lambda"] = 1.0
    d = synth.synthesize(loose, method="closed_form", evaluate=False, fir=False)
    row = d.values["per_order"][0]
    assert row["binding"] == "robust" and row["binding_hz"] == pytest.approx(25000.0)
    assert row["a"] == pytest.approx(0.22181, abs=1e-5)
    assert d.values["i"] == 1 and d.certificate.passed


def test_loose_bounds_give_no_cutoff():
    # B >= 1 everywhere and no roll-off: a = 0 (q = 1) is optimal and has no cutoff (the
    # design reports status "unbounded"); eq. (12) on eq. (22) never allows this (|L_s| < 1
    # near Nyquist)
    w = np.linspace(0.01, np.pi, 100)
    cf = family_closed_form(np.full(100, 2.0), w, 1, 1.0, np.pi)
    assert cf["feasible"] and cf["a"] == 0.0
    assert np.isnan(family_cutoff(cf["a"], 1))


def test_unknown_option_raises(raw):
    with pytest.raises(TypeError, match="unexpected option"):
        synth.synthesize(raw, evaluate=False, grid=3)


@pytest.mark.parametrize("section, key, value, match", [
    ("mrc", "beta", 1.0, "mrc.beta: expected a number < 1"),
    ("mrc", "schedule_cycles", [4.5, 2.5], "schedule_cycles: expected \\[start, end\\]"),
    ("uncertainty", "r_inf", 1.0, "r_inf: expected a number > 1"),
    ("lowpass", "rolloff_hz", 30000.0, "rolloff_hz: expected a number <= 25000"),
    ("lowpass", "grid", 10, "lowpass.grid: unknown key"),
    ("evaluation", "scan_hz", [50.0, 333.0], "scan_hz: expected scan frequencies with an "
                                             "integer period"),
    ("evaluation", "steady_periods", 40, "steady_periods: expected fewer than periods"),
    ("controller", "ki", -1.0, "controller.ki: expected a non-negative number"),
])
def test_bad_problem_files(raw, section, key, value, match):
    bad = copy.deepcopy(raw)
    bad[section][key] = value
    with pytest.raises(synth.ProblemError, match=match):
        synth.load_problem(bad)


def test_certify_from_stored_json(designed):
    # `synth check` path: the certificate recomputed from the JSON design values is the same
    import json

    from synth.tasks.runner import export_tables, recertify

    stored = json.loads(json.dumps(designed.to_dict()))
    cert = recertify(get_task("mrc_lowpass"), designed.problem, stored["design"])
    assert cert.passed
    for c in designed.certificate.checks:
        assert cert[c.name].value == pytest.approx(c.value, rel=1e-9, abs=1e-12)
    tables, meta = export_tables(get_task("mrc_lowpass"), stored)
    assert tables["q_taps"].size == 2 * stored["design"]["i"] + 1
    assert meta["m"] == 5 and meta["fs_hz"] == 50e3


def test_plot(designed):
    import matplotlib.pyplot as plt

    fig = designed.plot()
    assert len(fig.axes) == 5  # four seed figures + the certificate checks
    plt.close(fig)


def test_eq12_check_is_the_small_gain_of_the_crc_loop(st, designed):
    # seed 001 eq. (12) is synth.harness.small_gain of the CRC loop (any N): the certificate's
    # closed form reaches the harness function's maximum on the verification grid
    from synth.harness import small_gain

    v = designed.values
    omega = np.linspace(0.0, np.pi, refine_count(v["grid_points"]))[1:]
    loop = mrc_loop(st.loop, st.inverse, v["q_taps"], v["n_q"], 100, "CRC")
    rho = small_gain(loop, omega)
    check = designed.certificate["stability_eq12"]
    assert check.grid_value == pytest.approx(np.max(rho), abs=1e-9)
    assert check.value >= check.grid_value  # refined between the grid points
