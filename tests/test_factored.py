"""Factored forms (synth.factored): the high-rate loop of seed 003's stage, computed from its
zeros, poles and gain, against a 60-digit reference; and the invariants of each piece."""

from __future__ import annotations

import numpy as np
import pytest

from synth.factored import (
    cascade_state_space,
    causal_response,
    causal_sections,
    closed_loop_poles,
    factors_from_values,
    factors_to_values,
    zoh_zpk,
    zpk_response,
)
from synth.filters.zpetc import zpetc
from synth.lti import ContinuousTF, DiscreteTF, feedback, pi_controller
from synth.tasks.compose.digital import DigitalSpec, dsp_plant

# Seed 003 eq. (3), Table 1 (Eielsen, Gravdahl, Leang): G(s) = 2.17e6 / (s^2 + 144 s + 1.96e7),
# between W_r = W_a, the 2nd-order Butterworth of eq. (17) at 745.03 Hz, sampled by a ZOH at
# fs = 100 kHz (Sec. 5.2), closed by the PI k_p = 1, k_i = 8397.93
# (problems/compose_continuous_stage.toml).
STAGE = ContinuousTF([2.17e6], [1.0, 144.0, 1.96e7])
DIGITAL = DigitalSpec(100e3, 2, 745.03)

# The same ZOH in mpmath at 60 digits (mp.dps = 60): the chain in controllable form,
# [Ad Bd] = expm([[A Ts, B Ts], [0, 0]]), numerator = charpoly(Ad - Bd C) - charpoly(Ad)
# (Faddeev-LeVerrier), zeros by mp.polyroots; the closed loop's poles the roots of
# den_P den_C + num_P num_C in the same arithmetic.
MP_ZEROS = [-50.2411268376184, -4.45539686755132, -0.981061286911902, -0.216025889218076,
            -0.0191572315532381]
MP_GAIN = 1.4197527525951576e-12          # leading coefficient of the sampled numerator
MP_POLE_MODULUS = 0.995362613093430618    # largest closed-loop pole modulus


def test_zoh_of_the_seed003_stage_matches_the_60_digit_reference():
    p = dsp_plant(STAGE, DIGITAL)
    z = np.sort(p.zeros().real)
    # 1e-8 relative: the zeros are eigenvalues of a pencil whose entries carry the matrix
    # exponential's rounding (~1e-15 of entries of size 1e-5 T_s-scaled); the polynomial route
    # (scipy cont2discrete) was off by 2 % on the zero near -1
    np.testing.assert_allclose(z, MP_ZEROS, rtol=1e-8)
    assert np.all(np.abs(p.zeros().imag) == 0)
    assert p.factors[2] == pytest.approx(MP_GAIN, rel=1e-9)
    # the poles map exactly: exp(p T_s) of the continuous ones
    cont = DIGITAL.analog_chain(STAGE).poles()
    np.testing.assert_allclose(np.sort_complex(p.poles()), np.sort_complex(np.exp(cont * 1e-5)),
                               rtol=1e-15)


def test_closed_loop_poles_match_the_60_digit_reference():
    p = dsp_plant(STAGE, DIGITAL)
    t = feedback(p, pi_controller(1.0, 8397.93, 100e3))
    # 1e-12: the eigenvalues of the cascades' loop; as roots of the expanded polynomial the
    # modulus moved in its 6th digit with the BLAS kernel (0.9953632 / 0.9953648)
    assert np.abs(t.poles()).max() == pytest.approx(MP_POLE_MODULUS, rel=1e-12)
    assert t.poles().size == 7 and t.zeros().size == 6


def test_the_zpetc_of_that_loop_counts_two_unstable_zeros():
    # -50.24 and -4.455 are outside the unit circle; -0.98106 is inside (by 0.019): the
    # classification that moved with the BLAS kernel when the zero came out as -1.0035
    t = feedback(dsp_plant(STAGE, DIGITAL), pi_controller(1.0, 8397.93, 100e3))
    inv = zpetc(t, normalisation="beta")
    assert inv.n_u == 2
    w = np.linspace(1e-4, np.pi - 1e-4, 257)
    led = inv.led_response(w) * t.frequency_response(w)
    # z^m C_i T = B_u(z^-1) B_u(z)/beta^2: real, non-negative, at most 1 (seed 000 eq. 18)
    np.testing.assert_allclose(led, inv.product_response(w), rtol=1e-9, atol=1e-12)
    assert np.all(inv.product_response(w) <= 1.0 + 1e-12)


def test_zoh_equals_scipy_on_a_well_conditioned_system():
    from scipy import signal

    g = ContinuousTF([3.0, 6.0], [1.0, 3.0, 2.0])   # zeros/poles of order 1, T_s = 0.1
    d = g.discretize(10.0)
    num, den, _ = signal.cont2discrete((g.num, g.den), 0.1)
    w = np.linspace(0, np.pi, 9)
    ref = np.polyval(np.ravel(num), np.exp(1j * w)) / np.polyval(den, np.exp(1j * w))
    np.testing.assert_allclose(d.frequency_response(w), ref, rtol=1e-12)


def test_cascade_state_space_realises_the_factors():
    z, p, k = [-0.5, 0.2 + 0.3j, 0.2 - 0.3j], [0.9, 0.95 + 0.1j, 0.95 - 0.1j, 0.1], 0.3
    a, b, c, d = cascade_state_space(z, p, k)
    x = np.exp(1j * np.array([0.01, 0.5, 3.0]))
    h = np.array([(c @ np.linalg.solve(xi * np.eye(a.shape[0]) - a, b) + d)[0, 0] for xi in x])
    np.testing.assert_allclose(h, zpk_response(z, p, k, x), rtol=1e-12)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(a)), np.sort_complex(p),
                               atol=1e-14)


def test_zoh_of_a_double_integrator_keeps_its_poles_on_the_circle():
    z, p, k = zoh_zpk([], [0.0, 0.0], 1.0, 1e-3)   # 1/s^2: (T^2/2)(z + 1)/(z - 1)^2
    assert np.allclose(p, 1.0) and np.allclose(z, -1.0)
    assert k == pytest.approx(0.5e-6, rel=1e-12)


def test_causal_sections_are_the_same_filter():
    zeros = np.array([0.999, 0.998 + 0.01j, 0.998 - 0.01j, -50.0, 0.5, 0.3])
    poles = np.array([-0.98, 0.2 + 0.1j, 0.2 - 0.1j])
    secs = causal_sections(zeros, poles, 2.5)
    assert all(s[0].size <= 2 and s[1].size <= 2 for s in secs)
    zinv = np.exp(-1j * np.linspace(0, np.pi, 33))
    whole = causal_response(zeros, poles, 2.5, zinv)
    parts = np.prod([causal_response(*s, zinv) for s in secs], axis=0)
    np.testing.assert_allclose(parts, whole, rtol=1e-12)


def test_closed_loop_poles_agree_with_the_polynomial_form_at_low_order():
    p = DiscreteTF([0.5], [1.0, -0.5], 1.0)
    c = DiscreteTF([1.0], [1.0], 1.0)
    poles = closed_loop_poles(p.zpk(), c.zpk())
    assert poles.tolist() == [0.0]    # z - 0.5 + 0.5 = z


def test_factors_round_trip_through_json():
    f = (np.array([0.5, 0.1 + 0.2j, 0.1 - 0.2j]), np.array([0.9]), -3.0)
    back = factors_from_values(factors_to_values(f))
    for a, b in zip(back[:2], f[:2], strict=True):
        assert np.array_equal(a, b)
    assert back[2] == f[2]
