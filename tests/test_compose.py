"""Task compose: components of seeds 000, 001, 003 and 004 in one harness loop.

Seeds (citations in docs/references.md): 000 (FDFRC, eq. 17-23, 26, Table II), 001 (MRC,
eq. 5-13, 22), 003 (Q(s), Thiran), 004 (model-less FIR inverse, eq. 4-11).  The small
loops here use short grids; the acceptance tests run the problem files at
their own (paper) sizes.
"""

from __future__ import annotations

import dataclasses
import functools
import json
from pathlib import Path

import numpy as np
import pytest

import synth
from synth.errors import ProblemError
from synth.filters.lowpass import family_response
from synth.filters.zpetc import zpetc
from synth.harness import small_gain
from synth.lti import DiscreteTF, feedback, pi_controller
from synth.tasks import get_task
from synth.tasks.compose.certify import f_independent_factor
from synth.tasks.compose.fractional import design_combined, vfd_response
from synth.tasks.mrc_lowpass.evaluate import mrc_loop as mrc_build_loop
from synth.tasks.runner import export_tables, recertify

task = get_task("compose")

ROOT = Path(__file__).resolve().parents[1] / "problems"
FS = 50e3
SEED000_PLANT = {"kind": "discrete", "fs_hz": FS, "gain": -1.3906e-4, "delay": 1,
                 "num_factors": [[1.0, 2.1708, 2.196], [1.0, 3.0375, 31.9162],
                                 [1.0, -11.4914]],
                 "den_factors": [[1.0, -0.2944, 0.2061], [1.0, 0.3720, 0.8702],
                                 [1.0, -0.4428]]}
SEED001_PLANT = {"kind": "discrete", "fs_hz": FS, "gain": 0.0094, "delay": 1,
                 "num_factors": [[1.0, 0.5351, 2.561], [1.0, -4.552, 8.908]],
                 "den_factors": [[1.0, -0.8756, 0.2821], [1.0, 0.208, 0.8655]]}
SMALL_VFD = {"kind": "vfd", "design": "combined", "length": 6, "n1": -1, "K": 4,
             "s_omega": 32, "s_d": 16, "band_edges": [0.32, 0.99],
             "weights": [10000.0, 1.0, 2500.0], "desired": ["unity", "q", "zero"],
             "small_gain_bound": 0.95}
# seed 000's F(z,d) as published (eq. 16): L = 6, N1 = -1, K = 10, S_omega = S_d = 100,
# bands 0.32 / 0.99 of pi, weights 100^2 : 1 : 50^2, desired 1, cos^2(w/2), 0
PAPER_VFD = {"kind": "vfd", "design": "wls", "length": 6, "n1": -1, "K": 10,
             "s_omega": 100, "s_d": 100, "band_edges": [0.32, 0.99],
             "weights": [10000.0, 1.0, 2500.0], "desired": ["unity", "q", "zero"]}
FIRINV = {"kind": "fir_inverse", "taps": 40, "delay": 16, "record_samples": 16384,
          "frequency_samples": 257, "snr_db": 60.0, "seed": 0}


def seed000_plant():
    """Seed 000 eq. (26)."""
    p = SEED000_PLANT
    return DiscreteTF.from_factors(p["gain"], p["num_factors"], p["den_factors"], FS, delay=1)


def seed001_plant():
    """Seed 001 eq. (22)."""
    p = SEED001_PLANT
    return DiscreteTF.from_factors(p["gain"], p["num_factors"], p["den_factors"], FS, delay=1)


def problem(schemes, *, plant=SEED000_PLANT, scan=(1587.3,), evaluation=None):
    raw = {"task": "compose", "name": "t", "plant": plant,
           "controller": {"kp": 0.1, "ki": 6000.0}, "scan": {"scan_hz": list(scan)},
           "certificate": {"grid_points": 257}, "scheme": schemes}
    if evaluation is not None:
        raw["evaluation"] = evaluation
    return raw


def scheme(name="s", *, inject="reference", im=None, delay=None, lowpass=None, learning=None,
           **extra):
    return {"name": name, "inject": inject, "internal_model": im or {"kind": "rc"},
            "delay": delay or {"kind": "round"}, "lowpass": lowpass or {"kind": "none"},
            "learning": learning or {"kind": "zpetc"}, **extra}


def build(raw, *, method="cvxpy"):
    """``(setup, solution, {scheme: {scan: Composition}})`` of a raw problem."""
    st = task.setup(synth.load_problem(raw).spec)
    sol = task.design(st, method=method, solver="CLARABEL", solver_options=None)
    return st, sol, sol.artifacts["compositions"]


@functools.cache
def small_fdfrc():
    """Seed 000's FDFRC structure (ZPETC, eq. 18, beta normalisation) with a small F(z,d)."""
    return build(problem([scheme("FDFRC", delay=dict(SMALL_VFD))]))


# --- the certificate is the seeds' condition in each special case ----------------------------


def test_small_gain_is_seed000_eq21():
    # seed 000 eq. (21)-(22): |F z^-N (1 - kc z^m C_i T)| = |F| |1 - kc B_u B_f / beta^2|
    _, _, comps = small_fdfrc()
    c = comps["FDFRC"][1587.3]
    w = np.linspace(0.0, np.pi, 513)
    inv = zpetc(feedback(seed000_plant(), pi_controller(0.1, 6000.0, FS)),
                normalisation="beta")
    f = vfd_response(c.G, -1, w, [c.d])[:, 0]
    expected = np.abs(f) * np.abs(1.0 - inv.product_response(w))
    np.testing.assert_allclose(small_gain(c.loop, w), expected, rtol=1e-7, atol=1e-10)


def test_small_gain_is_seed001_eq12_and_mrc_loop_is_seed001():
    # seed 001 Fig. 2 / eq. (7), (11): the rounded MRC built from components is the loop of
    # task mrc_lowpass exactly (same S on a grid), and at beta = 0 (CRC) the small-gain
    # function is eq. (12): |q| |P P_ZPET - z^-m| / |1 + P C|.
    a, i = 0.225025, 1  # mrc_lowpass's optimum for seed 001 (problems/mrc_lowpass.toml)
    lp = {"kind": "family", "a": a, "i": i}
    p = problem([scheme("MRC", inject="plant_input", lowpass=lp,
                        im={"kind": "mrc", "beta": 0.9},
                        learning={"kind": "zpetc", "normalisation": "dc"}),
                 scheme("CRC", inject="plant_input", lowpass=lp,
                        learning={"kind": "zpetc", "normalisation": "dc"})],
                plant=SEED001_PLANT, scan=(1000.0,))
    _, _, comps = build(p)
    plant, ctrl = seed001_plant(), pi_controller(0.1, 6000.0, FS)
    inv = zpetc(plant, normalisation="dc")
    from synth.filters.lowpass import family_taps
    from synth.tasks.contract import baseline_loop

    ref = mrc_build_loop(baseline_loop(plant, ctrl)[0], inv, family_taps(a, i), i, 50, "MRC",
                         0.9)
    w = np.linspace(0.01, np.pi, 777)
    np.testing.assert_allclose(comps["MRC"][1000.0].loop.sensitivity(w), ref.sensitivity(w),
                               rtol=1e-9, atol=1e-12)
    pw, cw = plant.frequency_response(w), ctrl.frequency_response(w)
    eq12 = (np.abs(family_response(a, i, w))
            * np.abs(pw * inv.frequency_response(w) - np.exp(-1j * w * 5))
            / np.abs(1 + pw * cw))
    np.testing.assert_allclose(small_gain(comps["CRC"][1000.0].loop, w), eq12, rtol=1e-8)


def test_all_d_check_matches_actual_d_and_bounds_it():
    # the F-independent factor g times |F(., d)| at the loop's own d is the loop's rho
    # (certify module docstring); the all-d check is >= the actual-d one (it contains it)
    design = synth.synthesize(problem([scheme("FDFRC", delay=dict(SMALL_VFD))]),
                              evaluate=False)
    actual = design.certificate["small_gain[FDFRC@1587.3Hz]"].value
    all_d = design.certificate["small_gain_all_d[FDFRC@1587.3Hz]"]
    assert all_d.value >= actual - 1e-12
    assert all_d.grid_points == (8 * 256 + 1) * (4 * 16 + 1)  # 8x omega, 4x d (design notes)


def test_small_gain_pass_means_stable_poles():
    # small gain (< 1) is sufficient for the full loop's stability (PluginLoop poles,
    # hidden modes excluded): every passing small-gain check has its pole check passing
    design = synth.synthesize(problem([
        scheme("FDFRC", delay=dict(SMALL_VFD)),
        scheme("LIFRC", delay={"kind": "lagrange", "order": 3},
               lowpass={"kind": "family", "a": 0.25, "i": 1}),
        scheme("RC", lowpass={"kind": "family", "a": 0.25, "i": 1}),
        scheme("Thiran+Butterworth", delay={"kind": "thiran", "order": 2},
               lowpass={"kind": "butterworth", "order": 2, "cutoff_hz": 8000.0})],
        scan=(1100.0,)), evaluate=False)
    names = [c.name for c in design.certificate.checks if c.name.startswith("small_gain[")]
    assert len(names) == 4
    for n in names:
        tag = n[len("small_gain"):]
        if design.certificate[n].passed:
            assert design.certificate[f"closed_loop_poles{tag}"].passed, tag


# --- components ----------------------------------------------------------------------------


def test_combined_design_meets_binding_bound():
    # the constraint binds (unconstrained worst 0.88 for seed 000's ZPETC factor):
    # after the active set, max |F| g <= bound on the verification grid (8x, 4x) and the
    # objective is no lower than the unconstrained WLS optimum
    st, _, comps = small_fdfrc()
    c = comps["FDFRC"][1587.3]
    sch = st.spec.schemes[0]
    g = f_independent_factor(st.baseline, sch, c.learning)
    free = design_combined(dataclasses.replace(sch.vfd, small_gain_bound=1.0), g)
    tight = design_combined(dataclasses.replace(sch.vfd, small_gain_bound=0.8), g)
    assert free["worst"] > 0.8 and free["constrained_points"] == 0
    assert tight["converged"] and tight["status"] == "optimal"
    assert tight["worst"] <= 0.8 * (1 + 1e-9)
    assert tight["objective"] >= free["objective"] * (1 - 1e-9)


def test_fir_inverse_learning_inverts_closed_loop():
    # seed 004 eq. (4)-(11) on seed 000's PI loop: the identified 40-tap FIR makes
    # |1 - z^q L T| small over the whole band (it is the small-gain factor g), and the
    # combined loop's rho is far below seed 000's ZPETC-based 0.75 at the same F
    p = problem([scheme("FIRinv", delay=dict(SMALL_VFD), learning=dict(FIRINV)),
                 scheme("FDFRC", delay=dict(SMALL_VFD))])
    design = synth.synthesize(p, evaluate=False)
    rho_fir = design.certificate["small_gain[FIRinv@1587.3Hz]"].value
    rho_zp = design.certificate["small_gain[FDFRC@1587.3Hz]"].value
    assert rho_fir < 0.1 < rho_zp  # measured 0.02 vs 0.75 (16384-sample record, 60 dB SNR)
    assert design.certificate.passed


# --- evaluation ----------------------------------------------------------------------------


def test_simulation_matches_prediction_with_aliases():
    # docs/design-notes.md, "The triangle's steady state": time simulation and the exact
    # periodic steady state agree on the same samples (the window of the last 10 periods;
    # at 1587.3 Hz the sample period is p = 500000 samples, over which the aliases beat, so
    # the whole-period rms differs from any 10-period window's); for the sampled triangle
    # at N = 31.5 the aliases are counted where they fold.  1 % allows the transient still
    # decaying after 40 periods.
    ev = {"range_um": 2.5, "periods": 40, "steady_periods": 10, "reference": "sampled"}
    d = synth.synthesize(problem([scheme("FIRinv", delay=dict(SMALL_VFD),
                                         learning=dict(FIRINV))], evaluation=ev))
    r = d.evaluation["scans"][0]["schemes"]["FIRinv"]
    assert r["e_rms_pct"] == pytest.approx(r["predicted"]["window_e_rms_pct"], rel=0.01)
    assert r["predicted"]["aliased_pct"] > 0.0


# --- bad input ---------------------------------------------------------------------------------


BAD = [
    (scheme(im={"kind": "mrc"}), r"scheme\[0\]\.internal_model\.kind: 'mrc'"),
    (scheme(im={"kind": "rc", "kc": 2.5}), r"scheme\[0\]\.internal_model\.kc"),
    (scheme(delay={**SMALL_VFD, "K": 16}), r"scheme\[0\]\.delay\.K: expected K < s_d"),
    (scheme(delay={**SMALL_VFD, "weights": [1.0, 2.0]}), r"scheme\[0\]\.delay\.weights"),
    (scheme(delay={"kind": "vfd", "design": "wls", "weight_exponent": 4.0}),
     r"scheme\[0\]\.delay\.weight_exponent"),
    (scheme(delay={"kind": "sinc"}), r"scheme\[0\]\.delay\.kind"),
    (scheme(lowpass={"kind": "family", "a": 0.25}), r"scheme\[0\]\.lowpass\.i: missing"),
    (scheme(learning={"kind": "fir_inverse", "taps": 10, "delay": 12}),
     r"scheme\[0\]\.learning\.delay"),
    (scheme(learning={"kind": "zpetc", "taps": 10}), r"scheme\[0\]\.learning\.taps: unknown"),
    (scheme(extra_key=1), r"scheme\[0\]\.extra_key: unknown key"),
    (scheme(learning={**FIRINV, "window": "hanm"}), r"scheme\[0\]\.learning\.window"),
    (scheme(delay={**SMALL_VFD, "desired": ["unity", "cos3", "zero"]}),
     r"scheme\[0\]\.delay\.desired: item 1"),
    # compose's former F(z,d) keys name the vfd vocabulary
    (scheme(delay={**{k: v for k, v in SMALL_VFD.items() if k != "K"}, "k": 4}),
     r"scheme\[0\]\.delay\.k: renamed K"),
    (scheme(delay={**SMALL_VFD, "desired": ["one", "q", "zero"]}),
     r"scheme\[0\]\.delay\.desired: item 0: 'one' is renamed 'unity'"),
    (scheme(delay={**SMALL_VFD, "desired": ["unity", "cos2", "zero"]}),
     r"scheme\[0\]\.delay\.desired: item 1: 'cos2' is renamed 'q'"),
    (scheme(delay={**SMALL_VFD, "weights": [1.0, 0.0, 1.0]}),
     r"scheme\[0\]\.delay\.weights: expected > 0"),
    (scheme(delay={**SMALL_VFD, "small_gain_margin": 0.05}),
     r"scheme\[0\]\.delay\.small_gain_margin: .*small_gain_bound"),
    (scheme(delay={**PAPER_VFD, "max_gain": 1.0}),
     r"scheme\[0\]\.delay\.max_gain: needs design = 'combined'"),
    (scheme(inject="plant_input", im={"kind": "mrc"},
            lowpass={"kind": "butterworth", "order": 2, "cutoff_hz": 9e3,
                     "delay_offset": "group_delay"}), r"scheme\[0\]\.lowpass\.delay_offset"),
]


@pytest.mark.parametrize(("bad", "match"), BAD)
def test_bad_combinations_name_the_key(bad, match):
    with pytest.raises(ProblemError, match=match):
        synth.load_problem(problem([bad]))


def test_period_too_short_names_the_learning_delay():
    # N~ = 31 at 1587.3 Hz cannot hold a lead m = 30 plus F's advance of 11 samples
    s = scheme(delay={**SMALL_VFD, "length": 24, "n1": -11},
               learning={**FIRINV, "delay": 30})
    with pytest.raises(ProblemError, match=r"scheme\[0\]\.learning\.delay"):
        synth.synthesize(problem([s]), evaluate=False)


def test_method_and_options():
    p = problem([scheme(delay=dict(SMALL_VFD))])
    with pytest.raises(ProblemError, match=r"scheme\[0\]\.delay\.design"):
        synth.synthesize(p, method="closed_form", evaluate=False)
    with pytest.raises(TypeError, match="unexpected option"):
        synth.synthesize(p, evaluate=False, bogus=1)


def test_stored_values_recertify_and_plot():
    # `synth check`: the certificate from stored JSON values equals the design's
    d = synth.synthesize(problem([scheme(delay=dict(SMALL_VFD))]), evaluate=False)
    stored = json.loads(json.dumps(d.to_dict()))
    again = recertify(task, d.problem, stored["design"])
    for a, b in zip(d.certificate.checks, again.checks, strict=True):
        assert a.name == b.name and a.value == pytest.approx(b.value, rel=1e-9)
    tables, meta = export_tables(task, stored)
    assert tables["s_G"].shape == (6, 5) and meta["s_m"] == 6
    fig = d.plot()
    assert len(fig.axes) == 3  # |S|, small gain vs its bound, certificate checks


# --- acceptance: the problem files (paper sizes) -----------------------------------------------


def assert_continuum(d, not_proven=()):
    """Every small-gain check of a shipped problem over the continuum: the refined value is
    at least the grid's (the sampled check's value) and within the stated between-points
    bound of it; proven except the checks named in ``not_proven`` (sampled, and saying so).
    """
    names = []
    for c in d.certificate.checks:
        if not c.name.startswith("small_gain") or c.name.endswith("_measured"):
            continue
        names.append(c.name)
        assert c.grid_value is not None and c.bound_between_points is not None, c.name
        assert c.grid_value <= c.value <= c.grid_value + c.bound_between_points, c.name
        if c.name in not_proven:
            assert c.proven is None and "sampled only: not proven" in c.description, c.name
        else:
            assert c.proven is True, c.name
    assert names


@functools.cache
def fir_inverse_design():
    return synth.synthesize(ROOT / "compose_fractional_fir_inverse.toml")


def test_acceptance_fractional_fir_inverse():
    d = fir_inverse_design()
    assert d.certificate.passed
    assert_continuum(d)
    row = d.evaluation["scans"][0]
    assert row["scan_hz"] == 1587.3
    s = row["schemes"]
    ours, two, fdfrc = s["FIRinv+F(z,d)"], s["FIRinv+F(z,d), 2 periods"], s["FDFRC (seed 000)"]
    # seed 000's FDFRC on the model: the compose task's brief quotes "about 0.40 %" (Table II
    # measured 0.505 % on hardware); measured here 0.457 %: 25 % tolerance for the reference
    # details
    assert fdfrc["e_rms_pct"] == pytest.approx(0.40, rel=0.25)
    for r in (ours, two):
        assert r["small_gain_max"] <= 0.95
    # target e_rms <= 0.10 %: met by the harmonics below Nyquist (in-band 0.034 %, exact over
    # the whole sample period) and by the two-period internal model (8e-5 %), but not by
    # the sampled triangle with a one-period model: its aliases (harmonics k >= 17 folded to
    # half-integer multiples of f_d, where |1 - h| ~ 2) carry 0.360 % -- the bound this test
    # shows
    assert ours["predicted"]["in_band_pct"] <= 0.10
    assert two["e_rms_pct"] <= 0.10
    assert ours["e_rms_pct"] > 0.10
    assert ours["predicted"]["aliased_pct"] >= 0.95 * ours["e_rms_pct"]
    assert all(t["aliased"] for t in ours["predicted"]["top"][:3])
    # ... there h = F z^-N~ ~ -1 (F ~ e^{-j w d} is short, it cannot flip sign between
    # harmonics), so |S| ~ 2 |S_0|: the aliased error is about twice the PI loop's own
    # (measured 0.360 % vs 0.183 %, ratio 1.96; exact steady state, whole sample period)
    ratio = ours["predicted"]["aliased_pct"] / ours["predicted"]["aliased_pi_pct"]
    assert 1.5 < ratio < 2.1
    # a lower learning gain trades in-band for aliased error (S = 2 S_0/(2 - kc z^m L T)
    # there), but no one-period scheme gets below the PI loop's own aliased error, 0.18 %
    # (measured: kc = 0.25 gives 0.208 %, FDFRC 0.457 %) -- above the 0.10 % target
    low = s["FIRinv+F(z,d), kc = 0.25"]
    assert low["e_rms_pct"] < ours["e_rms_pct"]
    floor = ours["predicted"]["aliased_pi_pct"]
    assert floor > 0.10
    for name, r in s.items():
        if "2 periods" not in name:
            assert r["e_rms_pct"] >= floor, name
    assert ours["e_rms_pct"] < fdfrc["e_rms_pct"]


def test_acceptance_mrc_fractional():
    d = synth.synthesize(ROOT / "compose_mrc_fractional.toml")
    assert d.certificate.passed
    assert_continuum(d)
    row = d.evaluation["scans"][0]
    assert row["N"] == pytest.approx(45.4545, abs=1e-4)  # fs/f_d not an integer
    s = row["schemes"]
    # F(z,d) in seed 001's MRC: 0.47 % vs 17.7 % with N rounded to 45 (beta = 0.9 makes
    # the internal-model peaks narrow, so the 0.45-sample rounding misses them); the
    # factor 10 is far inside the measured factor 37
    assert s["MRC+F(z,d)"]["e_rms_pct"] * 10 < s["MRC rounded"]["e_rms_pct"]
    assert s["MRC+F(z,d)"]["e_rms_pct"] < s["MRC+Lagrange"]["e_rms_pct"]
    assert s["MRC+F(z,d)"]["small_gain_max"] <= 0.95
    # plant-input FIR inverse (seed 004 on P, identified in the PI loop) in the same MRC:
    # certified and as good as P_ZPET within 20 % (measured 0.42 % vs 0.47 %)
    assert s["MRC FIRinv(P)+F(z,d)"]["e_rms_pct"] < 1.2 * s["MRC+F(z,d)"]["e_rms_pct"]
    v = d.values["schemes"][0]
    assert v["per_scan"][0]["n_int"] == 45 and v["per_scan"][0]["d"] == pytest.approx(
        0.4545, abs=1e-4)


def test_seed000_schemes_built_from_components_are_the_vfd_tasks_loops():
    # seed 000 Fig. 1 / Table I: RC (q, round(N)), LIFRC (Lagrange M = 3 with q,
    # floor(N) - 1) and FDFRC (F(z,d), floor(N)) assembled from named components give the
    # same sensitivity as the vfd task's loops at 1100 Hz (N = 45.45)
    from synth.harness import PluginLoop, pi_state_space
    from synth.tasks.vfd.schemes import rc_stages, scheme_filter

    paper_f = dict(PAPER_VFD)  # L = 6, N1 = -1, K = 10, 100/100, eq. (16)
    q = {"kind": "family", "a": 0.25, "i": 1}   # q(z) = 0.25 z^-1 + 0.5 + 0.25 z
    p = problem([scheme("RC", lowpass=q), scheme("LIFRC", lowpass=q,
                                                 delay={"kind": "lagrange", "order": 3}),
                 scheme("FDFRC", delay=paper_f)], scan=(1100.0,))
    _, _, comps = build(p)
    plant = seed000_plant()
    inv = zpetc(feedback(plant, pi_controller(0.1, 6000.0, FS)), normalisation="beta")
    G = comps["FDFRC"][1100.0].G
    w = np.linspace(0.01, np.pi, 911)
    for name in ("RC", "LIFRC", "FDFRC"):
        filt = scheme_filter(name, FS / 1100.0, q_taps=[0.25, 0.5, 0.25], G=G)
        ref = PluginLoop(plant, pi_state_space(0.1, 6000.0, FS), rc=rc_stages(filt, inv, 1.0),
                         fs_hz=FS)
        np.testing.assert_allclose(comps[name][1100.0].loop.sensitivity(w), ref.sensitivity(w),
                                   rtol=1e-8, atol=1e-12, err_msg=name)


def test_butterworth_delay_offset_seed003():
    # seed 003 Sec. 4.2.2: a causal Q in the delay loop needs the delay shortened by its phase
    # lag (tau_p - delta).  With delta = Q's DC group delay the Thiran + Butterworth RC on
    # seed 000's stage tracks 10x better than without (measured 0.32 % vs 3.7 % at 1100 Hz);
    # both certified (the FIR inverse keeps rho ~ 0.02)
    ev = {"range_um": 2.5, "periods": 40, "steady_periods": 10, "reference": "harmonics"}
    bw = {"kind": "butterworth", "order": 2, "cutoff_hz": 12000.0}
    th = {"kind": "thiran", "order": 2}
    d = synth.synthesize(problem(
        [scheme("offset", delay=th, lowpass=bw, learning=dict(FIRINV)),
         scheme("none", delay=th, lowpass={**bw, "delay_offset": "none"},
                learning=dict(FIRINV))], scan=(1100.0,), evaluation=ev))
    r = d.evaluation["scans"][0]["schemes"]
    assert d.certificate.passed
    assert 10 * r["offset"]["e_rms_pct"] < r["none"]["e_rms_pct"]


def test_fir_fit_cvxpy_matches_closed_form():
    # seed 004 eq. (11) / the joint LS: the CVXPY fit (Clarabel) and the Cholesky closed form
    # of the fir_inverse task give the same 40 taps (1e-6 of the largest: solver tolerance)
    p = problem([scheme(lowpass={"kind": "family", "a": 0.25, "i": 1},
                        learning=dict(FIRINV))])
    a = synth.synthesize(p, method="cvxpy", evaluate=False)
    b = synth.synthesize(p, method="closed_form", evaluate=False)
    ta = np.asarray(a.values["schemes"][0]["learning"]["stages"][0][0])
    tb = np.asarray(b.values["schemes"][0]["learning"]["stages"][0][0])
    assert ta.size == 40
    np.testing.assert_allclose(ta, tb, rtol=0, atol=1e-6 * np.max(np.abs(tb)))


# --- status: a failed F(z,d) is a status, not an exception --------------------------------------


def test_infeasible_combined_design_is_a_status(monkeypatch):
    # The combined program itself is always feasible (G = 0 meets |F| g <= gamma for every
    # gamma > 0: a tiny small_gain_bound gives an optimal F ~ 0, measured status 'optimal'
    # at 1e-9), so the solver's "infeasible" is simulated here: the design reports it as
    # its status, names the scheme and what to relax, keeps JSON values (G None), and the
    # certificate still holds what can be checked -- the baseline and the other schemes.
    from synth.tasks.compose import components

    def infeasible(v, factor, **_):
        return {"G": None, "status": "infeasible", "objective": None, "rounds": 1,
                "converged": False, "constrained_points": 0, "worst": None, "seconds": 0.0}

    monkeypatch.setattr(components, "design_combined", infeasible)
    ev = {"range_um": 2.5, "periods": 40, "steady_periods": 10, "reference": "sampled"}
    d = synth.synthesize(problem([scheme("tight", delay={**SMALL_VFD, "small_gain_bound": 1e-6}),
                                  scheme("RC", lowpass={"kind": "family", "a": 0.25, "i": 1})],
                                 evaluation=ev))
    assert d.status == "infeasible" and d.success is False
    assert "'tight'" in d.message and "scheme[0].delay.small_gain_bound" in d.message
    stored = json.loads(json.dumps(d.to_dict()))
    assert stored["design"]["schemes"][0]["G"] is None
    assert stored["design"]["schemes"][0]["status"] == "infeasible"
    names = [c.name for c in d.certificate.checks]
    assert names[0] == "baseline_stability" and "small_gain[RC@1587.3Hz]" in names
    assert not any("tight" in n for n in names)
    assert d.evaluation == {}
    again = recertify(task, d.problem, stored["design"])
    assert [c.name for c in again.checks] == names


# --- seed 003's continuous stage, sampled for the DSP ------------------------------------------

SEED003_PLANT = {"kind": "continuous", "num": [2.17e6], "den": [1.0, 144.0, 1.96e7]}


def test_continuous_stage_needs_its_digital_implementation():
    # seed 003 eq. (3) is continuous; the DSP's rate is the [digital] table's (and only there)
    raw = problem([scheme()], plant=SEED003_PLANT, scan=(100.0,))
    with pytest.raises(ProblemError, match=r"digital: a continuous plant needs a \[digital\]"):
        synth.load_problem(raw)
    with pytest.raises(ProblemError, match=r"digital: expected no \[digital\] table"):
        synth.load_problem({**problem([scheme()]), "digital": {"fs_hz": 50e3}})
    with pytest.raises(ProblemError, match=r"digital\.filter_cutoff_hz: missing"):
        synth.load_problem({**raw, "digital": {"fs_hz": 1e5, "filter_order": 2}})


def test_dsp_plant_is_the_zoh_of_the_filtered_stage():
    # seed 003 Fig. 5a / Sec. 5.2: the DSP sees G-bar = W_r G W_a sampled by a ZOH at fs
    from synth.lti import ContinuousTF, butterworth

    st = task.setup(synth.load_problem(ROOT / "compose_continuous_stage.toml").spec)
    w = butterworth(2, 2 * np.pi * 745.03)
    ref = (w * ContinuousTF([2.17e6], [1.0, 144.0, 1.96e7]) * w).discretize(1e5, "zoh")
    om = np.linspace(0.0, np.pi, 257)
    np.testing.assert_allclose(st.plant.frequency_response(om), ref.frequency_response(om),
                               rtol=1e-12)
    # the ZOH keeps the DC gain b0/a0 = 2.17e6/1.96e7 um/V (Table 1) -- to 1e-5: six poles
    # within 0.05 of z = 1 make den(1) ~ 1e-10 of its coefficients in transfer-function
    # form (measured 1.2e-6 relative)
    assert abs(st.plant.frequency_response([0.0])[0]) == pytest.approx(2.17e6 / 1.96e7,
                                                                        rel=1e-5)
    assert st.fs_hz == 1e5 and st.baseline_check.passed


@functools.cache
def continuous_design():
    return synth.synthesize(ROOT / "compose_continuous_stage.toml")


def test_acceptance_continuous_stage():
    # seed 003's stage and PI law (k_p = 1, k_i = 8397.93, W_r = W_a at 745 Hz) in the DSP
    # at 100 kHz, RC at the 100 Hz scan of Table 5 (N = 1000): both schemes certified, the
    # simulation (60 periods) at the exact periodic steady state on its last 10 periods to
    # 1e-6 relative (measured 3e-8 Thiran, 1.5e-7 F(z,d): the transient left after 50
    # periods), and RC far below the PI-only error (measured 0.150 % / 0.157 % vs 19.6 %)
    d = continuous_design()
    assert d.status == "optimal" and d.certificate.passed
    assert_continuum(d)
    row = d.evaluation["scans"][0]
    assert row["N"] == pytest.approx(1000.0)
    for name in ("Thiran+Butterworth", "F(z,d)+Butterworth"):
        r = row["schemes"][name]
        assert r["e_rms_pct"] == pytest.approx(r["predicted"]["window_e_rms_pct"], rel=1e-6)
        assert r["e_rms_pct"] < 0.1 * row["PI"]["predicted_e_rms_pct"], name


@pytest.mark.parametrize("reference", ["harmonics", "sampled"])
def test_scan_rate_without_a_sample_period(reference):
    """compose at 1171.9871 Hz (N = 42.6626, no sample period of at most 2**22 samples): the
    prediction is the almost periodic steady state (series_steady_state: the reference's
    harmonics at their folded frequencies, powers added) and agrees with the simulated
    e_rms over 817 periods (ten beats of its nearly coinciding aliases) to 1e-3 for every
    scheme; in-band and aliased parts add up."""
    raw = synth.problem.read_toml(ROOT / "compose_mrc_fractional.toml")
    raw["scan"]["scan_hz"] = [1171.9871]  # its slowest alias beat: 81.68 periods, ten of
    raw["evaluation"].update(periods=1000, steady_periods=817, reference=reference)  # them
    if reference == "sampled":
        raw["evaluation"].pop("harmonics")
    d = synth.synthesize(synth.load_problem(raw))
    row = d.evaluation["scans"][0]
    for name, r in row["schemes"].items():
        pred = r["predicted"]
        assert pred["steady_state"]["kind"] == "almost periodic" and pred["samples"] is None
        assert r["e_rms_pct"] == pytest.approx(pred["e_rms_pct"], rel=1e-3), name
        assert pred["in_band_pct"] ** 2 + pred["aliased_pct"] ** 2 == pytest.approx(
            pred["e_rms_pct"] ** 2, rel=1e-12)
        assert (pred["aliased_pct"] > 0) == (reference == "sampled")
