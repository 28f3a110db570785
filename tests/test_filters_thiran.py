"""synth.filters.thiran: the Thiran all-pass fractional delay and the delay split.

Laakso, Valimaki, Karjalainen, Laine, "Splitting the unit delay", IEEE Signal Processing
Magazine 13(1), 1996: Thiran's all-pass ``z^-N A(z^-1)/A(z)`` has unit modulus at every
frequency and a maximally flat group delay equal to ``d`` at DC; it is stable for
``d > N - 1``.
"""

from __future__ import annotations

import numpy as np
import pytest

from synth.filters.thiran import delay_split, thiran, thiran_zpk
from synth.harness.stages import Stage

#: |H| = 1 is exact up to rounding of the coefficients (b is a reversed).
ALLPASS_TOL = 1e-12
#: Group delay at DC from a finite difference of the unwrapped phase on a grid starting at
#: 1e-4 rad/sample: the maximally flat delay matches ``d`` to this relative tolerance.
DC_DELAY_RTOL = 1e-4
#: The closed-form DC group delay (below) against ``d``: rounding only.
EXACT_DELAY_TOL = 1e-12

CASES = [(1, 1.3), (2, 2.2291), (3, 2.7), (4, 3.6), (6, 5.9)]


def _dc_group_delay(b, a) -> float:
    """Group delay at ``omega = 0`` of ``b(z^-1)/a(z^-1)`` in closed form:
    ``sum k b_k / sum b_k - sum k a_k / sum a_k``."""
    k = np.arange(len(b))
    return float(k @ b / b.sum() - k @ a / a.sum())


@pytest.mark.parametrize("order, d", CASES)
def test_allpass_unit_modulus_and_dc_group_delay(order, d):
    b, a = thiran(d, order)
    assert np.array_equal(b, a[::-1]) and a[0] == 1.0
    w = np.linspace(1e-4, 0.5, 50)
    h = Stage.filter(b, a).frequency_response(w)
    assert np.allclose(np.abs(h), 1.0, atol=ALLPASS_TOL)
    gd = -np.gradient(np.unwrap(np.angle(h)), w)
    assert gd[0] == pytest.approx(d, rel=DC_DELAY_RTOL)
    assert abs(_dc_group_delay(b, a) - d) < EXACT_DELAY_TOL
    assert np.all(np.abs(np.roots(a)) < 1)   # stable for d > N - 1


def test_first_order_coefficient_is_laakso_closed_form():
    # N = 1: a_1 = (1 - d)/(1 + d) (Laakso et al.), here d = 1.5: -0.2
    for d in (0.5, 1.5, 3.25):
        b, a = thiran(d, 1)
        assert a[1] == pytest.approx((1 - d) / (1 + d), abs=1e-15)


@pytest.mark.parametrize("order, d", CASES)
def test_factors_reproduce_the_polynomials(order, d):
    b, a = thiran(d, order)
    z, p, k = thiran_zpk(d, order)
    assert np.allclose(np.sort_complex(z), np.sort_complex(1.0 / p), rtol=1e-10)
    assert np.allclose(k * np.real(np.poly(z)), b, rtol=1e-10, atol=1e-12)
    assert np.allclose(np.real(np.poly(p)), a, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("order", [1, 2, 3, 5])
def test_integer_delay_is_the_pure_delay(order):
    # d = N: a = [1, 0, ..., 0], b = [0, ..., 0, 1]: H = z^-N exactly (the limit of the
    # formula, whose a_0 is 0/0 there)
    b, a = thiran(float(order), order)
    assert a.tolist() == [1.0] + [0.0] * order and b.tolist() == [0.0] * order + [1.0]


def test_rejects_unstable_delays_and_orders():
    with pytest.raises(ValueError, match="d > 1"):
        thiran(0.9, 2)
    with pytest.raises(ValueError, match="order: expected >= 1"):
        thiran(1.0, 0)


@pytest.mark.parametrize("total", [3969.2291, 3.0, 2.5, 1.49, 1000.0 - 1e-9, 40.75])
@pytest.mark.parametrize("order", [1, 2, 3, 5])
def test_delay_split_invariants(total, order):
    big, frac = delay_split(total, order)
    assert isinstance(big, int)
    assert big + frac == pytest.approx(total, abs=1e-12 * max(1.0, total))
    assert order - 0.5 <= frac < order + 0.5
    if frac > order - 1:   # the Thiran filter of the remainder is stable
        assert np.all(np.abs(np.roots(thiran(frac, order)[1])) < 1)


def test_delay_split_of_a_scan_period():
    # 25 Hz at 100 kHz less delta* = 307.709 us (seed 003 Table 4): 3969.2291 samples
    big, frac = delay_split(3969.2291, 2)
    assert big == 3967 and frac == pytest.approx(2.2291, abs=1e-9)
