"""Task fir_inverse (seed 004): paper-size acceptance tests and invariants.

The paper-size designs (3x3, p = 400, 4001 frequency samples, seed 004 Sec. III)
share one identification (module-scope fixtures).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

import synth
from synth.filters import fir_inverse as F
from synth.filters import fir_inverse_joint as FJ
from synth.lti import fir_response
from synth.measured.identify import etfe
from synth.tasks.fir_inverse.experiment import run_experiments
from synth.tasks.fir_inverse.mimo_stage import ModalPlant
from synth.tasks.runner import export_tables, recertify

PROBLEM = Path(__file__).resolve().parents[1] / "problems" / "mimo_fir_inverse.toml"


def raw_problem() -> dict:
    with open(PROBLEM, "rb") as fh:
        return tomllib.load(fh)


@pytest.fixture(scope="module")
def paper():
    """The seed-004 set-up as shipped: element-wise LS (eq. 11), Hann window."""
    return synth.synthesize(PROBLEM, method="closed_form")


@pytest.fixture(scope="module")
def estimate(paper):
    return paper.artifacts["estimate"]


@pytest.fixture(scope="module")
def paper_cvxpy(estimate):
    return synth.synthesize(PROBLEM, method="cvxpy", estimate=estimate)


@pytest.fixture(scope="module")
def paper_unwindowed(estimate):
    return synth.synthesize(PROBLEM, method="closed_form", window="none", estimate=estimate)


@pytest.fixture(scope="module")
def paper_joint(estimate):
    """Beyond the seed: the joint fit of the product G F (no window: it is the LS optimum)."""
    return synth.synthesize(PROBLEM, method="closed_form", fit="joint", window="none",
                            estimate=estimate)


# ------------------------------------------------------------------ acceptance (paper size)


def test_cvxpy_agrees_with_closed_form_at_paper_size(paper, paper_cvxpy):
    # Acceptance: 1e-6 relative in objective at 3x3, p = 400, 4001 samples.
    assert paper.values["taps_count"] == 400
    assert paper.values["identification"]["frequency_samples"] == 4001
    assert np.asarray(paper.values["taps"]).shape == (3, 3, 400)
    assert paper_cvxpy.status == "optimal"
    rel = abs(paper_cvxpy.objective - paper.objective) / paper.objective
    assert rel < 1e-6
    # The same taps, and eq. (11) evaluated directly at the CVXPY taps is no better than at
    # the closed form's (the closed form is the minimiser; 1e-9 relative allows rounding).
    a_cf, a_cv = paper.artifacts["fit"].taps, paper_cvxpy.artifacts["fit"].taps
    assert np.linalg.norm(a_cv - a_cf) / np.linalg.norm(a_cf) < 1e-6
    est = paper.artifacts["estimate"]
    H = np.linalg.inv(est.G)
    j_cf = F.elementwise_objective(est.omega, H, a_cf, 200)
    j_cv = F.elementwise_objective(est.omega, H, a_cv, 200)
    assert j_cv >= j_cf * (1 - 1e-9)
    assert j_cf == pytest.approx(paper.objective, rel=1e-9)


def test_delay_by_eq9_and_output_keys(paper):
    d = paper.to_dict()
    assert d["design"]["delay"] == 200  # eq. (9): p/2 for p = 400
    assert np.asarray(d["design"]["taps"]).shape == (3, 3, 400)  # [outputs][inputs][p]
    ev = d["evaluation"]
    assert set(ev["tracking"]) == {"u_z", "u_theta_x", "u_theta_y"}
    for axis in ev["tracking"].values():
        assert {"ol_e_max_pct", "ol_e_rms_pct", "ff_e_max_pct", "ff_e_rms_pct"} <= set(axis)
    assert isinstance(ev["cross_coupling_reduction_db"], float)
    assert isinstance(ev["diag_error_db"], float)


def test_cross_coupling_reduction_and_unity_diagonal(paper):
    # Seed 004 Sec. V-B: 50-100 dB cross-coupling reduction at the first resonance; Fig. 4:
    # unity diagonal.  Our acceptance bounds: >= 50 dB every pair, 1 dB in band.
    ev = paper.evaluation
    assert len(ev["reduction_db_pairs"]) == 6
    assert min(ev["reduction_db_pairs"].values()) >= 50.0
    assert ev["cross_coupling_reduction_db"] == min(ev["reduction_db_pairs"].values())
    assert ev["diag_error_db"] <= 1.0
    # The first resonance is the stand-in's lowest mode: 1200 Hz, zeta = 0.015, whose peak
    # sits ~0.3 Hz lower; 2 Hz allows for the 0.31 Hz grid and the neighbouring modes.
    assert ev["first_resonance_hz"] == pytest.approx(1200.0, abs=2.0)
    assert paper.certificate.passed


def test_feedforward_beats_open_loop_table1(paper):
    # Seed 004 Table I layout: e_rms (and e_max) of FF below OL on every axis; Fig. 6: the
    # coupling into the other axes shrinks too.
    for name, axis in paper.evaluation["tracking"].items():
        assert axis["ff_e_rms_pct"] < axis["ol_e_rms_pct"], name
        assert axis["ff_e_max_pct"] < axis["ol_e_max_pct"], name
        for other, ol in axis["ol_coupling_pct"].items():
            assert axis["ff_coupling_pct"][other] < ol, (name, other)


def test_hann_window_reduces_product_error(paper, paper_unwindowed):
    # Seed 004 Fig. 4 / Sec. V-A: the Hann window counteracts the truncation distortion.
    h, n = paper.evaluation, paper_unwindowed.evaluation
    assert h["product_objective_true"] < n["product_objective_true"]
    assert h["product_error_rms_band"] < n["product_error_rms_band"]
    # The windowed and unwindowed designs share one LS fit.
    assert np.allclose(paper.artifacts["unwindowed_taps"], paper_unwindowed.values["taps"])


def test_joint_fit_no_worse_than_elementwise(paper, paper_unwindowed, paper_joint):
    # Invariant: on the estimate the joint fit minimises the product error, so no
    # element-wise filter (windowed or not) can beat it (1e-9 relative for rounding).
    j = paper_joint.evaluation["product_objective_estimate"]
    for d in (paper, paper_unwindowed):
        assert j <= d.evaluation["product_objective_estimate"] * (1 + 1e-9)
    # Measured on the true plant too (README: element-wise vs joint).
    assert paper_joint.evaluation["product_objective_true"] <= \
        paper.evaluation["product_objective_true"]
    assert paper_joint.evaluation["product_error_rms_band"] <= \
        paper.evaluation["product_error_rms_band"]
    assert paper_joint.values["identification"]["regularised_frequencies"] == 0


def test_certify_round_trip(paper):
    d = paper.to_dict()
    problem = synth.load_problem(d["problem"]["raw"])
    cert = recertify(synth.tasks.get_task("fir_inverse"), problem, d["design"])
    for c in cert.checks:
        stored = paper.certificate[c.name]
        assert c.value == pytest.approx(stored.value, rel=1e-9, abs=1e-12)
        # Verification grid 8x denser than the 4001-point fit grid (design notes, certificate
        # grids); the band checks count its points inside evaluation.band_hz = [0, 1500] Hz.
        if c.name != "residual_coupling_db":
            f = np.linspace(0.0, np.pi, 8 * 4000 + 1) * 20e3 / (2 * np.pi)
            assert c.grid_points == np.count_nonzero(f <= 1500.0)
            assert c.proven and c.grid_value <= c.value <= c.grid_value + \
                c.bound_between_points < c.bound


def test_export_tables(paper):
    tables, meta = export_tables(synth.tasks.get_task("fir_inverse"), paper.to_dict())
    assert sorted(tables) == [f"f_{i}_{j}" for i in range(3) for j in range(3)]
    assert all(t.shape == (400,) for t in tables.values())
    assert meta["delay"] == 200 and meta["fs_hz"] == 20000.0


# ------------------------------------------------------------------ invariants (small sizes)


def small_problem(**changes) -> dict:
    raw = raw_problem()
    raw["identification"].update(frequency_samples=257, record_s=1.0)
    raw["filter"]["taps"] = 64
    for section, values in changes.items():
        raw[section].update(values)
    return raw


def test_plot():
    import matplotlib.pyplot as plt

    fig = synth.synthesize(small_problem(), method="closed_form").plot()
    # 3x3 responses (Fig. 4) + 3 tracking panels (Fig. 6) + the certificate checks
    assert len(fig.axes) == 13
    plt.close(fig)


def test_stand_in_features():
    # Stand-in plant requirements: lightly damped modes, cross-coupling in every pair, an NMP
    # zero in at least one element -- checked on the plant the problem file defines.
    spec = synth.load_problem(PROBLEM).spec
    g = spec.plant
    assert np.all(g.damping <= 0.05)
    zeros = g.element_zeros()
    assert any(np.any(np.abs(z) > 1) for z in zeros.values())
    assert np.any(np.abs(g.transmission_zeros()) > 1)  # the MIMO plant is NMP too
    w1 = 2 * np.pi * g.mode_hz[0] / g.fs_hz
    G1 = g.frequency_response(np.array([w1]))[0]
    off = np.abs(G1[~np.eye(3, dtype=bool)])
    assert np.all(off > 0.05 * np.abs(np.diag(G1)).max())  # coupling >= -26 dB everywhere


def test_plant_impulse_response_matches_frequency_response():
    # Time/frequency agreement: the DFT of the simulated impulse response (8000 samples;
    # the slowest mode decays by e^-45 in that time) equals G on the 4001-point grid.
    g = synth.load_problem(PROBLEM).spec.plant
    n = 8000
    u = np.zeros((n, 3))
    u[0, 1] = 1.0
    h = g.simulate(u)
    G = g.frequency_response(np.pi * np.arange(4001) / 4000)
    assert np.allclose(np.fft.rfft(h, axis=0), G[:, :, 1], atol=1e-9)


def test_multisine_etfe_is_leakage_free():
    # With whole periods of a flat multisine and no measurement noise, the ETFE is exact:
    # no leakage, no noise (1e-8 relative: rounding in lfilter and the FFTs; the dropped
    # first period of 8000 samples lets the slowest mode, tau = 133 samples, settle).
    g = ModalPlant(20e3, [1200.0, 2100.0], [0.02, 0.02], [[1.0, 0.3], [0.2, 1.0]],
                   [[1.0, 0.1], [0.4, 0.9]], amplifier_hz=9000.0, delay=1)
    u, y = run_experiments(g, record_samples=3 * 8000, snr_db=300.0, seed=1, period=8000)
    est = etfe(u, y, fs_hz=20e3, frequency_samples=4001, window="boxcar", overlap=0.0)
    G = g.frequency_response(est.omega)
    assert np.max(np.abs(est.G - G)) < 1e-8 * np.max(np.abs(G))


def test_random_noise_etfe_accuracy(estimate):
    # Welch-averaged H1 estimate from 40 s records at 60 dB SNR (the problem file): median
    # relative error well below 1 % (measured 0.2 %; 0.5 % allows another noise realisation).
    spec = synth.load_problem(PROBLEM).spec
    G = spec.plant.frequency_response(estimate.omega)
    assert np.median(np.abs(estimate.G - G) / np.abs(G)) < 5e-3
    assert estimate.segments == 199  # 800000 samples, 8000-sample segments, 50 % overlap


def _stacked_joint(omega, G, p, q):
    """The joint LS written out densely (reference for the structured solver)."""
    M, n, _ = G.shape
    E = np.exp(-1j * np.outer(omega, np.arange(p)))
    rows, rhs = [], []
    for j in range(n):
        A = np.zeros((M * n, n * p), complex)
        b = np.zeros(M * n, complex)
        for i in range(n):
            for lcol in range(n):
                A[i::n, lcol * p:(lcol + 1) * p] = G[:, i, lcol][:, None] * E
            if i == j:
                b[i::n] = np.exp(-1j * omega * q)
        rows.append(np.vstack([A.real, A.imag]))
        rhs.append(np.concatenate([b.real, b.imag]))
    return rows, rhs


def test_joint_fit_matches_dense_lstsq_and_cvxpy():
    rng = np.random.default_rng(3)
    M, n, p, q = 65, 2, 8, 4
    omega = np.linspace(0, np.pi, M)
    G = rng.standard_normal((M, n, n)) + 1j * rng.standard_normal((M, n, n))
    G[0].imag = 0
    G[-1].imag = 0  # a real plant is real at DC and Nyquist
    fit = FJ.fit_joint(omega, G, p, q)
    rows, rhs = _stacked_joint(omega, G, p, q)
    obj = 0.0
    for j in range(n):
        x, res, *_ = np.linalg.lstsq(rows[j], rhs[j], rcond=None)
        assert np.allclose(fit.taps[:, j, :].reshape(-1), x, rtol=1e-9, atol=1e-11)
        obj += float(np.sum((rows[j] @ x - rhs[j]) ** 2))
    assert fit.objective == pytest.approx(obj, rel=1e-9)
    assert FJ.product_objective(omega, G, fit.taps, q) == pytest.approx(obj, rel=1e-9)
    cv = FJ.fit_joint_cvxpy(omega, G, p, q)
    assert cv.status == "optimal"
    assert cv.objective == pytest.approx(obj, rel=1e-6)  # the acceptance: 1e-6 in objective


def test_elementwise_fit_matches_lstsq():
    rng = np.random.default_rng(5)
    M, p, q = 129, 16, 8
    omega = np.linspace(0, np.pi, M)
    H = rng.standard_normal((M, 2, 2)) + 1j * rng.standard_normal((M, 2, 2))
    fit = F.fit_elementwise(omega, H, p, q)
    E = np.exp(-1j * np.outer(omega, np.arange(p) - q))  # eq. (10), centred basis
    A = np.vstack([E.real, E.imag])
    for i in range(2):
        for j in range(2):
            b = np.concatenate([H[:, i, j].real, H[:, i, j].imag])
            x = np.linalg.lstsq(A, b, rcond=None)[0]
            assert np.allclose(fit.taps[i, j], x, rtol=1e-10, atol=1e-12)


def test_tap_energy_regulariser_cvxpy_and_monotone():
    rng = np.random.default_rng(7)
    M, p, q = 129, 16, 8
    omega = np.linspace(0, np.pi, M)
    H = rng.standard_normal((M, 2, 2)) + 1j * rng.standard_normal((M, 2, 2))
    energies = []
    for lam in (0.0, 10.0, 100.0):
        cf = F.fit_elementwise(omega, H, p, q, tap_energy=lam)
        energies.append(float(np.sum(cf.taps**2)))
        if lam > 0:  # CVXPY sees the regulariser explicitly: a non-trivial check
            cv = F.fit_elementwise_cvxpy(omega, H, p, q, tap_energy=lam)
            assert cv.objective == pytest.approx(cf.objective, rel=1e-6)
            assert cf.objective == pytest.approx(
                F.elementwise_objective(omega, H, cf.taps, q, tap_energy=lam), rel=1e-9)
    assert energies[0] > energies[1] > energies[2]  # more weight, less tap energy


def test_window_centred_on_delay():
    g = F.window_values(400, 200, "hann")
    assert g[200] == 1.0
    assert np.allclose(g[200 - np.arange(1, 200)], g[200 + np.arange(1, 200)])
    assert np.array_equal(F.window_values(10, 5, "none"), np.ones(10))
    k = F.window_values(11, 6, ("kaiser", 8.0))  # eq. (9) for odd p: q = (p + 1)/2
    assert k[6] == 1.0 and F.eq9_delay(11) == 6


def test_small_design_methods_and_options():
    p = synth.load_problem(small_problem())
    d = synth.synthesize(p, method="closed_form")
    assert np.asarray(d.values["taps"]).shape == (3, 3, 64) and d.values["delay"] == 32
    d2 = synth.synthesize(p, method="closed_form", taps=33, estimate=d.artifacts["estimate"])
    assert d2.values["delay"] == 17  # eq. (9), odd p
    with pytest.raises(TypeError, match="unexpected option"):
        synth.synthesize(p, method="closed_form", windw="hann")


# ------------------------------------------------------------------ bad input


def _singular_plant_problem():
    raw = small_problem()
    shapes = raw["plant"]["input_shapes"]
    for row in shapes:
        row[2] = row[1]  # u_theta_y acts exactly as u_theta_x: G(k) singular everywhere
    return raw


BAD = [
    ("non-square plant", {"plant": {"input_shapes": [[0.9, 0.3], [0.2, 0.9], [0.1, 0.2],
                                                     [0.06, -0.05], [0.02, 0.03]]}},
     "square plant"),
    ("p above the frequency samples", {"filter": {"taps": 300}},
     r"at most identification.frequency_samples = 257"),
    ("unknown window", {"filter": {"window": "no_such_window"}}, "get_window"),
    ("mode above Nyquist", {"plant": {"mode_hz": [1200.0, 1900.0, 2100.0, 4200.0, 12000.0]}},
     "below fs/2"),
    ("overdamped", {"plant": {"damping": [0.015, 0.02, 0.02, 0.03, 1.5]}}, "lightly damped"),
    ("band beyond Nyquist", {"evaluation": {"band_hz": [0.0, 12000.0]}}, "within"),
    ("bad delay", {"filter": {"delay": 64}}, r"'eq9' or an integer in \[0, 63\]"),
    ("unknown key", {"filter": {"tapz": 4}}, "unknown key"),
    ("bad fit", {"filter": {"fit": "magic"}}, "expected one of"),
    ("short record", {"identification": {"record_s": 0.01}}, "at least one Welch segment"),
    ("triangle period", {"evaluation": {"triangle_hz": 30.0}}, "whole number of samples"),
]


@pytest.mark.parametrize("case, changes, match", BAD, ids=[b[0] for b in BAD])
def test_bad_problem(case, changes, match):
    with pytest.raises(synth.ProblemError, match=match):
        synth.load_problem(small_problem(**changes))


def test_taps_option_above_frequency_samples():
    p = synth.load_problem(small_problem())
    with pytest.raises(synth.ProblemError, match="frequency_samples = 257"):
        synth.synthesize(p, method="closed_form", taps=258)


def test_nan_in_measured_data():
    u = np.random.default_rng(0).standard_normal((2, 1024, 2))
    y = u.copy()
    y[1, 17, 0] = np.nan
    with pytest.raises(synth.ProblemError, match=r"y has 1 non-finite.*experiment 1, sample 17"):
        etfe(u, y, fs_hz=1e3, frequency_samples=65)
    with pytest.raises(synth.ProblemError, match="square plant"):
        etfe(u, u[:, :, :1], fs_hz=1e3, frequency_samples=65)


def test_ill_conditioned_plant_warns_and_regularises():
    from synth.tasks.fir_inverse import IllConditionedWarning

    p = synth.load_problem(_singular_plant_problem())
    with pytest.warns(IllConditionedWarning, match="ill-conditioned at .* cond_max = 10000"):
        d = synth.synthesize(p, method="closed_form", evaluate=False)
    info = d.values["identification"]
    assert info["regularised_frequencies"] > 0 and info["cond_max"] > 1e4
    assert np.all(np.isfinite(d.values["taps"]))
    # The regularised inverse keeps |H| below cond_max / (2 s_max) in the weak direction.
    from synth.measured.identify import inverse

    G = d.artifacts["estimate"].G
    with pytest.warns(IllConditionedWarning):
        H, cond, reg = inverse(G, cond_max=1e4)
    smax = np.linalg.svd(G, compute_uv=False)[:, 0]
    hmax = np.linalg.svd(H, compute_uv=False)[:, 0]
    assert np.all(hmax[reg] <= 1e4 / (2 * smax[reg]) * (1 + 1e-9))



def _records_problem(tmp_path, u, y):
    path = tmp_path / "records.npz"
    np.savez(path, u=u, y=y)
    raw = small_problem()
    ident = raw["identification"]
    for key in ("record_s", "snr_db", "seed"):
        ident.pop(key)
    ident["data"] = str(path)
    return raw


def test_measured_records_give_the_simulated_design(tmp_path):
    # Invariant: records saved to a file and read back through identification.data give
    # the same ETFE (and taps) as the simulated experiments they came from.
    sim = synth.load_problem(small_problem())
    idn = sim.spec.identification
    u, y = run_experiments(sim.spec.plant, record_samples=int(idn.record_s * 20e3),
                           snr_db=idn.snr_db, seed=idn.seed)
    d_sim = synth.synthesize(sim, method="closed_form", evaluate=False)
    d_file = synth.synthesize(_records_problem(tmp_path, u, y), method="closed_form",
                              evaluate=False)
    assert np.array_equal(d_file.artifacts["estimate"].G, d_sim.artifacts["estimate"].G)
    assert np.array_equal(np.asarray(d_file.values["taps"]), np.asarray(d_sim.values["taps"]))


def test_nan_in_measured_file(tmp_path):
    u = np.random.default_rng(0).standard_normal((3, 600, 3))
    y = u.copy()
    y[2, 5, 1] = np.nan
    with pytest.raises(synth.ProblemError,
                       match=r"identification\.data: measured data: y has 1 non-finite"):
        synth.load_problem(_records_problem(tmp_path, u, y))
    with pytest.raises(synth.ProblemError, match=r"identification\.data: .*square plant"):
        synth.load_problem(_records_problem(tmp_path, u, u[:, :, :2]))
    with pytest.raises(synth.ProblemError, match=r"identification\.data: no such data file"):
        raw = _records_problem(tmp_path, u, u)
        raw["identification"]["data"] = str(tmp_path / "missing.npz")
        synth.load_problem(raw)


def test_electrode_map_eq1_eq2():
    from synth.tasks.fir_inverse.jacobian import J_EQ1_AS_PRINTED, J

    # Seed 004 eq. (2) rows 1-6 (where eq. 1 and eq. 2 agree): v = J u term by term.
    ux, uy, uz, utx, uty = np.eye(5)
    eq2 = [ux + uz + uty, ux - uz - uty, -ux + uz - uty, -ux - uz + uty,
           uy + uz + utx, uy - uz - utx]
    assert np.array_equal(J[:6], np.array(eq2))
    # Invariant of the consistent reading: each input drives its own orthogonal pattern.
    assert np.array_equal(J.T @ J, np.diag([4.0, 4.0, 8.0, 4.0, 4.0]))
    # Eq. (1) as printed couples u_theta_y into the y electrodes (off-diagonal Gram).
    gram = J_EQ1_AS_PRINTED.T @ J_EQ1_AS_PRINTED
    assert np.count_nonzero(gram - np.diag(np.diag(gram))) > 0
    # Translations: '+' electrodes one sign, '-' electrodes the other (Sec. II).
    assert np.array_equal(J[:, 0], [1, 1, -1, -1, 0, 0, 0, 0])
    assert np.array_equal(J[:, 1], [0, 0, 0, 0, 1, 1, -1, -1])


def test_tracking_time_simulation_matches_frequency_prediction(paper):
    # design notes (the triangle's steady state): a triangle is broadband; the steady-state
    # error is the sum over its harmonics of |T_jj - 1|^2 |R_k|^2 (and |T_ij|^2 |R_k|^2 off
    # the diagonal), with T = G F z^q on the true plant.  Time simulation and this
    # prediction must agree
    # (1e-6 relative: the 4-period simulation has settled to ~e^-20 of the slowest mode).
    spec = paper.artifacts["spec"]
    g, ev = spec.plant, spec.evaluation
    taps, q = np.asarray(paper.values["taps"]), paper.values["delay"]
    per = int(g.fs_hz / ev.triangle_hz)
    omega = 2 * np.pi * np.arange(per // 2 + 1) / per
    T = ((g.frequency_response(omega) @ fir_response(taps, omega))
         * np.exp(1j * omega * q)[:, None, None])
    t = np.arange(per) / g.fs_hz
    from scipy.signal import sawtooth

    r = ev.amplitude * sawtooth(2 * np.pi * ev.triangle_hz * t + np.pi / 2, width=0.5)
    R = np.fft.rfft(r)
    for j, name in enumerate(g.inputs):
        e = np.fft.irfft((T[:, j, j] - 1) * R, n=per)
        pred = 100 * np.sqrt(np.mean(e**2)) / (2 * ev.amplitude)
        assert paper.evaluation["tracking"][name]["ff_e_rms_pct"] == pytest.approx(pred, rel=1e-6)
        for i in range(3):
            if i != j:
                y = np.fft.irfft(T[:, i, j] * R, n=per)
                pred = 100 * np.max(np.abs(y)) / (2 * ev.amplitude)
                got = paper.evaluation["tracking"][name]["ff_coupling_pct"][g.outputs[i]]
                assert got == pytest.approx(pred, rel=1e-6)


def test_weight_trades_error_between_bands():
    # Two-objective LS invariant: raising W(k) on a band cannot raise that band's residual
    # (the trade-off curve of ||e_A||^2 + w ||e_B||^2 is monotone in w).
    rng = np.random.default_rng(11)
    M, p, q = 129, 16, 8
    omega = np.linspace(0, np.pi, M)
    H = rng.standard_normal((M, 2, 2)) + 1j * rng.standard_normal((M, 2, 2))
    band = omega < 1.0
    errs = []
    for w_band in (1.0, 10.0, 100.0):
        w = np.where(band, w_band, 1.0)
        f = F.fit_elementwise(omega, H, p, q, weight=w)
        E = fir_response(f.taps, omega) - H * np.exp(-1j * omega * q)[:, None, None]
        errs.append(float(np.sum(np.abs(E[band]) ** 2)))
        cv = F.fit_elementwise_cvxpy(omega, H, p, q, weight=w)
        assert cv.objective == pytest.approx(f.objective, rel=1e-6)
    assert errs[0] >= errs[1] >= errs[2]


def test_weight_bands_in_problem():
    p = synth.load_problem(small_problem(filter={"weight_bands": [[0.0, 1500.0, 10.0]]}))
    w = p.spec.filter.weight(np.array([0.0, 1500.0, 1600.0]))
    assert w.tolist() == [10.0, 10.0, 1.0]
    d = synth.synthesize(p, method="closed_form", evaluate=False)
    assert d.status == "optimal"
    with pytest.raises(synth.ProblemError, match=r"weight_bands\[0\]: expected \[lo_hz"):
        synth.load_problem(small_problem(filter={"weight_bands": [[0.0, 1500.0]]}))
    with pytest.raises(synth.ProblemError, match="W\\(k\\) > 0 on at least taps = 64"):
        synth.load_problem(small_problem(filter={"weight_bands": [[100.0, 10000.0, 0.0]]}))


def test_fits_on_the_exact_response_bound_what_identification_can_give():
    # README claim: on the exact plant response (no ETFE error) the Hann-windowed
    # element-wise fit is limited by the window's taper bias (~54 dB, ~0.46 dB at p = 400),
    # while the joint fit reaches ~76 dB and ~0.01 dB.  Bounds leave ~1 dB either side.
    from synth.tasks.fir_inverse.metrics import product_metrics

    g = synth.load_problem(PROBLEM).spec.plant
    omega = np.pi * np.arange(4001) / 4000
    G = g.frequency_response(omega)
    elem = F.fit_elementwise(omega, np.linalg.inv(G), 400, 200)
    m_h = product_metrics(g, F.window_taps(elem.taps, 200, "hann"), 200, (0, 1500), 32001)
    assert 53.0 < m_h["cross_coupling_reduction_db"] < 55.0
    assert 0.4 < m_h["diag_error_db"] < 0.5
    m_j = product_metrics(g, FJ.fit_joint(omega, G, 400, 200).taps, 200, (0, 1500), 32001)
    assert m_j["cross_coupling_reduction_db"] > 74.0
    assert m_j["diag_error_db"] < 0.02


# ------------------------------------------------------------------ contract and plant interface


class _MeasuredOnly:
    """The stand-in's frequency response without its model: what a measured plant offers."""

    def __init__(self, plant):
        self._plant, self.fs_hz, self.model = plant, plant.fs_hz, None
        self.outputs, self.inputs = plant.outputs, plant.inputs

    def frequency_response(self, omega):
        return self._plant.frequency_response(omega)


def test_stand_in_implements_the_plant_interface():
    # synth.plant: frequency_response of shape (n, out, in), fs_hz, model (the stand-in's
    # known polynomials: itself)
    from synth.plant import Plant

    g = synth.load_problem(PROBLEM).spec.plant
    assert isinstance(g, Plant) and g.model is g and g.fs_hz == 20000.0
    assert g.frequency_response(np.linspace(0, np.pi, 7)).shape == (7, 3, 3)
    # the experiments are a time simulation: without a model they ask for one
    with pytest.raises(synth.ProblemError, match="identification experiments.*parametric"):
        run_experiments(_MeasuredOnly(g), record_samples=100, snr_db=60.0)


def test_design_reads_only_the_estimate():
    # Seed 004 is model-less: with the estimate given, the design step gives the same taps
    # when the plant offers no model (nothing in the design path reads its polynomials).
    import dataclasses

    task = synth.tasks.get_task("fir_inverse")
    p = synth.load_problem(small_problem())
    st = task.setup(p.spec)
    blind = dataclasses.replace(st, spec=dataclasses.replace(
        st.spec, plant=_MeasuredOnly(st.spec.plant)))
    kw = dict(method="closed_form", solver="CLARABEL", solver_options=None)
    a, b = task.design(st, **kw), task.design(blind, **kw)
    assert np.array_equal(a.values["taps"], b.values["taps"])
    # the certificate needs the frequency response only; with the model's polynomials the
    # band checks are also proven between the grid points, on the same grid values
    sampled, proven = task.certificate(blind, a.values), task.certificate(st, a.values)
    for c, pc in zip(sampled.checks, proven.checks, strict=True):
        assert c.name == pc.name and c.coverage == "sampled"
        assert c.value == pytest.approx(pc.grid_value if pc.proven is not None else pc.value,
                                        rel=1e-9)
    with pytest.raises(TypeError, match="estimate: expected an Estimate"):
        task.setup(p.spec, estimate="records.npz")


def test_certificate_does_not_depend_on_evaluate():
    # The certificate is computed from the values on the verification grid, whether or not
    # the evaluation ran, and again from JSON values (synth check).
    p = synth.load_problem(small_problem())
    d = synth.synthesize(p, method="closed_form")
    d0 = synth.synthesize(p, method="closed_form", evaluate=False,
                          estimate=d.artifacts["estimate"])
    assert d0.evaluation == {} and d0.certificate.checks == d.certificate.checks
    # the grid value is the evaluation's (T summed mode by mode there, G @ F here)
    assert d.certificate["small_gain_band"].grid_value == pytest.approx(
        d.evaluation["product_error_max_band"], rel=1e-9)


def test_unwindowed_objective_from_values(paper, paper_unwindowed):
    # evaluate() refits the unwindowed LS from the values alone: the same filter as the
    # window="none" design (closed form both; 1e-9 relative allows rounding)
    assert paper.evaluation["product_objective_true_unwindowed"] == pytest.approx(
        paper_unwindowed.evaluation["product_objective_true"], rel=1e-9)
