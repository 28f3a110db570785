"""Closed-loop simulation of PI, CRC and MRC (C.-X. Li et al. (2015) [1]_ Sec. IV) on the
shared harness.

Mapping of [1]_ Fig. 2 onto :class:`synth.harness.PluginLoop` (plant-input injection)::

    u_t = C e + u_rc,   u_rc = Q (P_ZPET e + z^-m u_t)
    E = [filter P_ZPET]                       (eq. 5, causal FIR of 2 n_u + 1 taps)
    M = [filter z^-m]                         (eq. 6)
    L = Q = [filter z^-(N-m-n_q) q_c, gain 1 - beta(k)] + [loop z^-N, gain beta(k)]

with ``q_c = z^-n_q q`` causal (eq. 11).  The loop stage computes
``v(k) = x(k) + beta(k) v(k - N)`` after the filter has scaled its input by
``1 - beta(k)``, i.e. ``v(k) = beta(k) v(k-N) + (1 - beta(k)) (z^-(N-m-n_q) q_c x)(k)``: eq. (7)
for constant beta, a convex combination of the past period and the new
correction under the schedule of Sec. III-C.  This reproduces eq. (8) and (13)
exactly (:meth:`PluginLoop.sensitivity`).  CRC is the same loop with ``beta = 0``
(``1 - z^-m Q = 1 - z^-N q``); PI has no RC path.  The hysteresis operator sits
between the plant input and the linear plant (Fig. 1), the ambient noise and the
output impulse are output disturbances, the input impulse a plant-input disturbance.  References and
noise come from :mod:`synth.harness.signals` (seven-harmonic triangles, ideal-band noise).

References
----------
.. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE Transactions on Automation Science and
   Engineering, 2015.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from ...harness import ColemanHodgdon, PluginLoop, Stage, simulate
from ...harness.gain_schedule import beta_schedule
from ...harness.metrics import tracking_errors
from ...harness.signals import band_limited_noise, triangle_from_harmonics

__all__ = ["mrc_loop", "merged_modes_at_zero", "evaluate", "MRC_SCHEMES"]

MRC_SCHEMES = ("PI", "CRC", "MRC")


def mrc_loop(baseline: PluginLoop, inverse, q_taps, n_q: int, period: int, scheme: str,
             beta=0.0, *, merged: bool = False) -> PluginLoop:
    """The PI, CRC or MRC loop of Fig. 2 built from the PI baseline loop (module docstring).

    Parameters
    ----------
    baseline : synth.harness.PluginLoop
        The PI loop without RC (``Setup.loop``, :func:`synth.tasks.contract.baseline_loop`).
    inverse : synth.filters.zpetc.ZPETC
        ``P_ZPET`` of eq. (5).
    q_taps : array_like
        Causal taps of ``z^-n_q q``.
    n_q : int
    period : int
        ``N`` samples per reference period.
    scheme : {"PI", "CRC", "MRC"}
    beta : float or array_like
        MRC's beta (constant or per-sample schedule); ignored for PI and CRC.
    merged : bool, default False
        MRC with a constant ``beta``: its two RC stages as one rational filter
        ``(1 - beta) z^-(N-m-n_q) q_c / (1 - beta z^-N)``, the same transfer function with
        :func:`merged_modes_at_zero` fewer states (the series realisation's modes cancelled at
        ``z = 0``): for the poles (the simulations need the stages, to schedule ``beta``).

    Returns
    -------
    synth.harness.PluginLoop
        ``baseline`` itself for PI, else ``baseline.with_rc(...)`` at plant-input injection.

    Examples
    --------
    >>> from synth.harness import PluginLoop, pi_state_space
    >>> from synth.lti import DiscreteTF
    >>> from synth.filters.zpetc import zpetc
    >>> plant = DiscreteTF([0.5], [1.0, -0.5], 50e3)
    >>> base = PluginLoop(plant, pi_state_space(0.1, 6000.0, 50e3), fs_hz=50e3)
    >>> loop = mrc_loop(base, zpetc(plant, normalisation="dc"), [0.25, 0.5, 0.25], 1, 100,
    ...                 "MRC", 0.9)
    >>> loop.inject, [s.kind for s in loop.rc], loop.is_stable(include_rc=True)
    ('plant_input', ['filter', 'loop'], True)
    """
    if baseline.has_rc:
        raise ValueError("baseline: expected the loop without RC (Setup.loop)")
    if scheme == "PI":
        return baseline
    m = inverse.m
    d_q = period - m - n_q
    if d_q < 0:
        raise ValueError(f"period: N = {period} is shorter than m + n_q = {m + n_q}")
    e_chain = [Stage.filter(inverse.b, inverse.a)]
    m_chain = [Stage.filter(delay=m)]
    if scheme == "CRC":
        rc = [Stage.filter(q_taps, delay=d_q)]
    elif scheme == "MRC" and merged:
        b = float(beta)
        rc = [Stage.filter(np.r_[np.zeros(d_q), np.asarray(q_taps, dtype=float)],
                           np.r_[1.0, np.zeros(period - 1), -b], gain=1.0 - b)]
    elif scheme == "MRC":
        b = np.asarray(beta, dtype=float)
        rc = [Stage.filter(q_taps, delay=d_q, gain=1.0 - b),
              Stage.loop(delay=period, gain=b)]
    else:
        raise ValueError(f"scheme: expected one of {MRC_SCHEMES}, got {scheme!r}")
    return baseline.with_rc(rc, inject="plant_input", rc_input=e_chain, rc_feedback=m_chain)


def merged_modes_at_zero(n_taps: int, n_q: int, m: int, period: int) -> int:
    """States of MRC's RC path that ``mrc_loop(..., merged=True)`` leaves out: the series of
    ``z^-(N-m-n_q) q_c`` (``N - m - n_q + n_taps - 1`` states, all poles at 0) and
    ``1/(1 - beta z^-N)`` (``N``, zeros at 0 of multiplicity ``N``) against the single
    filter's ``max`` of the two; the modes left out are closed-loop poles at exactly 0.

    Parameters
    ----------
    n_taps : int
        Length of ``q_c``.
    n_q : int
        Its half length.
    m : int
        Phase lead of ``P_ZPET``.
    period : int
        ``N``, samples per period.

    Examples
    --------
    >>> merged_modes_at_zero(n_taps=3, n_q=1, m=3, period=100)  # 96 + 2 + 100 - 100
    98
    """
    fir = period - m - n_q + n_taps - 1
    return fir + period - max(fir, period)


def _metrics(e, r, period, steady):
    """Table I's ``e_max`` / ``e_rms`` (nm) over the last ``steady`` periods."""
    m = tracking_errors(e, r, period_samples=period, n_periods=steady)
    return {"e_max_nm": m.e_max * 1e3, "e_rms_nm": m.e_rms * 1e3}


def _recovery(e, period, at, after, factor):
    per = np.abs(e[: (at + after) * period]).reshape(-1, period).max(axis=1)
    ss = float(per[at - 5:at].max())
    post = per[at:]
    bad = np.flatnonzero(post > factor * ss)
    return (int(bad.max()) + 1 if bad.size else 0), ss, per


def evaluate(st, values: dict) -> tuple[dict, dict]:
    """Tracking (Table I), the 50 Hz error spectrum (Fig. 11) and impulse recovery (Fig. 12).

    Returns ``(evaluation, artifacts)``; ``evaluation`` is JSON-able:

    * ``tracking[scan][scheme] = {e_max_nm, e_rms_nm}`` over the last ``steady_periods``;
    * ``nonperiodic_error_rms_nm``: steady error in the noise band off the harmonics at the
      first scan frequency (the quantity Fig. 11 compares);
    * ``recovery_periods[scheme][input|output]``: periods, counted from the one holding the
      impulse, until the per-period ``e_max`` stays within ``recovery_factor`` times its level
      over the five periods before the impulse (0: never left);
    * ``recovery_peak_nm``: the largest per-period ``e_max`` after the impulse period (the
      "several large error peaks" of CRC in Fig. 12).

    Parameters
    ----------
    st : Setup
    values : dict
        The design's values (``q_taps``, ``n_q``, ``fir``; ``a`` None: nothing simulated).
    """
    sp = st.spec
    ev = sp.evaluation
    if ev is None or values.get("a") is None:
        return {}, {}
    dc = abs(st.model.dcgain())
    hyst = ColemanHodgdon(alpha=ev["hyst_alpha_x"] / (ev["amplitude_um"] / dc), b=ev["hyst_b"])
    amp = ev["amplitude_um"]
    arts = {"traces": {}, "spectra": {}}
    tracking, tracking_fir, open_loop = {}, {}, {}
    for s_i, scan in enumerate(ev["scan_hz"]):
        tracking[f"{scan:g}"], fir_row = _tracking(st, values, hyst, scan, s_i, arts)
        if fir_row is not None:
            tracking_fir[f"{scan:g}"] = fir_row
        open_loop[f"{scan:g}"] = _open_loop_width(st.model, hyst, scan, amp / dc, sp.fs_hz)
    evaluation = {"tracking": tracking,
                  "tracking_fir": tracking_fir,
                  "hysteresis": {"operator_width_ratio": hyst.width_ratio(amp / dc),
                                 "open_loop_width_ratio": open_loop},
                  "nonperiodic_error_rms_nm": _nonperiodic(arts, ev)}
    evaluation.update(_impulses(st, values, hyst, arts))
    return evaluation, arts


def _tracking(st, values: dict, hyst, scan: float, s_i: int, arts: dict):
    """``(tracking row, FIR row or None)`` at one scan frequency (Table I); traces and steady
    spectra into ``arts``."""
    sp = st.spec
    ev, fs = sp.evaluation, sp.fs_hz
    q_taps = np.asarray(values["q_taps"], dtype=float)
    n_q = values["n_q"]
    amp = ev["amplitude_um"]
    period = int(round(fs / scan))
    n = period * ev["periods"]
    r = triangle_from_harmonics(2 * amp, scan, fs, ev["periods"], ev["harmonics"])
    noise = band_limited_noise(n, fs, cutoff_hz=ev["noise_band_hz"],
                               rms=ev["noise_rms_nm"] * 1e-3, rng=ev["seed"] + s_i)
    out = {}
    for scheme in MRC_SCHEMES:
        beta = beta_schedule(n, period, sp.beta, sp.schedule_cycles)
        loop = mrc_loop(st.loop, st.inverse, q_taps, n_q, period, scheme, beta)
        res = simulate(loop, r, d_out=noise, hysteresis=hyst)
        out[scheme] = _metrics(res.e, r, period, ev["steady_periods"])
        arts["traces"][(scan, scheme)] = res.e
        if scheme != "PI":
            tail = res.e[-ev["steady_periods"] * period:]
            spec_ = np.abs(np.fft.rfft(tail)) * 2.0 / tail.size
            arts["spectra"][(scan, scheme)] = (np.fft.rfftfreq(tail.size, 1.0 / fs), spec_)
    fir = values.get("fir") or {}
    if fir.get("taps") is None:
        return out, None
    beta = beta_schedule(n, period, sp.beta, sp.schedule_cycles)
    loop = mrc_loop(st.loop, st.inverse, fir["taps"], fir["half_length"], period, "MRC", beta)
    res = simulate(loop, r, d_out=noise, hysteresis=hyst)
    return out, {"MRC": _metrics(res.e, r, period, ev["steady_periods"])}


def _impulses(st, values: dict, hyst, arts: dict) -> dict:
    """Recovery from an input and an output impulse (Fig. 12): the ``recovery_*`` and
    ``impulse`` entries of the evaluation; traces into ``arts``."""
    sp = st.spec
    ev, fs = sp.evaluation, sp.fs_hz
    q_taps = np.asarray(values["q_taps"], dtype=float)
    n_q = values["n_q"]
    scan = ev["impulse_scan_hz"]
    period = int(round(fs / scan))
    at, after = ev["impulse_at_period"], ev["impulse_periods_after"]
    n = period * (at + after)
    r = triangle_from_harmonics(2 * ev["amplitude_um"], scan, fs, at + after, ev["harmonics"])
    noise = band_limited_noise(n, fs, cutoff_hz=ev["noise_band_hz"],
                               rms=ev["noise_rms_nm"] * 1e-3, rng=ev["seed"] + 100)
    k0 = at * period + period // 4
    w = ev["impulse_samples"]
    pulse = np.zeros(n)
    pulse[k0:k0 + w] = 1.0
    out = {"recovery_periods": {}, "recovery_steady_state_nm": {}, "recovery_peak_nm": {}}
    for scheme in MRC_SCHEMES:
        beta = beta_schedule(n, period, sp.beta, sp.schedule_cycles)
        loop = mrc_loop(st.loop, st.inverse, q_taps, n_q, period, scheme, beta)
        rec, ssv, peak = {}, {}, {}
        for kind in ("input", "output"):
            if kind == "input":
                res = simulate(loop, r, d_in=ev["impulse_input"] * pulse, d_out=noise,
                               hysteresis=hyst)
            else:
                res = simulate(loop, r, d_out=noise + ev["impulse_output_um"] * pulse,
                               hysteresis=hyst)
            k, ss, per = _recovery(res.e, period, at, after, ev["recovery_factor"])
            rec[kind] = k
            ssv[kind] = ss * 1e3
            peak[kind] = float(per[at + 1:].max() * 1e3)
            arts["traces"][("impulse", kind, scheme)] = res.e
        out["recovery_periods"][scheme] = rec
        out["recovery_steady_state_nm"][scheme] = ssv
        out["recovery_peak_nm"][scheme] = peak
    out["impulse"] = {"scan_hz": scan, "at_sample": int(k0), "period": period}
    return out


def _nonperiodic(arts, ev) -> dict:
    """RMS (nm) of the steady error spectrum in the noise band, off the harmonics (Fig. 11)."""
    out = {}
    for (scan, scheme), (f, mag) in arts["spectra"].items():
        if scan != ev["scan_hz"][0]:
            continue
        band = (f > 0) & (f <= ev["noise_band_hz"])
        harm = np.abs(f / scan - np.round(f / scan)) < 1e-9
        sel = band & ~harm
        out[scheme] = float(np.sqrt(np.sum((mag[sel] ** 2) / 2.0)) * 1e3)
    return {f"{ev['scan_hz'][0]:g}": out}


def _open_loop_width(model, hyst, scan_hz, input_amplitude, fs_hz) -> float:
    """Open-loop loop width ``h/H`` of ``y`` against the input ``v`` (C.-X. Li et al. (2015)
    [1]_ Fig. 8).

    The input is the seven-harmonic triangle of half-range ``input_amplitude``; ``h`` is the
    largest vertical distance between the rising and falling branches at equal ``v`` and
    ``H`` the output range, over the fifth period.  It includes the phase lag of eq. (22),
    not only the hysteresis operator.

    References
    ----------
    .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a
       nanopositioning stage using modified repetitive control", IEEE Transactions on
       Automation Science and Engineering, 2015.
    """
    period = int(round(fs_hz / scan_hz))
    v = triangle_from_harmonics(2 * input_amplitude, scan_hz, fs_hz, 5)
    b, a, d = model.filter_coefficients()
    y = signal.lfilter(np.concatenate([np.zeros(d), b]), a, hyst.apply(v))
    vv, yy = v[-period:], y[-period:]
    k0 = int(np.argmin(vv))
    vv, yy = np.roll(vv, -k0), np.roll(yy, -k0)
    k1 = int(np.argmax(vv))
    up_v, up_y = vv[:k1 + 1], yy[:k1 + 1]
    dn_v, dn_y = vv[k1:][::-1], yy[k1:][::-1]
    grid = np.linspace(vv.min(), vv.max(), 401)[4:-4]
    iu, idn = np.argsort(up_v), np.argsort(dn_v)
    h = np.max(np.abs(np.interp(grid, up_v[iu], up_y[iu]) - np.interp(grid, dn_v[idn], dn_y[idn])))
    return float(h / (yy.max() - yy.min()))
