"""The least-squares FIR inverse of synth.filters (fir_inverse, fir_inverse_joint).

Omidbeike, Eielsen, Yong, Fleming (eq. 8-16): fit the causal taps ``a`` of ``F`` so that
``F(k) ~ G(k)^-1 e^{-j w_k q}`` per element (eq. 11), or -- the joint fit --
``G(k) F(k) ~ I e^{-j w_k q}``.  The numbers here come from algebra, not from a published
table: a plant whose inverse is an FIR is fitted exactly, and the two ways of solving one
least squares (a factorisation, CVXPY on the compressed system) agree.
"""

from __future__ import annotations

import numpy as np
import pytest

from synth.filters.fir_inverse import (
    elementwise_objective,
    eq9_delay,
    fit_elementwise,
    fit_elementwise_cvxpy,
    parse_window,
    window_taps,
    window_values,
)
from synth.filters.fir_inverse_joint import fit_joint, fit_joint_cvxpy, product_objective

#: An exact fit's taps are the inverse's coefficients to rounding (observed 7e-16).
EXACT_ATOL = 1e-12
#: CVXPY (Clarabel's default tolerances) against the closed forms, on the compressed
#: systems: objectives agree to ~5e-12 relative and taps to ~2e-12 (observed).
SOLVER_RTOL = 1e-8
SOLVER_ATOL = 1e-8

OMEGA = np.linspace(0.0, np.pi, 257)  # the one-sided uniform grid pi k / (M - 1), M = 257
Z1 = np.exp(-1j * OMEGA)               # z^-1 on the grid
MIX = np.array([[1.0, 0.3], [-0.2, 0.8]])  # a well-conditioned cross-coupling


def _all_pole():
    """``G = MIX / (1 - 0.6 z^-1)``: its inverse ``MIX^-1 (1 - 0.6 z^-1)`` is an FIR."""
    G = (1.0 / (1.0 - 0.6 * Z1))[:, None, None] * MIX[None]
    p, q = 8, 4
    ref = np.zeros((2, 2, p))
    ref[:, :, q] = np.linalg.inv(MIX)          # z^-q F: the inverse delayed by q
    ref[:, :, q + 1] = -0.6 * np.linalg.inv(MIX)
    return G, p, q, ref


def _resonant():
    """A delayed lightly damped resonance with a zero at -0.7: its inverse is not an FIR."""
    den = 1.0 - 1.6 * np.cos(0.3) * Z1 + 0.64 * Z1**2
    return ((1.0 + 0.7 * Z1) * Z1 / den)[:, None, None] * MIX[None]


def test_elementwise_fit_recovers_an_fir_inverse():
    G, p, q, ref = _all_pole()
    fit = fit_elementwise(OMEGA, np.linalg.inv(G), p, q)
    assert fit.taps.shape == (2, 2, p) and fit.delay == q and fit.status == "optimal"
    assert np.abs(fit.taps - ref).max() < EXACT_ATOL
    assert fit.objective == pytest.approx(0.0, abs=1e-20)


def test_joint_fit_recovers_an_fir_inverse():
    G, p, q, ref = _all_pole()
    fit = fit_joint(OMEGA, G, p, q)
    assert np.abs(fit.taps - ref).max() < EXACT_ATOL
    # G F = I z^-q exactly: the product error vanishes
    assert product_objective(OMEGA, G, fit.taps, q) == pytest.approx(0.0, abs=1e-20)


@pytest.mark.parametrize("tap_energy", [0.0, 1e-3])
def test_elementwise_qr_and_cvxpy_agree(tap_energy):
    G = _resonant()
    H = np.linalg.inv(G)
    cf = fit_elementwise(OMEGA, H, 12, 6, tap_energy=tap_energy)
    cv = fit_elementwise_cvxpy(OMEGA, H, 12, 6, tap_energy=tap_energy)
    assert cv.status == "optimal"
    assert cf.objective > 1.0  # not an exact fit: the comparison means something
    assert cv.objective == pytest.approx(cf.objective, rel=SOLVER_RTOL)
    assert np.abs(cv.taps - cf.taps).max() < SOLVER_ATOL
    # the reported objective is eq. (11) summed over the elements, at the taps
    assert elementwise_objective(OMEGA, H, cf.taps, 6, tap_energy=tap_energy) == \
        pytest.approx(cf.objective, rel=1e-12)


@pytest.mark.parametrize("tap_energy", [0.0, 1e-3])
def test_joint_cholesky_and_cvxpy_agree(tap_energy):
    G = _resonant()
    cf = fit_joint(OMEGA, G, 12, 6, tap_energy=tap_energy)
    cv = fit_joint_cvxpy(OMEGA, G, 12, 6, tap_energy=tap_energy)
    assert cv.status == "optimal"
    assert cv.objective == pytest.approx(cf.objective, rel=SOLVER_RTOL)
    assert np.abs(cv.taps - cf.taps).max() < SOLVER_ATOL
    reg = tap_energy * np.sum(cf.taps**2)
    assert product_objective(OMEGA, G, cf.taps, 6) + reg == pytest.approx(cf.objective,
                                                                          rel=1e-12)


def test_joint_fit_minimises_the_product_error():
    # the element-wise fit of G^-1 is one candidate of the joint least squares
    G = _resonant()
    joint = fit_joint(OMEGA, G, 12, 6)
    elem = fit_elementwise(OMEGA, np.linalg.inv(G), 12, 6)
    assert joint.objective < product_objective(OMEGA, G, elem.taps, 6)


def test_joint_fit_on_any_grid():
    # the reversed grid is not the uniform one: direct sums instead of FFTs, same least squares
    G = _resonant()
    fft = fit_joint(OMEGA, G, 12, 6)
    direct = fit_joint(OMEGA[::-1], G[::-1], 12, 6)
    assert np.abs(fft.taps - direct.taps).max() < EXACT_ATOL
    assert direct.objective == pytest.approx(fft.objective, rel=1e-12)


def test_weight_zero_ignores_frequencies():
    # W(k) = 0 above pi/2: the fit sees only the lower half, where the resonance is
    G = _resonant()
    w = (OMEGA <= np.pi / 2).astype(float)
    fit = fit_elementwise(OMEGA, np.linalg.inv(G), 12, 6, weight=w)
    low = OMEGA <= np.pi / 2
    half = fit_elementwise(OMEGA[low], np.linalg.inv(G)[low], 12, 6)
    assert np.abs(fit.taps - half.taps).max() < 1e-10
    with pytest.raises(ValueError, match="weight: expected 257 finite non-negative values"):
        fit_elementwise(OMEGA, np.linalg.inv(G), 12, 6, weight=-w)


def test_window_centred_on_the_delay():
    # eq. (9): q = p/2 (even p), (p + 1)/2 (odd p); the window peaks at n = q, symmetric
    assert (eq9_delay(400), eq9_delay(11)) == (200, 6)
    g = window_values(400, 200, "hann")
    assert g[200] == 1.0 and g[0] == 0.0
    assert np.allclose(g[200 - 50], g[200 + 50], rtol=0, atol=1e-15)
    taps = np.arange(24.0).reshape(2, 3, 4)
    assert np.array_equal(window_taps(taps, 2, None), taps)
    assert np.array_equal(window_taps(taps, 2, "none"), taps)
    assert np.allclose(window_taps(taps, 2, "hann"), taps * [0.0, 0.5, 1.0, 0.5],
                       rtol=0, atol=1e-15)


def test_parse_window():
    assert parse_window("none") is None and parse_window(None) is None
    assert parse_window("blackman") == "blackman"
    assert parse_window(("kaiser", 8.0)) == ("kaiser", 8.0)
    with pytest.raises(ValueError, match="segment_window: expected 'none' or a scipy"):
        parse_window("no-such-window", key="segment_window")
