"""synth.filters.zpetc: the ZPETC of Li et al. (eq. 18) and C.-X. Li et al. (2015, eq. 5-6)
against the papers' orders, and its invariants on any system with unstable zeros.

Sources: L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
nanopositioning stages ... low-pass FIR variable fractional delay filter", IEEE/ASME
T-Mech (Sec. III-B, eq. 18, 21-22); C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed
tracking of a nanopositioning stage using modified repetitive control", IEEE T-ASE 2015
(eq. 5-6, 22).
"""

from __future__ import annotations

import numpy as np
import pytest

from synth.filters.zpetc import zpetc
from synth.lti import DiscreteTF, feedback

W = np.linspace(0.0, np.pi, 4001)


def test_zpetc_seed000_closed_loop(plant000, pi_seed):
    # Seed 000 Sec. III-B: "n_u and n_c both have a value of 5, and r = 1 ... the order of the
    # phase compensator is 6" (eq. 18, m = n_c + r).
    t = feedback(plant000, pi_seed)
    inv = zpetc(t, normalisation="beta")
    assert (inv.n_u, inv.n_c, inv.r, inv.m) == (5, 5, 1, 6)
    # Seed 000 eq. (21)-(22): z^m C_i T = B_u B_f / beta^2, so |.| = |B_u|^2/beta^2 <= 1.
    prod = inv.led_response(W) * t.frequency_response(W)
    np.testing.assert_allclose(prod, inv.product_response(W), atol=1e-9)
    assert np.max(np.abs(prod.imag)) < 1e-9          # zero phase
    assert np.max(np.abs(prod)) <= 1.0 + 1e-12        # beta = sum |beta_i| bounds it
    assert inv.product_response(W).min() >= 0.0
    # the inverse itself is causal and stable
    assert np.max(np.abs(np.roots(inv.a))) < 1.0


def test_zpetc_seed001_plant(plant001):
    # Seed 001 eq. (5)-(6): n_u = 4 (both quadratics of eq. 22 have |roots|^2 > 1), d = 1, m = 5.
    inv = zpetc(plant001, normalisation="dc")
    assert (inv.n_u, inv.r, inv.m) == (4, 1, 5)
    # B_u(1)^2 normalisation: unity DC gain of z^m P_ZPET P (eq. 5).
    assert abs(inv.led_response([0.0])[0] * plant001.frequency_response([0.0])[0] - 1.0) < 1e-12


def test_zpetc_minimum_phase_is_exact_inverse():
    # No unstable zeros: ZPETC reduces to z^-r times the exact inverse (invariant).
    p = DiscreteTF([1.0, -0.5], [1.0, -0.2, 0.1, 0.0], 1e3)
    inv = zpetc(p, normalisation="dc")
    assert inv.n_u == 0 and inv.m == p.relative_degree
    np.testing.assert_allclose(inv.led_response(W) * p.frequency_response(W), 1.0, atol=1e-12)


def test_zpetc_bad_args(plant001):
    with pytest.raises(ValueError, match="normalisation"):
        zpetc(plant001, normalisation="unit")
    with pytest.raises(ValueError, match="improper"):
        zpetc(DiscreteTF([1.0, 0.0, 1.0], [1.0, 0.5], 1.0))


@pytest.mark.parametrize("seed", range(6))
def test_zero_phase_and_bounded_for_any_unstable_zeros(seed):
    """Invariants (eq. 21-22 of Li et al.): for random zeros inside and outside the unit
    circle, ``z^m C_i H = B_u(z^-1) B_u(z) / beta^2`` is real, in [0, 1] on the unit circle,
    and the inverse is causal and stable; its zeros are H's poles and the flipped unstable
    zeros (1/z_i)."""
    rng = np.random.default_rng(seed)
    zeros = np.concatenate([rng.uniform(1.2, 3.0, 2) * rng.choice([-1, 1], 2),
                            rng.uniform(-0.8, 0.8, 2)])
    poles = rng.uniform(-0.9, 0.9, 5)
    h = DiscreteTF(np.poly(zeros) * 0.3, np.poly(poles), 1e4)
    inv = zpetc(h, normalisation="beta")
    assert inv.n_u == 2 and inv.m == inv.n_u + h.relative_degree
    prod = inv.led_response(W) * h.frequency_response(W)
    np.testing.assert_allclose(prod, inv.product_response(W), atol=1e-9)
    assert np.max(np.abs(prod.imag)) < 1e-9
    assert prod.real.min() >= -1e-12 and prod.real.max() <= 1.0 + 1e-12
    assert np.max(np.abs(np.roots(inv.a))) < 1.0
    unstable = zeros[np.abs(zeros) > 1]
    inv_zeros = np.sort_complex(np.roots(inv.b[np.flatnonzero(inv.b)[0]:]))
    expected = np.sort_complex(np.concatenate([poles, 1.0 / unstable]).astype(complex))
    np.testing.assert_allclose(inv_zeros, expected, atol=1e-8)
