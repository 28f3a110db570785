"""synth.filters.lowpass: the zero-phase low-pass q of modified repetitive control.

The family ``q = (a z^-1 + b + a z)^i`` with ``2a + b = 1`` (C.-X. Li, G.-Y. Gu, M.-J. Yang,
L.-M. Zhu, "High-speed tracking of a nanopositioning stage using modified repetitive
control", IEEE T-ASE, 2015, eq. 10) and the general symmetric FIR ``[h_M .. h_0 .. h_M]``.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from synth.filters.lowpass import (
    family_cutoff,
    family_response,
    family_taps,
    fir_cutoff,
    fir_response,
)
from synth.lti import fir_response as lti_fir_response

W = np.linspace(0.0, np.pi, 1001)

#: Floating-point agreement of responses computed two ways (sums of a few taps of size <= 1).
RTOL = 1e-12

#: Tolerance of the root found by brentq (its xtol), well above the rounding of arccos.
ROOT_TOL = 1e-12


@pytest.mark.parametrize(("a", "i"), [(0.25, 1), (0.2218, 3), (0.1, 7), (0.4, 2)])
def test_family_taps_unit_dc_gain_and_symmetric(a, i):
    taps = family_taps(a, i)
    assert taps.size == 2 * i + 1
    assert taps.sum() == pytest.approx(1.0, rel=RTOL)       # q(1) = (a + b + a)^i = 1
    np.testing.assert_allclose(taps, taps[::-1], rtol=RTOL, atol=0.0)


@pytest.mark.parametrize(("a", "i"), [(0.25, 1), (0.2218, 3), (0.1, 7)])
def test_family_response_is_the_zero_phase_response_of_its_taps(a, i):
    # the causal taps delayed by i samples: e^{j omega i} H(e^{j omega}) is real and equal to q
    h = lti_fir_response(family_taps(a, i), W, first_index=-i)
    np.testing.assert_allclose(h.imag, 0.0, atol=RTOL)      # zero phase
    np.testing.assert_allclose(h.real, family_response(a, i, W), rtol=0.0, atol=RTOL)
    assert family_response(a, i, [0.0])[0] == 1.0


@pytest.mark.parametrize(("a", "i", "gain"), [(0.25, 1, 0.707), (0.2218, 3, 0.707),
                                               (0.1, 5, 0.5)])
def test_family_cutoff_against_a_root_of_the_response(a, i, gain):
    # an independent computation: the root of |q(omega)| - gain on the monotone passband
    # (q decreases from 1 until its first zero, s = 0 at cos omega = 1 - 1/(2a), or pi)
    top = np.arccos(1.0 - 1.0 / (2.0 * a)) if a > 0.25 else np.pi
    wc = brentq(lambda w: family_response(a, i, w) - gain, 1e-9, top, xtol=ROOT_TOL)
    assert family_cutoff(a, i, gain) == pytest.approx(wc, abs=10 * ROOT_TOL)


def test_family_cutoff_of_the_papers_filter():
    # (z^-1 + 2 + z)/4 = cos^2(omega/2) = 0.707 at omega = 2 arccos(sqrt(0.707)): the 9.1 kHz of
    # Li et al. Sec. III-C at fs = 50 kHz
    wc = 2.0 * np.arccos(np.sqrt(0.707))
    assert family_cutoff(0.25, 1) == pytest.approx(wc, rel=RTOL)
    assert wc * 50e3 / (2 * np.pi) == pytest.approx(9103.3, abs=0.05)


def test_family_cutoff_without_a_crossing_is_nan():
    assert np.isnan(family_cutoff(0.0, 2))        # q = 1 everywhere
    assert np.isnan(family_cutoff(0.01, 1))       # |q(pi)| = 0.96 > 0.707


def test_fir_response_of_the_family_half_taps():
    # the half [h0 .. hM] of the family's taps gives the family's response
    taps = family_taps(0.2218, 3)
    np.testing.assert_allclose(fir_response(taps[3:], W), family_response(0.2218, 3, W),
                               rtol=0.0, atol=RTOL)


def test_fir_cutoff_interpolates_on_the_grid():
    # cos^2(omega/2) falls to 1/2 at pi/2 (a grid point of W): the interpolation returns it
    assert fir_cutoff([0.5, 0.25], W, 0.5) == pytest.approx(np.pi / 2, abs=1e-12)
    # on a coarse grid the linear interpolation is within the grid step of the exact cutoff
    coarse = np.linspace(0.0, np.pi, 33)
    exact = 2.0 * np.arccos(np.sqrt(0.707))
    assert abs(fir_cutoff([0.5, 0.25], coarse) - exact) < coarse[1]
    assert np.isnan(fir_cutoff([1.0], W))          # q = 1: never below the gain
    assert fir_cutoff([0.5, 0.25], W, 1.5) == 0.0   # below the gain from the start
