"""synth.measured.plot: the measured stage drawn against its fit and model (line data read
back), and ``synth design --plot-data``."""

from __future__ import annotations

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest
from click.testing import CliRunner
from matplotlib.collections import PolyCollection

from synth.cli import main
from synth.lti import ContinuousTF, DiscreteTF
from synth.measured import MeasuredResponse
from synth.measured.fit import fit_model
from synth.measured.plot import log_spaced, plot_measured
from synth.plant import MeasuredFamily, design_model

matplotlib.use("Agg")

FS = 1000.0
# z^-1 (0.2 z + 0.1) / (z^2 - 0.9 z + 0.5): the fit_model docstring's plant
G = DiscreteTF([0.2, 0.1], [1.0, -0.9, 0.5, 0.0], FS)
F = np.linspace(0.0, 500.0, 101)


def _member(gain, name, radius=None):
    return MeasuredResponse(F, gain * G.frequency_response(2 * np.pi * F / FS), fs_hz=FS,
                            radius=radius, source=f"data/{name}.csv")


def _by_gid(ax, gid):
    return [a for a in ax.get_children() if a.get_gid() == gid]


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


def test_member_line_is_the_data_in_db_and_degrees():
    m = _member(1.0, "stage")
    fig = plot_measured(m)
    assert len(fig.axes) == 2  # no fit, no model: no error panel
    mag, = _by_gid(fig.axes[0], "member0")
    ph, = _by_gid(fig.axes[1], "member0")
    np.testing.assert_allclose(mag.get_xdata(), F, rtol=0, atol=0)
    np.testing.assert_allclose(mag.get_ydata(), 20 * np.log10(np.abs(m.H)), rtol=1e-12)
    np.testing.assert_allclose(ph.get_ydata(), np.degrees(np.unwrap(np.angle(m.H))),
                               rtol=1e-12, atol=1e-12)
    assert mag.get_label() == "stage.csv"
    assert fig.axes[0].get_xscale() == "linear"  # a uniform discrete grid


def test_fit_line_is_the_fitted_model_on_its_band_and_the_error_its_fit_error():
    m = _member(1.0, "stage")
    fit = fit_model(m, band_hz=(50.0, 400.0), order=2, delay=1)
    info = fit.to_dict()
    fig = plot_measured(m, fit=info)
    line, = _by_gid(fig.axes[0], "fit")
    f = line.get_xdata()
    assert f[0] == 50.0 and f[-1] == 400.0  # only over the band
    want = 20 * np.log10(np.abs(fit.model.frequency_response(2 * np.pi * f / FS)))
    np.testing.assert_allclose(line.get_ydata(), want, rtol=1e-12)
    err, = _by_gid(fig.axes[2], "fit_error")
    # the error line is fit_model's own reported error, point for point (its max)
    assert np.max(err.get_ydata()) == pytest.approx(fit.fit_error["max"], rel=1e-9, abs=1e-15)
    assert err.get_xdata()[0] == 50.0 and err.get_xdata()[-1] == 400.0
    assert len(_by_gid(fig.axes[0], "fit_band")) == 1
    assert _by_gid(fig.axes[0], "member0")[0].get_label() == "stage.csv (fitted)"


def test_fit_error_of_a_noisy_fit_equals_its_reported_max():
    rng = np.random.default_rng(0)
    H = G.frequency_response(2 * np.pi * F / FS) * (1 + 0.01 * rng.standard_normal(F.size))
    m = MeasuredResponse(F, H, fs_hz=FS, source="noisy.csv")
    _, info = design_model(m, needed_for="a test", max_order=4)
    fig = plot_measured(m, fit=info)
    err, = _by_gid(fig.axes[2], "fit_error")
    assert info["fit_error"]["max"] > 1e-3  # not an exact fit: the comparison is not trivial
    assert np.max(err.get_ydata()) == pytest.approx(info["fit_error"]["max"], rel=1e-9)


def test_family_draws_one_line_per_member_and_marks_the_fitted_one():
    family = MeasuredFamily([_member(g, f"load_{i}") for i, g in enumerate((1.1, 1.0, 0.9))])
    _, info = design_model(family, needed_for="a test")
    assert info["fitted_member"]["index"] == 2  # the mean of 1.1, 1.0, 0.9 is member 2
    fig = plot_measured(family, fit=info)
    lines = [ln for ln in fig.axes[0].lines if str(ln.get_gid()).startswith("member")]
    assert [ln.get_label() for ln in lines] == ["load_0.csv", "load_1.csv (fitted)",
                                                "load_2.csv"]
    for ln, g in zip(lines, (1.1, 1.0, 0.9), strict=True):
        want = 20 * np.log10(g * np.abs(G.frequency_response(2 * np.pi * F / FS)))
        np.testing.assert_allclose(ln.get_ydata(), want, rtol=1e-12)


def test_model_line_and_its_error_against_every_member():
    family = MeasuredFamily([_member(g, f"m{i}") for i, g in enumerate((1.2, 0.8))])
    fig = plot_measured(family, model=G)
    line, = _by_gid(fig.axes[0], "model")
    f = line.get_xdata()
    np.testing.assert_allclose(line.get_ydata(),
                               20 * np.log10(np.abs(G.frequency_response(2 * np.pi * f / FS))),
                               rtol=1e-12)
    for k, g in enumerate((1.2, 0.8)):  # |G - g G| / |g G| = |1 - g| / g exactly
        e, = _by_gid(fig.axes[2], f"model_error{k}")
        np.testing.assert_allclose(e.get_ydata(), abs(1 - g) / g, rtol=1e-9)


def test_band_is_shaded_where_radii_exist_only():
    r = np.full(F.size, 0.02)
    family = MeasuredFamily([_member(1.0, "with", radius=r), _member(0.9, "without")])
    fig = plot_measured(family)
    shade, = _by_gid(fig.axes[0], "radius0")
    assert isinstance(shade, PolyCollection)
    assert _by_gid(fig.axes[0], "radius1") == []
    # the shaded band spans 20 log10(|H| -+ r) at every point
    ys = shade.get_paths()[0].vertices[:, 1]
    mag = np.abs(family.measurements[0].H)
    assert np.max(ys) == pytest.approx(np.max(20 * np.log10(mag + 0.02)), rel=1e-12)
    assert np.min(ys) == pytest.approx(np.min(20 * np.log10(mag - 0.02)), rel=1e-12)


def test_continuous_data_on_a_log_axis_without_0_hz():
    g = ContinuousTF([2.17e6], [1.0, 144.0, 1.96e7])  # seed 003 eq. (3)
    f = np.concatenate([[0.0], np.geomspace(1.0, 1e4, 60)])
    m = MeasuredResponse(f, g.frequency_response(2 * np.pi * f), source="crc.csv")
    fig = plot_measured(m, model=g)
    assert fig.axes[0].get_xscale() == "log"
    line, = _by_gid(fig.axes[0], "member0")
    np.testing.assert_allclose(line.get_xdata(), f[1:], rtol=0)
    assert log_spaced(f) and not log_spaced(F)


def test_mimo_draws_one_panel_per_element():
    rng = np.random.default_rng(1)
    H = rng.standard_normal((F.size, 2, 3)) + 1j * rng.standard_normal((F.size, 2, 3))
    m = MeasuredResponse(F, H, fs_hz=FS, source="mimo.npz")
    fig = plot_measured(m)
    assert len(fig.axes) == 6
    ax = fig.axes[1 * 3 + 2]  # row = output 2, column = input 3
    assert ax.get_title() == "output 2, input 3"
    line, = _by_gid(ax, "member0")
    np.testing.assert_allclose(line.get_ydata(), 20 * np.log10(np.abs(H[:, 1, 2])),
                               rtol=1e-12)
    with pytest.raises(ValueError, match="fit: drawn for SISO data only, got a 2x3"):
        plot_measured(m, fit={"num": [1.0], "den": [1.0, 0.0], "fs_hz": FS})


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="^plant: expected a plant with a measurement"):
        plot_measured(G)
    m = _member(1.0, "stage")
    with pytest.raises(ValueError, match="^fit: expected a model_fit dict"):
        plot_measured(m, fit={"order": 2})
    with pytest.raises(ValueError, match=r"^model: expected a model at the data's rate "
                                         r"\(fs = 1000 Hz"):
        plot_measured(m, model=DiscreteTF([1.0], [1.0, 0.0], 2000.0))


@pytest.mark.parametrize("problem, note", [
    ("mrc_lowpass_frd_family.toml", False),   # a data-only family: its fit is drawn
    # continuous_rc designs on the data directly (J_C, the W_T fit of eq. 22): its rational
    # fit exists only for the simulation, skipped here, and the CLI says so
    ("continuous_rc_frd.toml", True),
])
def test_cli_plot_data_writes_a_png(tmp_path, problem, note):
    out = tmp_path / "out.png"
    res = CliRunner().invoke(main, ["design", f"problems/{problem}", "--no-evaluate",
                                    "--plot-data", str(out)])
    assert res.exit_code == 0, res.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    said = "note: --plot-data: the data alone, no fit drawn" in res.output
    assert said is note and ("run without --no-evaluate" in res.output) is note


def test_cli_plot_data_refuses_a_model_only_plant(tmp_path):
    out = tmp_path / "out.png"
    res = CliRunner().invoke(main, ["design", "problems/mrc_lowpass.toml", "--no-evaluate",
                                    "--plot-data", str(out)])
    assert res.exit_code == 2
    assert "error: --plot-data: the plant of problems/mrc_lowpass.toml has no measurement" \
        in res.output
    assert not out.exists()
