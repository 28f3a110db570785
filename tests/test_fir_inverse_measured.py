"""Task fir_inverse from measurements: the measured FRF as the estimate, and the
``*_measured`` checks on the data.

Seed 004 is model-less: its design reads only an estimate of the FRF.  With
``identification.source = "measured"`` that estimate is the measurement itself
(``[plant] kind = "frd"`` / ``"records"``, or ``[plant.measured]`` beside the stand-in),
fitted on the measured points.  Sizes are small (1001 or 257 frequency points) so the
file runs in seconds; the shipped problem is problems/mimo_fir_inverse_measured.toml.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import synth
from synth.certify.grid import refine_count
from synth.filters import fir_inverse as F
from synth.filters import fir_inverse_joint as FJ
from synth.lti import ContinuousTF
from synth.tasks.fir_inverse.experiment import run_experiments

ROOT = Path(__file__).resolve().parents[1]
STAND_IN = ROOT / "problems" / "mimo_fir_inverse.toml"
MEASURED = ROOT / "problems" / "mimo_fir_inverse_measured.toml"
NAMES = {"outputs": ["d_z", "theta_x", "theta_y"], "inputs": ["u_z", "u_theta_x", "u_theta_y"]}


def _toml(path) -> dict:
    with open(path, "rb") as fh:
        return tomllib.load(fh)


def stand_in():
    return synth.load_problem(STAND_IN).spec.plant


def _npz(path, f, H, std=None) -> str:
    arrays = {"f_hz": f, "H": H} | ({} if std is None else {"std": std})
    np.savez(path, **arrays)
    return str(path)


def _frd_problem(file, *, taps=400, fit="elementwise", window="hann", **plant) -> dict:
    """A measured [plant] (no stand-in) designed from the data."""
    return {"task": "fir_inverse", "name": "measured",
            "plant": {"kind": "frd", "file": file, "fs_hz": 20000.0, **NAMES, **plant},
            "identification": {"source": "measured"},
            "filter": {"taps": taps, "window": window, "fit": fit},
            "evaluation": {"band_hz": [0.0, 1500.0]}}


def _fast_stand_in_problem(measured: dict | None = None) -> dict:
    """The stand-in with a cheap, accurate identification (multisine, 1001 samples) and the
    joint fit: its model checks pass with margin (68.9 dB, 0.015 dB)."""
    raw = _toml(STAND_IN)
    raw["identification"].update(frequency_samples=1001, record_s=0.5, excitation="multisine")
    raw["filter"].update(fit="joint", window="none")
    raw["evaluation"]["hysteresis"] = False
    if measured is not None:
        raw["plant"]["measured"] = measured
    return raw


def _mode(f, fs, mode_hz=800.0, zeta=0.01, gain=0.2, delay=1):
    """A mode the stand-in lacks (ZOH, with the stand-in's one-sample delay), into every
    pair (as problems/data/make_data.py's seed-004 data, there at 3 kHz)."""
    w = 2 * np.pi * mode_hz
    m = ContinuousTF([w * w], [1.0, 2 * zeta * w, w * w]).discretize(fs)
    om = 2 * np.pi * f / fs
    g = m.frequency_response(om) * np.exp(-1j * om * delay)
    return gain * g[:, None, None] * np.outer([0.8, -0.5, 0.6], [0.5, 0.4, -0.45])[None]


# ------------------------------------------------------------------ designs from data


def test_noise_free_measurement_gives_the_estimate_free_design(tmp_path):
    # The design from a noise-free measurement of the stand-in on the uniform grid (1001
    # points, 0 to fs/2) is the fit of the exact response (no identification): the same
    # taps within 1e-10 (the measured grid 2 pi f / fs and pi k / (M - 1) differ in the
    # last bits only), element-wise (eq. 11, Hann) and joint.
    g = stand_in()
    M = 1001
    f = np.linspace(0.0, 10e3, M)
    omega = np.pi * np.arange(M) / (M - 1)
    G = g.frequency_response(omega)
    file = _npz(tmp_path / "exact.npz", f, G)
    d = synth.synthesize(_frd_problem(file), method="closed_form", evaluate=False)
    ref = F.window_taps(F.fit_elementwise(omega, np.linalg.inv(G), 400, 200).taps, 200, "hann")
    assert np.max(np.abs(np.asarray(d.values["taps"]) - ref)) < 1e-10
    dj = synth.synthesize(_frd_problem(file, fit="joint", window="none"), method="closed_form",
                          evaluate=False)
    assert np.max(np.abs(np.asarray(dj.values["taps"])
                         - FJ.fit_joint(omega, G, 400, 200).taps)) < 1e-10
    info = d.values["identification"]
    assert info["source"] == "measured" and info["frequency_samples"] == M
    assert info["band_hz"] == [0.0, 10e3] and info["largest_gap_hz"] == pytest.approx(10.0)
    # no stand-in: the certificate is on the data only
    assert [c.name for c in d.certificate.checks] == [
        "small_gain_band_measured", "diag_error_db_measured", "residual_coupling_db_measured"]


def test_fit_on_a_non_uniform_measured_grid_is_the_least_squares():
    # The fit needs no uniform grid (it is per frequency): on log-spaced points the joint
    # fit (direct sums instead of FFTs) equals the dense least squares of the stacked real
    # system, 1e-8 relative on the taps (lstsq on a condition number ~1e4).
    g = stand_in()
    f = np.concatenate([[0.0], np.logspace(0, np.log10(10e3), 120)])
    omega = 2 * np.pi * f / 20e3
    G = g.frequency_response(omega)
    p, q = 24, 12
    n = 3
    X = np.exp(-1j * np.outer(omega, np.arange(p)))
    taps = np.zeros((n, n, p))
    for j in range(n):  # column j of F: sum_c G_ic F_cj = delta_ij e^{-j w q}
        rows = [np.concatenate([G[:, i, c, None] * X for c in range(n)], axis=1)
                for i in range(n)]
        A = np.concatenate(rows, axis=0)
        b = np.concatenate([(i == j) * np.exp(-1j * omega * q) for i in range(n)])
        x = np.linalg.lstsq(np.vstack([A.real, A.imag]), np.concatenate([b.real, b.imag]),
                            rcond=None)[0]
        taps[:, j, :] = x.reshape(n, p)
    fit = FJ.fit_joint(omega, G, p, q)
    assert np.allclose(fit.taps, taps, rtol=1e-8, atol=1e-8 * np.abs(taps).max())
    # the element-wise QR is cached per grid: another grid of the same size and ends
    # must not reuse it (the cache key covers the grid's values)
    H = np.linalg.inv(G)
    other = np.concatenate([omega[:1], np.sort(omega[1:-1] * 0.9), omega[-1:]])
    F.fit_elementwise(omega, H, p, q)
    cached = F.fit_elementwise(other, H, p, q).taps
    F._QR_CACHE.clear()
    assert np.array_equal(cached, F.fit_elementwise(other, H, p, q).taps)


def test_shipped_measured_problem_meets_the_seed_bounds():
    # problems/mimo_fir_inverse_measured.toml: designed from the data, certified on it:
    # >= 50 dB cross-coupling reduction and <= 1 dB diagonal error (seed 004 Sec. V-B,
    # Fig. 4) at the worst plant of the 3-std discs (51.4 dB, 0.088 dB), and nominally
    # 72.3 dB, 0.032 dB (+-0.5 dB, +-0.01 dB: regression values of this data set).
    d = synth.synthesize(MEASURED, method="closed_form")
    assert d.certificate.passed
    c = d.certificate
    assert -c["residual_coupling_db_measured"].value >= 50.0
    assert c["diag_error_db_measured"].value <= 1.0
    m = d.evaluation["measured"]
    assert m["cross_coupling_reduction_db"] == pytest.approx(72.3, abs=0.5)
    assert m["diag_error_db"] == pytest.approx(0.032, abs=0.01)
    assert m["discs"] and m["points_in_band"] == 151
    # the discs cost margin: the worst over them is worse than the nominal data
    assert m["cross_coupling_reduction_db_worst"] < m["cross_coupling_reduction_db"] - 10
    w = c["diag_error_db_measured"].where
    assert w["band_hz"] == [0.0, 10000.0] and w["largest_gap_hz"] == pytest.approx(10.0)
    assert "nothing is claimed between the points" in c["diag_error_db_measured"].description
    # no stand-in: no time simulation, no model checks
    assert "tracking" not in d.evaluation and "small_gain_band" not in [
        x.name for x in c.checks]


def test_records_plant_is_the_etfe_of_the_task(tmp_path):
    # One identification module: [plant] kind = "records" (synth.measured: ETFE with
    # coherence radii) gives the same estimate -- and taps -- as the stand-in problem whose
    # identification.data are the same records (the same etfe call: G bit for bit).
    sim = synth.load_problem(_fast_stand_in_problem())
    idn = sim.spec.identification
    u, y = run_experiments(sim.spec.plant, record_samples=20000, snr_db=60.0, seed=4)
    path = tmp_path / "records.npz"
    np.savez(path, u=u, y=y)
    raw = _fast_stand_in_problem()
    raw["identification"] = {"data": str(path), "frequency_samples": idn.frequency_samples}
    d_data = synth.synthesize(raw, method="closed_form", evaluate=False)
    rec = {"task": "fir_inverse", "name": "rec", "plant": {"kind": "records", "file": str(path),
                                            "fs_hz": 20000.0, "frequency_samples": 1001},
           "filter": {"taps": 400, "fit": "joint", "window": "none"},
           "evaluation": {"band_hz": [0.0, 1500.0]}}
    d_rec = synth.synthesize(rec, method="closed_form", evaluate=False)
    assert np.array_equal(d_rec.artifacts["estimate"].G, d_data.artifacts["estimate"].G)
    # the measured grid is 2 pi f / fs, the ETFE's pi k / (M - 1): equal to the last bits
    assert np.allclose(d_rec.values["taps"], d_data.values["taps"], rtol=0, atol=1e-12)
    assert d_rec.values["outputs"] == ["y0", "y1", "y2"]
    assert d_rec.values["identification"]["discs"]


# ------------------------------------------------------------------ certificates on data


def test_dense_noise_free_measurement_equals_the_model_checks(tmp_path):
    # acceptance for measured stages: FRD sampled densely and noise-free from the model -> every
    # *_measured value equals the model's within 1e-3.  The data are the stand-in on its
    # own verification grid (refine_count(257) = 2049 points), so the values agree to
    # rounding; the design is the small stand-in problem (257 samples, 64 taps).
    g = stand_in()
    n_grid = refine_count(257)
    f = np.linspace(0.0, 10e3, n_grid)
    file = _npz(tmp_path / "dense.npz", f, g.frequency_response(np.linspace(0, np.pi, n_grid)))
    raw = _toml(STAND_IN)
    raw["identification"].update(frequency_samples=257, record_s=1.0)
    raw["filter"]["taps"] = 64
    raw["plant"]["measured"] = {"kind": "frd", "file": file}
    d = synth.synthesize(raw, method="closed_form", evaluate=False)
    c = d.certificate
    for name in ("small_gain_band", "diag_error_db", "residual_coupling_db"):
        # on the same points: the model check's grid value (its value is refined between them)
        model = c[name].grid_value if c[name].grid_value is not None else c[name].value
        assert c[name + "_measured"].value == pytest.approx(model, abs=1e-3), name
        # within one grid spacing (10 kHz / 2048) of the model check's refined worst
        assert c[name + "_measured"].worst_frequency_hz == pytest.approx(
            c[name].worst_frequency_hz, abs=10e3 / (n_grid - 1)), name


def test_unmodelled_mode_fails_the_measured_check_only(tmp_path):
    # measured-stage acceptance: a stage whose data carry a mode its model lacks (800 Hz, in
    # the band) -- the stand-in checks pass, the *_measured check fails at the mode, and
    # `synth design` exits 1 naming the check and the frequency.
    g = stand_in()
    f = np.linspace(0.0, 10e3, 1001)
    H = g.frequency_response(2 * np.pi * f / 20e3) + _mode(f, 20e3)
    file = _npz(tmp_path / "mode.npz", f, H)
    raw = _fast_stand_in_problem({"kind": "frd", "file": file})
    d = synth.synthesize(raw, method="closed_form", evaluate=False)
    c = d.certificate
    assert all(c[n].passed for n in ("small_gain_band", "diag_error_db", "residual_coupling_db"))
    assert not c["diag_error_db_measured"].passed
    assert c["diag_error_db_measured"].worst_frequency_hz == pytest.approx(800.0, abs=30.0)
    assert not c["small_gain_band_measured"].passed
    problem = tmp_path / "mode.toml"
    _write_toml(problem, raw)
    out = subprocess.run([sys.executable, "-m", "synth.cli", "design", str(problem),
                          "--method", "closed_form", "--no-evaluate"],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 1, out.stdout + out.stderr
    text = out.stdout + out.stderr
    assert "diag_error_db_measured" in text
    line = next(s for s in text.splitlines() if "diag_error_db_measured" in s)
    hz = float(re.search(r"worst at ([0-9.]+) Hz", line).group(1))
    assert "FAILED" in line and abs(hz - 800.0) <= 30.0  # the mode, on a 10 Hz grid


def _write_toml(path, raw):
    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)  # a JSON string is a TOML basic string (same escapes)
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(v)

    lines = []

    def table(prefix, t):
        scalars = {k: v for k, v in t.items() if not isinstance(v, dict)}
        if prefix:
            lines.append(f"[{prefix}]")
        lines.extend(f"{k} = {val(v)}" for k, v in scalars.items())
        for k, v in t.items():
            if isinstance(v, dict):
                table(f"{prefix}.{k}" if prefix else k, v)

    table("", raw)
    Path(path).write_text("\n".join(lines) + "\n")


def test_disc_margin_against_a_hand_computation():
    # acceptance for measured stages: with discs the margin is smaller by the disc radius where it
    # binds.  G_hat = [[2, 0.2], [0.1, 1]] at every point, radius r = 0.05, F = diag(1/2, 1)
    # (one tap, q = 0), so T = G F = [[1, 0.2], [0.05, 1]], ||F e_0|| = 1/2, ||F e_1|| = 1:
    #   diagonal: T_11 in the disc 1 +- 0.05 -> -20 log10(0.95) = 0.4455 dB (0 without);
    #   s_max(I - T) = 0.2, + r s_max(F) = 0.25;
    #   reduction d_z<-u_theta_x: (|0.2| - 0.05)/(|0.2| + 0.05) -> 20 log10 0.6 = -4.437 dB
    #   (0 dB without), y1<-u0: (0.1 - 0.05)/(0.05 + 0.025) -> 20 log10(2/3).
    task = synth.tasks.get_task("fir_inverse")
    f = [0.0, 1000.0, 2000.0, 3000.0]
    G = np.array([[2.0, 0.2], [0.1, 1.0]])
    plant = {"kind": "frd", "fs_hz": 20000.0, "f_hz": f,
             "re": [G.tolist()] * 4, "im": [np.zeros((2, 2)).tolist()] * 4}
    raw = {"task": "fir_inverse", "name": "hand", "plant": plant,
           "filter": {"taps": 1, "delay": 0, "window": "none"},
           "evaluation": {"band_hz": [0.0, 2500.0]}}
    values = {"taps": [[[0.5], [0.0]], [[0.0], [1.0]]], "delay": 0}
    exact = task.certificate(task.setup(synth.load_problem(raw).spec), values)
    raw["plant"]["std"] = [0.05] * 4
    disc = task.certificate(task.setup(synth.load_problem(raw).spec), values)
    assert exact["diag_error_db_measured"].value == pytest.approx(0.0, abs=1e-12)
    assert disc["diag_error_db_measured"].value == pytest.approx(-20 * np.log10(0.95), rel=1e-12)
    assert exact["small_gain_band_measured"].value == pytest.approx(0.2, rel=1e-12)
    assert disc["small_gain_band_measured"].value == pytest.approx(0.25, rel=1e-12)
    assert exact["residual_coupling_db_measured"].value == pytest.approx(0.0, abs=1e-12)
    assert disc["residual_coupling_db_measured"].value == pytest.approx(-20 * np.log10(0.6),
                                                                        rel=1e-12)
    assert disc["residual_coupling_db_measured"].where["pair"] == "y0<-u1"
    assert disc["diag_error_db_measured"].grid_points == 3  # the points in [0, 2500] Hz
    assert "outside 0 to 2500" not in disc["diag_error_db_measured"].description


# ------------------------------------------------------------------ files and bad data


def test_records_file_content_enters_the_digest(tmp_path):
    # identification.data is read through Reader.data_file: rewriting the file in place
    # (same path) changes the problem digest, so synth batch redesigns.
    rng = np.random.default_rng(0)
    path = tmp_path / "records.npz"
    raw = _toml(STAND_IN)
    raw["identification"] = {"data": str(path), "frequency_samples": 65}
    raw["filter"]["taps"] = 16
    np.savez(path, u=rng.standard_normal((3, 256, 3)), y=rng.standard_normal((3, 256, 3)))
    a = synth.load_problem(raw)
    np.savez(path, u=rng.standard_normal((3, 256, 3)), y=rng.standard_normal((3, 256, 3)))
    b = synth.load_problem(raw)
    assert a.digest != b.digest
    assert [k for k, *_ in a.data_files] == ["identification.data"]


def test_bad_measured_problems(tmp_path):
    g = stand_in()
    f = np.linspace(0.0, 10e3, 101)
    G = g.frequency_response(2 * np.pi * f / 20e3)
    ok = _npz(tmp_path / "ok.npz", f, G)
    cases = [
        (_frd_problem(_npz(tmp_path / "wide.npz", f, G[:, :2, :])),
         r"plant\.file: expected a square plant .*2 outputs and 3 inputs"),
        (_frd_problem(ok) | {"filter": {"taps": 102}},
         r"filter\.taps: expected at most the measured frequencies = 101"),
        (_frd_problem(ok, outputs=["a", "b"]), r"plant\.outputs: expected 3 names"),
        (_frd_problem(ok) | {"evaluation": {"band_hz": [0.0, 1500.0]},
                             "identification": {"source": "experiment"}},
         r"identification\.source: expected 'measured'"),
        (_frd_problem(ok) | {"evaluation": {"band_hz": [0.0, 1500.0]},
                             "identification": {"source": "measured", "record_s": 1.0}},
         r"identification\.record_s: unknown key"),
    ]
    for raw, match in cases:
        with pytest.raises(synth.ProblemError, match=match):
            synth.load_problem(raw)
    # a measurement that does not reach the band
    hi = _npz(tmp_path / "hi.npz", f[60:], G[60:])
    with pytest.raises(synth.ProblemError, match=r"evaluation\.band_hz: expected a band with "
                                                 r"measured points"):
        synth.load_problem(_frd_problem(hi, taps=16))
    # the stand-in without a measurement cannot design from one
    raw = _toml(STAND_IN)
    raw["identification"]["source"] = "measured"
    with pytest.raises(synth.ProblemError, match=r"identification\.source: expected a "
                                                 r"measurement"):
        synth.load_problem(raw)
    # [plant.measured] of another shape or rate
    raw = _toml(STAND_IN)
    raw["plant"]["measured"] = {"kind": "frd", "file": _npz(tmp_path / "w.npz", f, G[:, :2])}
    with pytest.raises(synth.ProblemError, match=r"plant\.measured\.file: .*3x3"):
        synth.load_problem(raw)
    raw["plant"]["measured"] = {"kind": "frd", "file": ok, "fs_hz": 40000.0}
    with pytest.raises(synth.ProblemError, match=r"plant\.measured\.fs_hz: expected the "
                                                 r"stand-in's rate"):
        synth.load_problem(raw)


def test_measured_plot():
    import matplotlib.pyplot as plt

    d = synth.synthesize(MEASURED, method="closed_form", evaluate=False)
    fig = d.plot()
    assert len(fig.axes) == 13  # 3x3 responses, 3 "not evaluated" tracking panels, checks
    plt.close(fig)
