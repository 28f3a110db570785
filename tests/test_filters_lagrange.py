"""Lagrange fractional-delay taps (synth.filters.lagrange).

Sources: the Lagrange interpolation formula ``A_k = prod_{i != k} (d - i)/(k - i)`` (Li,
Chen, Aphale, Zhu, eq. 25 of their fractional RC paper, docs/references.md; the classical
design of T. I. Laakso, V. Valimaki, M. Karjalainen, U. K. Laine, "Splitting the unit delay",
IEEE Signal Processing Magazine, 1996).  Tolerances: 1e-14 absolute on taps of magnitude
<= 1 (a few roundings of products of at most M = 5 factors).
"""

from __future__ import annotations

import numpy as np
import pytest

from synth.filters.lagrange import lagrange_g, lagrange_taps

#: Rounding of taps made of a handful of products and quotients of small numbers.
TOL = 1e-14


@pytest.mark.parametrize("order", [1, 2, 3, 5])
def test_taps_sum_to_one_for_every_delay(order):
    # unity DC gain: interpolating a constant gives the constant
    d = np.linspace(0.0, order, 37)
    np.testing.assert_allclose(lagrange_taps(d, order).sum(axis=-1), 1.0, rtol=0, atol=TOL)


def test_cubic_half_sample_delay_is_the_known_filter():
    # M = 3, d = 1.5 (the middle of the taps): [-1, 9, 9, -1] / 16 (Laakso et al. 1996)
    np.testing.assert_allclose(lagrange_taps(1.5, 3), np.array([-1, 9, 9, -1]) / 16,
                               rtol=0, atol=TOL)


def test_first_order_is_linear_interpolation():
    np.testing.assert_allclose(lagrange_taps(0.3, 1), [0.7, 0.3], rtol=0, atol=TOL)


@pytest.mark.parametrize("order, d", [(3, 1.3), (3, 1.75), (4, 2.2), (5, 2.5)])
def test_delay_is_exact_on_polynomials_up_to_the_order(order, d):
    # y[n] = sum_k A_k x[n - k] equals x(n - d) for every polynomial x of degree <= M
    n = 10.0
    for degree in range(order + 1):
        x = np.polynomial.Polynomial(np.arange(1.0, degree + 2.0))
        got = lagrange_taps(d, order) @ x(n - np.arange(order + 1))
        assert got == pytest.approx(x(n - d), rel=1e-12)


def test_integer_delays_are_unit_impulses():
    taps = lagrange_taps(np.arange(4.0), 3)
    np.testing.assert_allclose(taps, np.eye(4), rtol=0, atol=TOL)


def test_farrow_matrix_gives_the_cascade_with_q_for_every_delay():
    q = np.array([0.25, 0.5, 0.25])
    G = lagrange_g(q, 3)
    assert G.shape == (6, 4)
    for d in np.linspace(1.0, 2.0, 9):
        np.testing.assert_allclose(G @ d ** np.arange(4),
                                   np.convolve(lagrange_taps(d, 3), q), rtol=0, atol=TOL)
