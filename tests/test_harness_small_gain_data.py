"""The small gain of a plug-in loop closed on measured data
(synth.certify.measured_checks.small_gain_on_data).

On data sampled from the model it is the model's small gain; with uncertainty discs it is
the exact worst case over each disc (checked by brute force on the disc's boundary, where
the maximum of a Moebius image's distance lies)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import synth
from synth.certify.measured_checks import small_gain_on_data
from synth.harness import small_gain
from synth.measured import read_frd
from synth.tasks.vfd.schemes import scheme_filter
from synth.tasks.vfd.setup import Setup

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def fdfrc_loop():
    # seed 000 (docs/references.md): FDFRC at 1100 Hz, the paper's F(z,d) by the closed form
    problem = synth.load_problem(ROOT / "problems" / "fractional_rc.toml")
    d = synth.synthesize(problem, method="closed_form", evaluate=False)
    st = Setup(problem.spec)
    filt = scheme_filter("FDFRC", 50e3 / 1100.0, q_taps=problem.spec.q_taps,
                         G=np.asarray(d.values["G"]), n1_vfd=d.values["n1"])
    return st.plugin_loop(filt)


def test_noise_free_data_give_the_model_small_gain(fdfrc_loop):
    # problems/data/seed000_model.csv: the model's response written with 11 significant
    # digits; 1e-6 relative covers that rounding through the loop
    m = read_frd(ROOT / "problems" / "data" / "seed000_model.csv", fs_hz=50e3)
    keep = m.frequency_hz > 0  # the PI integrator's pole sits at 0 Hz
    w, g = m.omega[keep], m.H[keep]
    out = small_gain_on_data(fdfrc_loop, w, g)
    np.testing.assert_allclose(out.nominal, small_gain(fdfrc_loop, w), rtol=1e-6)
    np.testing.assert_array_equal(out.worst, out.nominal)


def test_disc_worst_case_is_exact(fdfrc_loop):
    w = np.array([0.05, 0.5, 1.5, 2.8])
    g = fdfrc_loop.plant_response(w)
    r = 0.05 * np.abs(g)
    out = small_gain_on_data(fdfrc_loop, w, g, radius=r)
    theta = np.linspace(0.0, 2 * np.pi, 20001)
    brute = np.array([small_gain_on_data(fdfrc_loop, np.full(theta.size, wi),
                                         gi + ri * np.exp(1j * theta)).nominal.max()
                      for wi, gi, ri in zip(w, g, r, strict=True)])
    # the boundary sampled at 20001 points: the maximum is met to ~1e-8 relative
    np.testing.assert_allclose(out.worst, brute, rtol=1e-6)
    assert np.all(out.worst > out.nominal)


def test_controller_pole_on_the_grid_is_refused(fdfrc_loop):
    with pytest.raises(ValueError, match="controller has a pole on the measured grid"):
        small_gain_on_data(fdfrc_loop, [0.0, 0.1], [1.0, 1.0])
