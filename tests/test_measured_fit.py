"""synth.measured.fit (rational fit of measured data) and synth.plant.design_model.

Data: problems/data/ (problems/data/make_data.py): ``<seed>_model.csv`` is the seed model's
response, noise-free (seed 000: problems/fractional_rc.toml, 5 poles + 1-sample delay; seed
001: problems/mrc_lowpass.toml, 4 poles + 1-sample delay; seed 003:
problems/continuous_rc.toml, 2 poles, log-spaced 1 Hz..50 kHz); ``<seed>_measured.csv``
adds an unmodelled mode, a 0.35-sample delay and noise with a ``std`` column (read with
``sigmas = 3``: the truth lies within the radius at ~98.9 % of the points).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from synth.errors import ProblemError
from synth.harness.plugin_loop import PluginLoop
from synth.harness.statespace import as_state_space
from synth.lti import ContinuousTF, DiscreteTF, pi_controller
from synth.measured import MeasuredResponse, read_frd
from synth.measured.fit import FittedModel, fit_model
from synth.plant import ModelWithMeasurement, design_model
from synth.problem import read_toml
from synth.problem.reader import Reader
from synth.problem.sections import parse_plant

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "problems" / "data"
FS = 50e3


def _plant(problem):
    return parse_plant(Reader(read_toml(ROOT / "problems" / problem)["plant"], problem, "plant"))


def _match(a, b, rtol):
    """Every root of ``a`` has one of ``b`` within ``rtol`` (relative), and vice versa."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.size == b.size
    for x in a:
        assert np.min(np.abs(b - x)) <= rtol * max(abs(x), 1.0)


def _rel(model, m):
    return np.abs(model.frequency_response(m.omega) - m.H) / np.abs(m.H)


# -- noise-free data of the seeds' models: fitted back -------------------------------------

@pytest.mark.parametrize("name, problem, order", [
    ("seed000", "fractional_rc.toml", 5),   # den factors 2 + 2 + 1, delay = 1
    ("seed001", "mrc_lowpass.toml", 4),     # den factors 2 + 2, delay = 1
])
def test_discrete_model_data_fitted_back(name, problem, order):
    """Order and delay of the model; poles/zeros within 1e-6, response within 1e-3 (brief)."""
    truth = _plant(problem)
    m = read_frd(DATA / f"{name}_model.csv", fs_hz=FS)
    fit = fit_model(m)
    assert isinstance(fit, FittedModel) and isinstance(fit.model, DiscreteTF)
    assert (fit.order, fit.delay, fit.criterion) == (order, 1, "tolerance")
    assert fit.model.fs_hz == FS and fit.model.is_stable()
    _match(fit.model.poles(), truth.poles(), 1e-6)
    _match(fit.model.zeros(), truth.zeros(), 1e-6)
    rel = _rel(fit.model, m)
    assert rel.max() < 1e-3 and fit.fit_error["max"] < 1e-3     # measured: ~1e-13
    assert fit.fit_error["max"] == pytest.approx(rel.max(), abs=1e-15)
    assert fit.band_hz == m.band_hz and fit.points == len(m)
    # strictly proper: D == 0, so the harness's PluginLoop accepts the fit as a plant
    assert as_state_space(fit.model).D.item() == 0.0
    PluginLoop(fit.model, pi_controller(0.1, 6000.0, FS))


def test_continuous_log_spaced_model_data_fitted_back():
    """Seed 003 on 1500 log-spaced points (scikit-rf #846's weak case): order 2, exact."""
    truth = _plant("continuous_rc.toml")
    m = read_frd(DATA / "seed003_model.csv", fs_hz=None)
    fit = fit_model(m)
    assert isinstance(fit.model, ContinuousTF)
    assert (fit.order, fit.delay, fit.criterion) == (2, 0, "tolerance")
    assert fit.model.relative_degree == 2 and fit.model.is_stable()
    _match(fit.model.poles(), truth.poles(), 1e-6)
    assert fit.model.dcgain() == pytest.approx(truth.dcgain(), rel=1e-6)
    assert _rel(fit.model, m).max() < 1e-3                      # measured: ~1e-13


def test_given_order_and_band():
    m = read_frd(DATA / "seed001_model.csv", fs_hz=FS)
    fit = fit_model(m, order=4, delay=1, band_hz=(0.0, 10e3))
    assert fit.criterion == "given" and fit.band_hz == (0.0, 10e3)
    assert fit.points == int(np.sum(m.frequency_hz <= 10e3))
    _match(fit.model.poles(), _plant("mrc_lowpass.toml").poles(), 1e-6)
    low = fit_model(m, order=2, delay=1)                        # too low: error reported
    assert low.criterion == "given" and low.fit_error["max"] > 0.1


# -- measured-style data: unmodelled mode, 0.35-sample delay, noise ------------------------

def test_seed000_measured_fit_within_radii_below_nyquist():
    """Higher order than the model's 5 and within the 3-std radii at >= 95 % of the band.

    A real-coefficient model is real at z = -1, so the 0.35-sample delay cannot be fitted
    near Nyquist (relative error ~ sin(0.35 pi) = 0.89 there): the band stops at 0.9 fs/2.
    Measured: order 10 (BIC; delay 0 with D = 0), within the radii at 99.0 % of the band, rms
    relative error 1.4 %, max 9 % at the band edge; over the whole band (fitting to fs/2)
    the BIC fit has 81 % of the points within the radii, max relative error 1.6 at fs/2.
    """
    m = read_frd(DATA / "seed000_measured.csv", fs_hz=FS, sigmas=3.0)
    fit = fit_model(m, band_hz=(0.0, 0.9 * FS / 2))
    assert fit.criterion == "bic" and fit.order > 5
    assert fit.model.is_stable()
    assert fit.fit_error["within_radius"] >= 0.95
    keep = m.frequency_hz <= 0.9 * FS / 2
    e = np.abs(fit.model.frequency_response(m.omega[keep]) - m.H[keep])
    assert np.mean(e <= m.radius[keep]) == pytest.approx(fit.fit_error["within_radius"])
    assert 1e-3 < fit.fit_error["rms"] < 0.05
    assert fit.fit_error["max"] > fit.tol          # reported, not hidden


def test_seed003_measured_fit_within_radii():
    """Continuous, log-spaced: order > 2 (the mode at 5.2 kHz), within radii at >= 95 %.

    Measured: order 5 (BIC), 99.1 % within the 3-std radii; the relative error is large
    (max 4.7) only where |H| is below the noise at the top of the band.
    """
    m = read_frd(DATA / "seed003_measured.csv", fs_hz=None, sigmas=3.0)
    fit = fit_model(m)
    assert fit.criterion == "bic" and fit.order > 2 and fit.model.is_stable()
    assert fit.fit_error["within_radius"] >= 0.95


def test_seed001_measured_reports_its_error():
    """The hard case: stable fits stagnate near 1-3 % rms (the free, unstable fit reaches
    0.3 %): the error is reported over the band, not hidden (measured at order 10: rms
    ~3 %, within the radii at ~0 % of the points)."""
    m = read_frd(DATA / "seed001_measured.csv", fs_hz=FS, sigmas=3.0)
    fit = fit_model(m, order=10, band_hz=(0.0, 0.9 * FS / 2))
    assert fit.model.is_stable()
    rel = _rel(fit.model, MeasuredResponse(m.frequency_hz[m.frequency_hz <= 0.9 * FS / 2],
                                           m.H[m.frequency_hz <= 0.9 * FS / 2], fs_hz=FS))
    assert fit.fit_error["max"] == pytest.approx(rel.max())
    assert fit.fit_error["rms"] == pytest.approx(np.sqrt(np.mean(rel**2)))
    assert fit.fit_error["max"] > 1e-2


def test_unstable_poles_are_reflected():
    """Data of an unstable plant: every fitted pole is stable (reflected by each
    iteration), and the price -- the data's unstable phase is not matched -- is reported."""
    g = DiscreteTF([0.5], [1.0, -1.25], 1000.0)
    f = np.linspace(0.0, 500.0, 201)
    m = MeasuredResponse(f, g.frequency_response(2 * np.pi * f / 1000.0), fs_hz=1000.0)
    for order in (1, 2, 3):
        fit = fit_model(m, order=order)
        assert fit.model.is_stable()
        assert fit.fit_error["max"] > 0.1
    c = ContinuousTF([1.0], [1.0, -10.0])
    fc = fit_model(MeasuredResponse(f[1:], c.frequency_response(2 * np.pi * f[1:])), order=1)
    assert fc.model.is_stable()
    # s-domain: p -> -conj(p) keeps |G(j w)| exactly, so the magnitude still fits
    mag = np.abs(fc.model.frequency_response(2 * np.pi * f[1:]))
    assert np.allclose(mag, np.abs(c.frequency_response(2 * np.pi * f[1:])), rtol=0.05)


def test_to_dict_is_json_ready():
    import json

    m = read_frd(DATA / "seed001_model.csv", fs_hz=FS)
    d = fit_model(m).to_dict()
    json.dumps(d)
    assert d["kind"] == "discrete" and d["order"] == 4 and d["delay"] == 1
    assert set(d["fit_error"]) == {"max", "rms", "worst_hz", "within_radius"}
    assert d["candidates"][-1]["order"] == 4


# -- bad input ------------------------------------------------------------------------------

def test_mimo_is_refused():
    H = np.ones((3, 2, 2), complex)
    m = MeasuredResponse([0.0, 10.0, 20.0], H, fs_hz=100.0, source="stage.npz")
    with pytest.raises(ProblemError, match=r"stage\.npz: .*SISO \(1x1\).*got 2x2"):
        fit_model(m)


def test_too_few_points():
    m = MeasuredResponse([0.0, 10.0], [1.0, 0.5], fs_hz=100.0, source="two.csv")
    with pytest.raises(ProblemError, match=r"two\.csv: .*order 3 needs at least 4 measured "
                                           r"points in the band, got 2"):
        fit_model(m, order=3)
    big = read_frd(DATA / "seed001_model.csv", fs_hz=FS)
    with pytest.raises(ProblemError, match="needs at least 2 measured points in the band, got 1"):
        fit_model(big, band_hz=(100.0, 110.0))


@pytest.mark.parametrize("kwargs, match", [
    ({"order": 0}, "order: expected an integer >= 1"),
    ({"max_order": 0}, "max_order: expected an integer >= 1"),
    ({"tol": 0.0}, "tol: expected a positive number"),
    ({"band_hz": (5.0, 1.0)}, "band_hz: expected"),
    ({"weight": "bogus"}, "weight: expected 'relative', 'uniform'"),
    ({"weight": [1.0, 2.0]}, "weight: expected 5 finite values"),
    ({"delay": 0}, r"delay: expected an integer >= 1 \(strictly proper\)"),
])
def test_bad_arguments(kwargs, match):
    m = MeasuredResponse(np.linspace(0, 40, 5), np.linspace(1, 0.5, 5), fs_hz=100.0)
    with pytest.raises(ValueError, match=match):
        fit_model(m, **kwargs)


def test_not_a_measurement():
    with pytest.raises(ValueError, match="expected a MeasuredResponse, got DiscreteTF"):
        fit_model(DiscreteTF([1.0], [1.0, 0.0], 100.0))


# -- plant.design_model ---------------------------------------------------------------------

def test_design_model_prefers_the_plants_model():
    g = _plant("mrc_lowpass.toml")
    assert design_model(g, needed_for="the ZPETC inverse") == (g, None)
    m = read_frd(DATA / "seed001_measured.csv", fs_hz=FS)
    model, info = design_model(ModelWithMeasurement(g, m), needed_for="the ZPETC inverse")
    assert model is g and info is None


def test_design_model_fits_a_measured_only_plant():
    m = read_frd(DATA / "seed001_model.csv", fs_hz=FS)
    model, info = design_model(m, needed_for="the ZPETC inverse of seed 001 eq. 4")
    assert isinstance(model, DiscreteTF)
    _match(model.poles(), _plant("mrc_lowpass.toml").poles(), 1e-6)
    assert info["order"] == 4 and info["delay"] == 1 and info["criterion"] == "tolerance"
    assert info["needed_for"] == "the ZPETC inverse of seed 001 eq. 4"
    assert "measured only" in info["note"] and "certify the design on the data" in info["note"]
    model2, info2 = design_model(m, needed_for="x", order=4, band_hz=(0.0, 10e3))
    assert info2["criterion"] == "given" and info2["band_hz"] == [0.0, 10e3]


def test_design_model_errors():
    class NoModel:
        fs_hz = 1000.0
        model = None

        def frequency_response(self, omega):
            return np.ones_like(omega)

    with pytest.raises(ProblemError, match="a time simulation needs a parametric model"):
        design_model(NoModel(), needed_for="a time simulation")
    mimo = MeasuredResponse([0.0, 10.0, 20.0], np.ones((3, 2, 2)), fs_hz=100.0)
    with pytest.raises(ProblemError, match=r"plant: the ZPETC inverse needs a model; fitting "
                                           r"one to the measured response failed: .*SISO"):
        design_model(mimo, needed_for="the ZPETC inverse")


# -- the iteration's least squares (synth.measured.vector_fit, "Cost") ----------------------

@pytest.mark.parametrize("with_d", [False, True])
def test_one_qr_gives_the_residues_of_the_full_problem(with_d):
    """Residues and weighted error from the ``(2n + 2)``-row ``R`` equal those of the
    ``2N``-row least-squares problem (``Q`` orthonormal): to 1e-10 relative on seed 000's
    noisy data at 4 quantile poles (an invariant of the QR, not a measured value)."""
    from synth.measured.vector_fit import _basis, _residues, _start_poles, _triangle

    m = read_frd(DATA / "seed000_measured.csv", fs_hz=FS, sigmas=3.0)
    x, w = np.exp(1j * m.omega), 1.0 / m.radius
    F = m.H * x
    Phi = _basis(x, *_start_poles(m.omega, 4, True, 1.0))
    M = np.concatenate([Phi, np.ones((x.size, 1))], axis=1) if with_d else Phi
    A = np.concatenate([(w[:, None] * M).real, (w[:, None] * M).imag])
    b = np.concatenate([(w * F).real, (w * F).imag])
    full, *_ = np.linalg.lstsq(A, b, rcond=None)
    c, d, err = _residues(_triangle(Phi, F, w, with_d), 4, with_d)
    assert np.allclose(np.append(c, d) if with_d else c, full, rtol=1e-10, atol=0)
    assert err == pytest.approx(float(np.sum((A @ full - b) ** 2)), rel=1e-10)
    assert (d != 0.0) is with_d


# -- the search: the stall stop and the families ------------------------------------------

@pytest.mark.parametrize("order, delay, with_d", [(1, 1, True), (1, 0, False), (2, 1, True),
                                                  (3, 1, True), (4, 2, True)])
def test_stalled_fit_stops_early_with_the_same_best(order, delay, with_d, monkeypatch):
    """An iteration that has stopped paying (less than a BIC unit of progress) ends the
    fit: on seed 000's noise-free data the cold-start fits of orders below the model's 5
    (none can reach the tolerance) stop early, and their best weighted error is the one
    the fit reaches when it runs to the 20-iteration cap or to convergence (measured:
    equal to the last bit, 3-7 iterations instead of 7-20)."""
    from synth.measured import vector_fit as vf

    m = read_frd(DATA / "seed000_model.csv", fs_hz=FS)
    x, w = np.exp(1j * m.omega), 1.0 / np.abs(m.H)
    F = m.H * x**delay
    calls = []
    residues = vf._residues
    monkeypatch.setattr(vf, "_residues", lambda *a: calls.append(1) or residues(*a))

    def run(stall):
        monkeypatch.setattr(vf, "_STALL", stall)
        calls.clear()
        err = vf._vf(x, m.omega, F, w, order, discrete=True, with_d=with_d, scale=1.0)[3]
        return err, len(calls)

    stopped, n_stopped = run(vf._STALL)
    full, n_full = run(10**9)
    assert n_stopped < n_full
    assert stopped == full


@pytest.mark.parametrize("name, order, delay, fs", [
    ("seed000", 5, 1, FS),     # fractional_rc.toml: eq. (26), 5 poles + 1-sample delay
    ("seed001", 4, 1, FS),     # mrc_lowpass.toml: eq. (22), 4 poles + 1-sample delay
    ("seed003", 2, 0, None),   # continuous_rc.toml: eq. (3), 2 poles
])
def test_bic_recovers_the_model_order_of_every_family_member(name, order, delay, fs):
    """The family files (gain +-10 %, first resonance +-3 %, noise with a std column) are
    the seed's model perturbed: BIC selects the model's order and delay on each of the
    five (none reaches the 1e-3 tolerance: the noise)."""
    for k in range(1, 6):
        fit = fit_model(read_frd(DATA / f"{name}_family_{k}.csv", fs_hz=fs))
        assert (fit.order, fit.delay, fit.criterion) == (order, delay, "bic"), k
        assert fit.model.is_stable()
