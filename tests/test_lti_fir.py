"""``synth.lti.fir_response`` / ``zero_phase_taps``: the one FIR response of the toolkit.

Each of the three task-local FIR responses it replaces is reproduced on its own inputs.  The
tolerance 1e-12 (absolute, on responses of O(1..10)) is a few hundred ulps: the task versions
sum in another order (FFT, cosine matrix), so bitwise equality is not expected.
"""

from __future__ import annotations

import numpy as np
import pytest

from synth.filters import lowpass as shared_lowpass
from synth.filters.lagrange import lagrange_taps
from synth.filters.lowpass import family_taps
from synth.lti import fir_response, zero_phase_taps

W = np.linspace(0.0, np.pi, 4001)
RNG = np.random.default_rng(20240501)


@pytest.mark.parametrize("n1", [-3, -1, 0, 2])
def test_agrees_with_vfd_fir_response(n1):
    # seed 000's F(z) = sum_n f_n z^-n, n = n1 ..: a Lagrange fractional delay (d = 0.45,
    # N = 45.45 at 1100 Hz) convolved with a 3-tap q, and random taps
    lif = np.convolve(lagrange_taps(0.45, 3), [0.25, 0.5, 0.25])
    for taps in (lif, RNG.standard_normal(31)):
        # the former vfd.schemes.fir_response(taps, n1, omega), now removed
        old = np.exp(-1j * np.outer(W, np.arange(n1, n1 + taps.size))) @ taps
        new = fir_response(taps, W, first_index=n1)
        assert new.shape == old.shape == (W.size,)
        np.testing.assert_allclose(new, old, rtol=0, atol=1e-12)


@pytest.mark.parametrize("half", [family_taps(0.25, 2)[2:], RNG.standard_normal(9) / 9])
def test_agrees_with_mrc_lowpass_zero_phase(half):
    # seed 001's q = h0 + 2 sum h_k cos(k w): the half representation of mrc_lowpass
    m = half.size - 1
    old = shared_lowpass.fir_response(half, W)
    new = fir_response(zero_phase_taps(half), W, first_index=-m)
    np.testing.assert_allclose(new.real, old, rtol=0, atol=1e-12)
    # zero phase: a symmetric FIR centred on n = 0 has a real response; what remains is
    # rounding of the e^{-jwk} + e^{jwk} pairs, ~1e-16 per unit of sum |h|
    assert np.max(np.abs(new.imag)) < 1e-15 * max(1.0, np.sum(np.abs(zero_phase_taps(half))))


def test_agrees_with_fir_inverse_on_fft_grid_mimo():
    # fir_inverse's taps [out][in][p] on omega = pi k/(n_grid - 1): 3x3 MIMO, 400 taps,
    # 4001 points (the size the issue names); the task's old response was this zero-padded
    # real FFT of length 2 (n_grid - 1)
    taps = RNG.standard_normal((3, 3, 400)) / 20
    n_grid = 4001
    omega = np.pi * np.arange(n_grid) / (n_grid - 1)
    old = np.moveaxis(np.fft.rfft(taps, n=2 * (n_grid - 1), axis=-1), -1, 0)
    new = fir_response(taps, omega)
    assert new.shape == old.shape == (n_grid, 3, 3)
    np.testing.assert_allclose(new, old, rtol=0, atol=1e-12)


def test_unity_dc_gain_of_normalised_taps():
    # H(0) = sum of the taps for every first_index: taps / sum(taps) have unity DC gain
    taps = RNG.uniform(0.1, 1.0, 17)
    taps /= taps.sum()
    for first in (-8, 0, 5):
        h0 = fir_response(taps, [0.0], first_index=first)[0]
        assert abs(h0 - 1.0) < 1e-14


def test_shapes_and_leading_axes():
    taps = RNG.standard_normal((2, 4, 5))
    out = fir_response(taps, W[:7], first_index=-2)
    assert out.shape == (7, 2, 4)
    # each leading entry is the SISO response of its own taps
    np.testing.assert_allclose(out[:, 1, 3], fir_response(taps[1, 3], W[:7], first_index=-2),
                               rtol=0, atol=1e-14)
    assert fir_response([1.0, 2.0], 0.3).shape == (1,)      # scalar omega: one frequency
    # zero_phase_taps keeps leading axes and mirrors the last one
    z = zero_phase_taps(np.arange(6.0).reshape(2, 3))
    assert z.tolist() == [[2.0, 1.0, 0.0, 1.0, 2.0], [5.0, 4.0, 3.0, 4.0, 5.0]]


def test_pure_delay_is_delay_response():
    # a single unit tap at index n is z^-n
    from synth.lti import delay_response

    np.testing.assert_allclose(fir_response([1.0], W, first_index=7), delay_response(W, 7),
                               rtol=0, atol=1e-15)


@pytest.mark.parametrize("kwargs, match", [
    ({"taps": [], "omega": W}, "taps: expected at least one tap"),
    ({"taps": [1.0, np.nan], "omega": W}, "taps: expected finite"),
    ({"taps": [1.0], "omega": np.ones((2, 2))}, "omega: expected a finite 1-D grid"),
    ({"taps": [1.0], "omega": W, "first_index": 1.5}, "first_index: expected an integer"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        fir_response(**kwargs)
    with pytest.raises(ValueError, match="half_taps"):
        zero_phase_taps([])
