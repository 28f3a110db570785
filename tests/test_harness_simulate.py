"""Time simulation vs frequency domain, ring-buffer delays, gain schedules (synth.harness)."""

from __future__ import annotations

import numpy as np
import pytest

from synth.harness import (
    PluginLoop,
    Stage,
    filter_chain,
    impulses,
    periodic_spectrum,
    predicted_steady_state_error,
    predicted_steady_state_rms,
    schedule,
    simulate,
    tracking_errors,
    triangle,
    triangle_from_harmonics,
    triangle_harmonics,
)

FS_HZ = 50e3
Q3 = [0.25, 0.5, 0.25]  # zero-phase low-pass q(z) = (a z^-1 + b + a z), a = 0.25 (seed 001 eq. 10)


def rc_path(n: int, *, lead: int = 7, kc: float = 1.0):
    """RC path ``L = kc z^-(N - lead) q / (1 - q z^-N)`` with a centred (zero-phase) q.

    The loop stage ``1/(1 - q_c z^-(N-1))`` with causal q_c = z^-1 q is the internal model
    ``1/(1 - q z^-N)``; the filter stage ``kc z^-(N - lead - 1) q_c`` its output with a
    phase lead of ``lead`` samples.  With the seed 000 plant and PI, lead = 7 and kc = 1
    satisfy the small-gain condition ``|q (1 - kc T0 z^lead)| < 1`` (max 0.91).
    """
    return [Stage.loop(Q3, delay=n - 1), Stage.filter(Q3, delay=n - lead - 1, gain=kc)]


@pytest.fixture
def loops000(plant000, pi_seed):
    n = 50  # 1 kHz at 50 kHz
    return n, PluginLoop(plant000, pi_seed, fs_hz=FS_HZ), PluginLoop(
        plant000, pi_seed, rc=rc_path(n), fs_hz=FS_HZ)


def test_rc_loop_is_stable(loops000):
    n, base, rc = loops000
    assert base.is_stable()
    assert rc.is_stable(include_rc=True)
    # the small-gain margin of the RC path (see rc_path) agrees with the pole check
    w = np.linspace(0.0, np.pi, 4001)
    qc = Stage.filter(Q3).frequency_response(w) * np.exp(1j * w)  # zero-phase q
    sg = np.abs(qc * (1.0 - base.baseline_complementary(w) * np.exp(7j * w)))
    assert sg.max() < 1.0


@pytest.mark.parametrize("which", ["baseline", "rc"])
def test_triangle_rms_matches_prediction(loops000, which):
    # Seed 000: 2.5 um triangle (Sec. IV), PI kp = 0.1, ki = 6000 (Table I), plant eq. (26).
    n, base, rc = loops000
    loop = base if which == "baseline" else rc
    r = triangle(2.5, 1000.0, FS_HZ, 150)
    res = simulate(loop, r)
    sim = tracking_errors(res.e, r, period_samples=n, n_periods=10)
    # (a) sampled-triangle harmonics in closed form (aliasing included): within 2 % (brief);
    #     the residual is the RC transient left after 140 periods (slowest pole 0.9982).
    h = triangle_harmonics(2.5, 12, period_samples=n)
    pred = predicted_steady_state_rms(loop.sensitivity, h.magnitudes, omega=h.omega(1000.0, FS_HZ))
    assert pred == pytest.approx(sim.e_rms, rel=0.02)
    # (b) exact DFT of one period: the same number, far tighter (transient only)
    w, c = periodic_spectrum(r[:n])
    exact = predicted_steady_state_rms(loop.sensitivity, c, omega=w)
    assert exact == pytest.approx(sim.e_rms, rel=1e-3)
    # (c) the predicted waveform gives e_max too (seed 000 eq. 27)
    e_pred = predicted_steady_state_error(loop.sensitivity, r[:n])
    assert np.max(np.abs(e_pred)) == pytest.approx(sim.e_max, rel=1e-3)
    # the RC loop is much better than PI alone, as in seed 000 Table II
    if which == "rc":
        assert sim.e_rms < 0.1 * tracking_errors(simulate(base, r).e, r, period_samples=n).e_rms


def test_continuous_harmonics_only_fit_the_baseline(loops000):
    # The continuous-time series 8A/(pi^2 k^2) ignores aliasing: adequate for PI alone
    # (S small where aliasing matters) but not for an RC loop -- the reason the sampled
    # form exists.  Baseline: within 0.2 %.
    n, base, _ = loops000
    r = triangle(2.5, 1000.0, FS_HZ, 40)
    sim = tracking_errors(simulate(base, r).e, r, period_samples=n)
    h = triangle_harmonics(2.5, 12)
    pred = predicted_steady_state_rms(base.sensitivity, h.magnitudes, omega=h.omega(1000.0, FS_HZ))
    assert pred == pytest.approx(sim.e_rms, rel=2e-3)


def test_harmonic_triangle_of_seed001(loops000):
    # Seed 001 Sec. IV-B: triangles from the first seven odd harmonics; the prediction over
    # exactly those harmonics must match the simulated steady state (transient only, 1e-3).
    n, _, rc = loops000
    r = triangle_from_harmonics(2.5, 1000.0, FS_HZ, 150, n_odd=7)
    h = triangle_harmonics(2.5, 7)
    sim = tracking_errors(simulate(rc, r).e, r, period_samples=n)
    pred = predicted_steady_state_rms(rc.sensitivity, h.magnitudes, omega=h.omega(1000.0, FS_HZ))
    assert pred == pytest.approx(sim.e_rms, rel=1e-3)


def test_plant_input_injection_with_feedback_chain_matches_prediction(plant000, pi_seed):
    # seed 001 structure: u_rc = Q (E e + z^-m u_t) at the plant input, Q a beta loop
    n, m, beta = 50, 3, 0.5
    rc = [Stage.filter(Q3, delay=n - m - 1, gain=(1 - beta) * 0.5), Stage.loop(delay=n, gain=beta)]
    loop = PluginLoop(plant000, pi_seed, rc, inject="plant_input",
                      rc_input=[Stage.filter([1.0, 0.5], [1.0, -0.3], gain=2.0)],
                      rc_feedback=[Stage.filter(delay=m)])
    assert loop.is_stable(include_rc=True)
    r = triangle(2.5, 1000.0, FS_HZ, 200)
    sim = tracking_errors(simulate(loop, r).e, r, period_samples=n)
    w, c = periodic_spectrum(r[:n])
    assert predicted_steady_state_rms(loop.sensitivity, c, omega=w) == pytest.approx(
        sim.e_rms, rel=1e-3)


def test_disturbance_inputs_are_linear(loops000):
    # invariant: e(r, d_in, d_out, noise) = e(r) + e(d_in) + e(d_out) + e(noise), and an output
    # disturbance acts on the true error exactly like a negative reference
    n, _, loop = loops000
    rng = np.random.default_rng(0)
    r, d_in, d_out, nz = (rng.standard_normal(800) for _ in range(4))
    full = simulate(loop, r, d_in=d_in, d_out=d_out, noise=nz)
    parts = [simulate(loop, r), simulate(loop, np.zeros(800), d_in=d_in),
             simulate(loop, np.zeros(800), d_out=d_out), simulate(loop, np.zeros(800), noise=nz)]
    assert np.allclose(full.e, sum(p.e for p in parts), atol=1e-9)
    assert np.allclose(parts[2].e, -simulate(loop, d_out).e, atol=1e-12)
    # the measured error differs from the true one by the noise only
    assert np.allclose(full.e_measured, full.e - nz, atol=1e-12)


# ---------------------------------------------------------------------------------------------
# ring buffers
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("delay", [0, 1, 7, 50, 501])
def test_filter_stage_delays_an_impulse_exactly(delay):
    x = impulses(delay + 20, [3])
    y = filter_chain([Stage.filter(delay=delay)], x)
    assert np.flatnonzero(y).tolist() == [3 + delay]
    assert y[3 + delay] == 1.0


@pytest.mark.parametrize(("delay", "gain"), [(1, 0.5), (7, -0.8), (45, 0.9), (100, 1.0)])
def test_loop_stage_is_the_periodic_internal_model(delay, gain):
    # 1/(1 - g z^-D): an impulse repeats every D samples, multiplied by g each time
    n = 6 * delay + 1
    y = filter_chain([Stage.loop(delay=delay, gain=gain)], impulses(n, [0]))
    idx = np.arange(0, n, delay)
    assert np.allclose(y[idx], gain ** np.arange(idx.size), rtol=0, atol=1e-15)
    assert np.count_nonzero(y) == np.count_nonzero(gain ** np.arange(idx.size))


STAGES = {
    "fir_delay": Stage.filter([0.2, 0.5, 0.3], delay=4, gain=1.5),
    "iir": Stage.filter([0.1, 0.2], [1.0, -1.2, 0.5], delay=2, gain=-0.7),
    "loop_fir": Stage.loop(Q3, delay=9, gain=0.6),
    "loop_iir": Stage.loop([0.3], [1.0, -0.4], delay=5, gain=0.8),
}


@pytest.mark.parametrize("name", sorted(STAGES))
def test_stage_frequency_response_is_fft_of_impulse_response(name):
    # invariant: the simulated impulse response, Fourier transformed, is frequency_response
    # (all four decay below 1e-15 within 2048 samples, so the truncation is negligible)
    st = STAGES[name]
    n = 2048
    h = filter_chain([st], impulses(n, [0]))
    assert np.max(np.abs(h[-64:])) < 1e-15
    w = 2 * np.pi * np.arange(n // 2 + 1) / n
    assert np.allclose(np.fft.rfft(h), st.frequency_response(w), rtol=1e-10, atol=1e-10)


def test_chain_response_is_fft_of_chain():
    chain = [STAGES["loop_iir"], STAGES["fir_delay"], STAGES["iir"]]
    n = 2048
    h = filter_chain(chain, impulses(n, [0]))
    w = 2 * np.pi * np.arange(n // 2 + 1) / n
    from synth.harness import chain_response

    assert np.allclose(np.fft.rfft(h), chain_response(chain, w), rtol=1e-10, atol=1e-10)


# ---------------------------------------------------------------------------------------------
# gain schedules
# ---------------------------------------------------------------------------------------------


def test_loop_gain_schedule_multiplies_per_pass():
    # y(k) = x(k) + g(k) y(k - D): after j passes the impulse carries prod_i g(i D)
    d, n = 10, 61
    g = np.linspace(0.2, 1.0, n)
    y = filter_chain([Stage.loop(delay=d, gain=g)], impulses(n, [0]))
    idx = np.arange(0, n, d)
    expected = np.cumprod(np.r_[1.0, g[idx[1:]]])
    assert np.allclose(y[idx], expected, rtol=1e-14)


def test_filter_gain_schedule_scales_the_output_not_the_state():
    # y(k) = g(k) (b/a x)(k): a schedule must equal the constant-gain output times g(k)
    x = np.random.default_rng(1).standard_normal(300)
    g = schedule(300, [50, 150], [0.0, 2.0])
    st = dict(b=[0.3, 0.1], a=[1.0, -0.6], delay=3)
    y_sched = filter_chain([Stage.filter(**st, gain=g)], x)
    y_one = filter_chain([Stage.filter(**st)], x)
    assert np.allclose(y_sched, g * y_one, rtol=1e-14, atol=1e-15)


def test_constant_schedule_equals_scalar_gain(loops000):
    n, _, loop = loops000
    r = triangle(2.5, 1000.0, FS_HZ, 20)
    sched = [Stage.loop(Q3, delay=n - 1, gain=np.ones(r.size)),
             Stage.filter(Q3, delay=n - 8, gain=np.full(r.size, 1.0))]
    a = simulate(loop, r)
    b = simulate(PluginLoop(loop.plant, loop.controller, sched), r)
    assert np.array_equal(a.e, b.e)


def test_beta_schedule_reaches_the_final_gain_steady_state(plant000, pi_seed):
    # Seed 001 Sec. III-C: beta = 0 for 2.5 cycles, ramped to 0.9 by cycle 4.5, then 0.9.
    # After the ramp the loop is LTI at beta = 0.9, so its steady state is the prediction
    # at the final gain (checked to 1e-3: transient left after 200 periods).
    n, m = 50, 3
    r = triangle(2.5, 1000.0, FS_HZ, 200)
    beta = schedule(r.size, [2.5 * n, 4.5 * n], [0.0, 0.9])
    rc = [Stage.filter(Q3, delay=n - m - 1, gain=(1 - beta) * 0.5),
          Stage.loop(delay=n, gain=beta)]
    loop = PluginLoop(plant000, pi_seed, rc, inject="plant_input",
                      rc_feedback=[Stage.filter(delay=m)], rc_input=[Stage.filter(gain=2.0)])
    assert loop.rc[1].final_gain == pytest.approx(0.9)
    sim = tracking_errors(simulate(loop, r).e, r, period_samples=n)
    w, c = periodic_spectrum(r[:n])
    assert predicted_steady_state_rms(loop.sensitivity, c, omega=w) == pytest.approx(
        sim.e_rms, rel=1e-3)


# ---------------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------------


def _loop(plant000, pi_seed, **kw):
    return PluginLoop(plant000, pi_seed, **kw)


BAD_SIM = [
    (lambda lp: simulate(lp, np.zeros((3, 3))), r"r: expected a non-empty 1-D"),
    (lambda lp: simulate(lp, np.zeros(10), d_in=np.zeros(9)), r"d_in: .*length len\(r\) = 10"),
    (lambda lp: simulate(lp, np.zeros(10), d_out=np.zeros(11)), r"d_out: .*len\(r\) = 10"),
    (lambda lp: simulate(lp, np.zeros(10), noise=np.ones((10, 1))), r"noise: .*got shape"),
    (lambda lp: simulate(lp, np.r_[0.0, np.nan]), r"r: expected finite"),
    (lambda lp: simulate(lp, np.zeros(5), hysteresis="yes"), r"hysteresis: expected a "),
    (lambda lp: simulate(PluginLoop(lp.plant, lp.controller, [Stage.loop(delay=3,
                                    gain=np.ones(7))]), np.zeros(8)),
     r"rc stage gain schedule: expected length len\(r\) = 8, got 7"),
    (lambda lp: simulate("loop", np.zeros(3)), r"loop: expected a PluginLoop"),
]


@pytest.mark.parametrize(("call", "match"), BAD_SIM)
def test_simulate_bad_input(plant000, pi_seed, call, match):
    with pytest.raises(ValueError, match=match):
        call(_loop(plant000, pi_seed))


def test_simulate_rejects_unknown_keywords(plant000, pi_seed):
    with pytest.raises(TypeError):
        simulate(_loop(plant000, pi_seed), np.zeros(4), disturbance=np.zeros(4))
