"""Samples per second of :func:`synth.harness.simulate`, LTI path and hysteresis path.

Each case builds a seed's closed loop with its task's own loop builder, at that seed's
sampling rate, warms the numba kernel up (compile or cache load, untimed) and times
``simulate`` on a long periodic reference: samples / (best of N wall seconds).  The
time includes the Python-side packing of the loop and the output allocation, which a
caller of ``simulate`` pays too (negligible at 10^6 samples).
"""

from __future__ import annotations

import numpy as np

from .solver import _load
from .timing import best_of

__all__ = ["seed000_loop", "seed001_loop", "seed003_loop", "throughput"]


def seed001_loop(quick: bool = False):
    """Seed 001 MRC loop (Fig. 2) at 50 kHz, 500 Hz scan (N = 100), beta = 0.9, and the
    paper's ``q = (z^-1 + 2 + z)/4``; the task's Coleman-Hodgdon operator.

    Returns ``(loop, reference_period, hysteresis, description)``.
    """
    from synth.filters.lowpass import family_taps
    from synth.harness import ColemanHodgdon
    from synth.harness.signals import triangle_from_harmonics
    from synth.tasks.mrc_lowpass.evaluate import mrc_loop
    from synth.tasks.mrc_lowpass.setup import setup

    st = setup(_load("mrc_lowpass.toml").spec)
    sp = st.spec
    ev = sp.evaluation
    scan = 500.0
    period = int(round(sp.fs_hz / scan))
    loop = mrc_loop(st.loop, st.inverse, family_taps(0.25, 1), 1, period, "MRC", sp.beta)
    amp = ev["amplitude_um"]
    dc = abs(st.model.dcgain())
    hyst = ColemanHodgdon(alpha=ev["hyst_alpha_x"] / (amp / dc), b=ev["hyst_b"])
    ref = triangle_from_harmonics(2 * amp, scan, sp.fs_hz, 1, ev["harmonics"])
    n_states = loop.plant.A.shape[0] + loop.controller.A.shape[0]
    return loop, ref, hyst, (f"seed 001 MRC, fs = {sp.fs_hz:g} Hz, N = {period}, "
                             f"{n_states} states, q = (z^-1 + 2 + z)/4")


def seed000_loop(quick: bool = False):
    """Seed 000 FDFRC loop (Fig. 1) at 50 kHz, 1100 Hz scan (N = 45.45: floor 45 delay
    points and F(z, d = 0.45) from the closed-form WLS design), with the task's loop builder;
    the Coleman-Hodgdon operator for the 2.5 um range (12.5 % width, seed 001 Fig. 8).
    """
    from synth.filters.farrow import g_closed_form
    from synth.harness import ColemanHodgdon
    from synth.harness.signals import triangle
    from synth.tasks.vfd.schemes import scheme_filter
    from synth.tasks.vfd.setup import Setup

    spec = _load("fractional_rc.toml").spec
    st = Setup(spec)
    G = g_closed_form(spec.filter)
    scan = 1100.0
    n_period = spec.fs_hz / scan
    filt = scheme_filter("FDFRC", n_period, q_taps=spec.q_taps, G=G, n1_vfd=spec.filter.n1,
                         lagrange_order=spec.lagrange_order)
    loop = st.plugin_loop(filt)
    rng = spec.evaluation["range_um"] if spec.evaluation else 2.5
    ref = triangle(rng, scan, spec.fs_hz, 11)  # 11 periods of 45.45 samples: 500 samples
    hyst = ColemanHodgdon.default(input_amplitude=0.5 * rng / abs(spec.plant.dcgain()))
    n_states = loop.plant.A.shape[0] + loop.controller.A.shape[0]
    return loop, ref, hyst, (f"seed 000 FDFRC, fs = {spec.fs_hz:g} Hz, N = {n_period:.2f} "
                             f"(delay {filt.delay}, d = {filt.d:.2f}), {n_states} states")


def seed003_loop(quick: bool = False):
    """Seed 003 digital plug-in RC (Fig. 5a) at 100 kHz, 25 Hz modified triangle: the loop
    the task simulates for Table 5 (delay ~ 4000 samples, Thiran fractional part), from a
    closed-form design of ``problems/continuous_rc.toml`` (without the beyond-seed extras).
    """
    from synth.filters.analog import analog_chain
    from synth.harness import ColemanHodgdon
    from synth.harness.signals import modified_triangle
    from synth.lti import butterworth
    from synth.tasks.continuous_rc.delay import optimal_delta
    from synth.tasks.continuous_rc.design import design
    from synth.tasks.continuous_rc.digital import digital_loop
    from synth.tasks.continuous_rc.rcfit import r_tf
    from synth.tasks.continuous_rc.setup import setup

    def edit(raw):
        raw["rc"]["rich_R"] = False
        raw["rc"]["q_cutoff_sweep_hz"] = []
        if quick:
            raw["tuning"]["grid"] = [7, 7]
            raw["rc"]["design_points"] = 200

    spec = _load("continuous_rc.toml", edit).spec
    values = design(setup(spec), method="closed_form", solver="CLARABEL").values
    ev = spec.evaluation
    fs = ev["fs_hz"]
    f_p, lin, h = 25.0, ev["linear_range_um"], ev["h"]
    wq = float(values["omega_Q_rad_s"])
    q = butterworth(spec.q_order, wq)
    r = r_tf(float(values["k_T"]), float(values["omega_T_rad_s"]), spec.q_order, wq)
    delta = optimal_delta(f_p, spec.q_order, wq, linear_range_um=lin, h=h)
    gb = analog_chain(spec.plant, spec.filter_order, float(values["omega_c_rad_s"]))
    loop = digital_loop(gb, spec.kp, float(values["k_i"]), fs, q=q, r=r,
                        total_delay_s=1.0 / f_p - delta, thiran_order=ev["thiran_order"])
    ref = modified_triangle(lin / h, f_p, fs, h, n_periods=1)
    amp = 0.5 * (lin / h) / abs(gb.dcgain())
    hyst = ColemanHodgdon.default(input_amplitude=amp)
    n_states = loop.plant.A.shape[0] + loop.controller.A.shape[0]
    return loop, ref, hyst, (f"seed 003 digital RC, fs = {fs:g} Hz, f_p = {f_p:g} Hz "
                             f"(delay {int(fs / f_p)} samples), {n_states} states")


def throughput(builder, *, hysteresis: bool, quick: bool = False) -> dict:
    """Samples per second of ``simulate`` on ``builder``'s loop (see the module docstring)."""
    from synth.harness import simulate

    loop, period_ref, hyst, desc = builder(quick)
    n = 20_000 if quick else 2_000_000
    r = np.resize(period_ref, n)  # periodic: whole and partial periods of the reference
    h = hyst if hysteresis else None
    simulate(loop, r[:1000], hysteresis=h)  # numba compile / cache load, untimed
    t = best_of(lambda: simulate(loop, r, hysteresis=h), 2 if quick else 3)
    e = t.value.e
    return {"kind": "simulation", "loop": desc,
            "path": "hysteresis" if hysteresis else "LTI",
            "samples": n, "timing": dict(t),
            "samples_per_s": n / t["min_s"],
            "samples_per_cpu_s": n / t["min_cpu_s"] if t["min_cpu_s"] > 0 else None,
            "finite": bool(np.all(np.isfinite(e))),
            "max_abs_error": float(np.max(np.abs(e)))}
