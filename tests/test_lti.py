"""LTI core: Butterworth, stability, interop (the ZPETC: tests/test_filters_zpetc.py)."""

from __future__ import annotations

import control
import numpy as np
import pytest

from synth.errors import ProblemError
from synth.lti import (
    ContinuousTF,
    DiscreteTF,
    as_system,
    butterworth,
    delay_response,
    pi_controller,
    require_stable_loop,
)

W = np.linspace(0.0, np.pi, 4001)


def test_baseline_stability(plant000, pi_seed):
    rho = require_stable_loop(plant000, pi_seed)
    assert 0.9 < rho < 1.0
    with pytest.raises(ProblemError, match="unstable"):
        require_stable_loop(plant000, pi_controller(-50.0, 6000.0, 50e3))


@pytest.mark.parametrize("order", [1, 2, 5, 6])
def test_butterworth_any_order(order):
    wc = 2 * np.pi * 580.0
    w = butterworth(order, wc, dc_gain=1 / 0.41)  # W_T of seed 003 Table 3 (k_T = 0.41)
    assert w.dcgain() == pytest.approx(1 / 0.41, rel=1e-12)
    assert abs(w.frequency_response([wc])[0]) == pytest.approx(np.sqrt(0.5) / 0.41, rel=1e-9)
    assert w.is_stable() and w.relative_degree == order
    # maximally flat: |W|^2 = g^2 / (1 + (w/wc)^(2n))
    x = np.geomspace(1, 1e5, 50)
    np.testing.assert_allclose(np.abs(w.frequency_response(x)) ** 2,
                               (1 / 0.41) ** 2 / (1 + (x / wc) ** (2 * order)), rtol=1e-8)


def test_butterworth_bad_args():
    with pytest.raises(ValueError, match="order"):
        butterworth(0, 1.0)
    with pytest.raises(ValueError, match="cutoff_rad_s"):
        butterworth(2, -1.0)


def test_frequency_response_matches_python_control(plant000):
    ref = control.frequency_response(plant000.to_control(), W[1:-1] * plant000.fs_hz)
    np.testing.assert_allclose(plant000.frequency_response(W[1:-1]), ref.complex, rtol=1e-9)


def test_as_system_accepts_control_tf():
    d = as_system(control.tf([1.0], [1.0, -0.5], 1e-3))
    assert isinstance(d, DiscreteTF) and d.fs_hz == 1000.0
    c = as_system(control.tf([2.17e6], [1, 144, 1.96e7]))
    assert isinstance(c, ContinuousTF) and c.is_stable()
    with pytest.raises(TypeError, match="expected a DiscreteTF"):
        as_system([1, 2])


def test_discretize_zoh_keeps_dc_gain():
    g = ContinuousTF([2.17e6], [1.0, 144.0, 1.96e7])  # seed 003 Table 1
    gd = g.discretize(100e3)
    assert gd.dcgain() == pytest.approx(g.dcgain(), rel=1e-9)
    assert gd.is_stable() and gd.relative_degree == 1


def test_delay_response_is_unimodular():
    d = delay_response(W, 45.45)  # seed 000 Fig. 6: N = 45.45 at 1100 Hz
    np.testing.assert_allclose(np.abs(d), 1.0)
    np.testing.assert_allclose(np.angle(d[1]), -W[1] * 45.45)


def test_bad_polynomials():
    with pytest.raises(ValueError, match="den"):
        DiscreteTF([1.0], [0.0, 0.0], 1.0)
    with pytest.raises(ValueError, match="finite"):
        DiscreteTF([np.nan], [1.0], 1.0)
    with pytest.raises(ValueError, match="fs_hz"):
        DiscreteTF([1.0], [1.0], 0.0)
