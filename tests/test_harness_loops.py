"""PluginLoop / Stage frequency-domain identities and validation.

Covers synth.harness.plugin_loop, synth.harness.stages and synth.harness.statespace.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from scipy import signal

from synth.harness import (
    PluginLoop,
    Stage,
    StateSpace,
    as_state_space,
    chain_response,
    pi_state_space,
    two_degree_of_freedom,
    unity_feedback,
)

FS_HZ = 50e3
Q3 = [0.25, 0.5, 0.25]
W = np.linspace(1e-3, np.pi - 1e-3, 257)  # avoid the exact poles at 0 for the raw formulas


def tf(num, den, w):
    """Reference frequency response of num(z)/den(z) (descending powers of z)."""
    z = np.exp(1j * np.asarray(w))
    return np.polyval(num, z) / np.polyval(den, z)


@pytest.fixture
def parts(plant000, pi_seed):
    p = tf(plant000.num, plant000.den, W)
    c = tf(pi_seed.num, pi_seed.den, W)
    return p, c


def test_plant_and_controller_responses_match_scipy(plant000, pi_seed, parts):
    p, c = parts
    loop = PluginLoop(plant000, pi_seed)
    assert np.allclose(loop.plant_response(W), p, rtol=1e-9)
    kr, ky = loop.controller_response(W)
    assert np.allclose(kr, c, rtol=1e-12) and np.allclose(ky, -c, rtol=1e-12)


def test_unity_reference_injection_sensitivity(plant000, pi_seed, parts):
    # seed 000 Fig. 1: S = 1 / (1 + P C (1 + L)), L built independently here
    p, c = parts
    n = 45
    rc = [Stage.loop(Q3, delay=n - 1), Stage.filter(Q3, delay=n - 8, gain=0.8)]
    zi = np.exp(-1j * W)
    q = 0.25 + 0.5 * zi + 0.25 * zi**2
    lval = 0.8 * q * zi ** (n - 8) / (1 - q * zi ** (n - 1))
    loop = PluginLoop(plant000, pi_seed, rc)
    assert np.allclose(loop.rc_response(W), lval, rtol=1e-10)
    assert np.allclose(loop.sensitivity(W), 1 / (1 + p * c * (1 + lval)), rtol=1e-9)
    assert np.allclose(loop.baseline_sensitivity(W), 1 / (1 + p * c), rtol=1e-9)
    assert np.allclose(loop.complementary(W), 1 - 1 / (1 + p * c * (1 + lval)), rtol=1e-9,
                       atol=1e-12)


def test_seed001_eq8_with_feedback_chain(plant000, pi_seed, parts):
    # seed 001 eq. (8): S = (1 - z^-m Q) / (1 + P C + (P P_inv - z^-m) Q), Q = eq. (7) with q
    p, c = parts
    n, m, beta = 100, 4, 0.9
    zi = np.exp(-1j * W)
    q = 0.25 + 0.5 * zi + 0.25 * zi**2  # causal z^-1 q
    qq = (1 - beta) * zi ** (n - m - 1) * q / (1 - beta * zi**n)
    pinv_b, pinv_a = [0.5, -0.2, 0.1], [1.0, -0.3]
    pinv = tf(pinv_b, [1.0, -0.3, 0.0], W)  # the same filter in descending powers of z
    loop = PluginLoop(plant000, pi_seed,
                      [Stage.filter(Q3, delay=n - m - 1, gain=1 - beta),
                       Stage.loop(delay=n, gain=beta)],
                      inject="plant_input", rc_input=Stage.filter(pinv_b, pinv_a),
                      rc_feedback=Stage.filter(delay=m))
    eq8 = (1 - zi**m * qq) / (1 + p * c + (p * pinv - zi**m) * qq)
    assert np.allclose(loop.sensitivity(W), eq8, rtol=1e-9)
    # eq. (13): T = 1 - S
    assert np.allclose(loop.complementary(W), (p * c + p * pinv * qq) /
                       (1 + p * c + (p * pinv - zi**m) * qq), rtol=1e-8)


def test_general_formula_of_the_notes(plant000, pi_seed):
    # S = (1 - P (K_r + K_y) - G L M) / (1 - P K_y + G L (E P - M)) for a two-DOF controller
    k = two_degree_of_freedom(pi_seed, reference_filter=([0.4], [1.0, -0.6]),
                              feedback_filter=([0.7, 0.1], [1.0, 0.2]))
    for inject in PluginLoop.INJECT:
        loop = PluginLoop(plant000, k, [Stage.loop([0.9], delay=30), Stage.filter(gain=0.1)],
                          inject=inject, rc_input=Stage.filter([1.0, 0.3]),
                          rc_feedback=Stage.filter([0.5], delay=2))
        p = loop.plant_response(W)
        kr, ky = loop.controller_response(W)
        lval = loop.rc_response(W)
        e = chain_response(loop.rc_input, W)
        m = chain_response(loop.rc_feedback, W)
        g = kr if inject == "reference" else 1.0
        ref = (1 - p * (kr + ky) - g * lval * m) / (1 - p * ky + g * lval * (e * p - m))
        assert np.allclose(loop.sensitivity(W), ref, rtol=1e-9)
        # and the full state space has the same e/r response (two independent derivations)
        ss = loop.state_space()
        assert np.allclose(ss.frequency_response(W)[:, 0, 0], ref, rtol=1e-8)


def test_two_degree_of_freedom_responses(pi_seed):
    k = two_degree_of_freedom(pi_seed, reference_filter=([0.4], [1.0, -0.6]),
                              feedback_filter=([0.7, 0.1], [1.0, 0.2]))
    h = k.frequency_response(W)
    c = tf(pi_seed.num, pi_seed.den, W)
    assert np.allclose(h[:, 0, 0], c * tf([0.4], [1.0, -0.6], W), rtol=1e-10)
    assert np.allclose(h[:, 0, 1], -c * tf([0.7, 0.1], [1.0, 0.2], W), rtol=1e-10)


def test_sensitivity_is_finite_at_dc_and_at_harmonics(plant000, pi_seed):
    # integrator (PI) and internal model 1/(1 - z^-N) both have poles on the grid: S must be
    # their limit, 0 (integral action / internal model principle), not nan
    n = 50
    loop = PluginLoop(plant000, pi_seed, [Stage.loop(delay=n), Stage.filter(gain=0.2)])
    w = 2 * np.pi * np.arange(4) / n
    s = loop.sensitivity(w)
    assert np.all(np.isfinite(s))
    assert np.max(np.abs(s)) < 1e-12
    assert abs(loop.baseline_sensitivity([0.0])[0]) < 1e-12


def test_baseline_poles_match_python_control(plant000, pi_seed):
    sys_p = control.tf(plant000.num, plant000.den, 1 / FS_HZ)
    sys_c = control.tf(pi_seed.num, pi_seed.den, 1 / FS_HZ)
    ref = np.sort_complex(control.poles(control.feedback(sys_p * sys_c, 1)))
    got = np.sort_complex(PluginLoop(plant000, pi_seed).baseline_poles())
    assert np.allclose(got, ref, atol=1e-8)
    assert PluginLoop(plant000, pi_seed).is_stable()


def test_unstable_baseline_is_detected(plant000):
    assert not PluginLoop(plant000, pi_state_space(2.0, 6000.0, FS_HZ)).is_stable()


def test_full_loop_stability_follows_small_gain(plant000, pi_seed):
    # |q (1 - kc T0 z^l)| < 1 <=> stable, for the reference-injected RC of seed 000 Fig. 1
    base = PluginLoop(plant000, pi_seed)
    w = np.linspace(0, np.pi, 4001)
    t0 = base.baseline_complementary(w)
    qz = 0.5 + 0.5 * np.cos(w)
    n = 50
    for lead, kc in [(0, 1.0), (2, 0.5), (7, 1.0), (6, 0.2)]:
        sg = np.max(np.abs(qz * (1 - kc * t0 * np.exp(1j * w * lead))))
        loop = PluginLoop(plant000, pi_seed, [Stage.loop(Q3, delay=n - 1),
                                              Stage.filter(Q3, delay=n - lead - 1, gain=kc)])
        assert loop.is_stable(include_rc=True) == (sg < 1), (lead, kc, sg)


def test_hidden_integrator_mode_is_ignored(plant000, pi_seed):
    # plant-input RC with unit DC gain + PI integrator: a mode sits at z = 1 but is hidden
    n = 50
    loop = PluginLoop(plant000, pi_seed, [Stage.loop(Q3, delay=n - 1),
                                          Stage.filter(Q3, delay=n - 8, gain=0.3)],
                      inject="plant_input")
    assert np.max(np.abs(loop.poles())) == pytest.approx(1.0, abs=1e-9)
    assert loop.is_stable(include_rc=True)
    assert loop.unstable_modes().size == 0


def test_stage_state_space_matches_frequency_response():
    for st in (Stage.filter([0.2, 0.5], [1.0, -0.4], delay=3, gain=2.0),
               Stage.loop(Q3, [1.0, -0.1], delay=6, gain=0.7)):
        h = st.state_space().frequency_response(W)[:, 0, 0]
        assert np.allclose(h, st.frequency_response(W), rtol=1e-10)
        assert np.allclose(st.inverse_response(W) * st.frequency_response(W), 1.0)


def test_stage_normalises_a0():
    st = Stage.filter([2.0, 1.0], [2.0, -1.0])
    assert st.a.tolist() == [1.0, -0.5] and st.b.tolist() == [1.0, 0.5]


def test_system_conversions_agree(plant000):
    ref = PluginLoop(plant000, unity_feedback(([0.1], [1.0]))).plant_response(W)
    forms = [
        (plant000.num, plant000.den),
        control.tf(plant000.num, plant000.den, 1 / FS_HZ),
        control.ss(control.tf(plant000.num, plant000.den, 1 / FS_HZ)),
        signal.dlti(plant000.num, plant000.den, dt=1 / FS_HZ),
    ]
    for f in forms:
        ss = as_state_space(f, name="plant")
        assert np.allclose(ss.frequency_response(W)[:, 0, 0], ref, rtol=1e-8)


BAD_LOOPS = [
    (lambda p, c: PluginLoop(([1.0, 0.5], [1.0, -0.5]), c),
     r"plant: expected a strictly proper plant \(D == 0\), got D = 1"),
    (lambda p, c: PluginLoop(p, c, inject="output"),
     r"inject: expected one of \('reference', 'plant_input'\), got 'output'"),
    (lambda p, c: PluginLoop(p, c, [Stage.loop(delay=3)], rc_feedback=[]),
     r"rc_feedback: expected at least one Stage"),
    (lambda p, c: PluginLoop(p, c, [Stage.loop(delay=3)], rc_feedback=[Stage.filter()]),
     r"rc_feedback\[0\]: expected a 'filter' stage with delay D >= 1"),
    (lambda p, c: PluginLoop(p, c, [Stage.loop(delay=3), "q"]),
     r"rc\[1\]: expected a Stage, got str"),
    (lambda p, c: PluginLoop(p, StateSpace(np.zeros((0, 0)), np.zeros((0, 3)),
                                           np.zeros((1, 0)), np.zeros((1, 3)))),
     r"controller: expected 2 inputs \[r_c, y\] and 1 output, got 3 inputs"),
    (lambda p, c: PluginLoop(p, c, fs_hz=-1.0), r"fs_hz: expected a positive sampling rate"),
    (lambda p, c: PluginLoop(control.tf([1.0], [1.0, 1.0]), c),
     r"plant: expected a discrete-time system, got continuous time"),
    (lambda p, c: PluginLoop(([1.0, 0.0, 0.0], [1.0, 0.5]), c),
     r"transfer function: expected a causal system"),
    (lambda p, c: PluginLoop(p, c).omega(100.0), r"fs_hz: this loop was built without fs_hz"),
]

BAD_STAGES = [
    (dict(kind="loop", delay=0), r"a 'loop' stage needs D >= 1 .* got D = 0"),
    (dict(kind="filter", delay=-2), r"Stage delay: expected D >= 0, got -2"),
    (dict(kind="filter", delay=1.5), r"Stage delay: expected an integer number of samples"),
    (dict(kind="fir"), r"Stage kind: expected one of \('filter', 'loop'\), got 'fir'"),
    (dict(kind="filter", a=[0.0, 1.0]), r"Stage a: expected a\[0\] != 0"),
    (dict(kind="filter", b=[]), r"Stage b: expected a non-empty 1-D coefficient array"),
    (dict(kind="filter", b=[np.inf]), r"Stage b: expected finite coefficients"),
    (dict(kind="filter", gain=np.ones((2, 2))), r"Stage gain: expected a scalar or a 1-D"),
]


@pytest.mark.parametrize(("make", "match"), BAD_LOOPS)
def test_bad_loops(plant000, pi_seed, make, match):
    with pytest.raises(ValueError, match=match):
        make(plant000, pi_seed)


@pytest.mark.parametrize(("kw", "match"), BAD_STAGES)
def test_bad_stages(kw, match):
    kind = kw.pop("kind")
    with pytest.raises(ValueError, match=match):
        Stage(kind, **kw)


def test_unknown_keywords_raise_type_error(plant000, pi_seed):
    with pytest.raises(TypeError):
        PluginLoop(plant000, pi_seed, injection="reference")
    with pytest.raises(TypeError):
        Stage("filter", [1.0], [1.0], 3)  # delay is keyword-only
