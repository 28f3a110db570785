"""The Table II sweep: sensitivity at the fundamental, small-gain values, and steady-state
``e_max`` / ``e_rms`` (seed 000 eq. 27-28), predicted harmonic by harmonic and simulated."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ...harness.metrics import tracking_errors
from ...harness.signals import triangle
from ...harness.simulate import simulate
from .schemes import FRACTIONAL_SCHEMES, LoopSetup, scheme_filter

__all__ = ["triangle_lines", "predicted_rms", "evaluate_scan", "evaluate"]


@lru_cache(maxsize=64)
def triangle_lines(range_: float, n_period: float, *, n_harmonics: int | None = None):
    """Spectral lines of the *sampled* triangle of :func:`synth.harness.signals.triangle`.

    ``r(n) = sum_k a_k sin(k w0 n)``, ``a_k = 8 A (-1)^((k-1)/2) / (pi^2 k^2)``, ``A = range/2``,
    ``w0 = 2 pi / N``, odd ``k``.  Sampled, harmonic ``k`` sits at ``k w0`` folded into
    ``[0, pi]``; for a fractional ``N`` (e.g. 31.5) the folded high harmonics fall *between*
    the harmonics of ``w0``, where an RC loop amplifies.  Lines that fold onto the same
    frequency (rational ``N``) are added as complex amplitudes.

    Returns
    -------
    omega, amplitude : ndarray
        Folded frequencies (rad/sample) and complex amplitudes ``c`` with
        ``r(n) = Re sum c e^{j omega n}`` (read-only: results are cached per arguments, as
        every scheme of a scan needs the same lines).

    Examples
    --------
    >>> w, c = triangle_lines(2.0, 8.0)      # N = 8: [0, .5, 1, .5, 0, -.5, -1, -.5]
    >>> np.round(np.abs(c[:2]), 3).tolist()  # triangle_harmonics(2, 2, period_samples=8)
    [0.854, 0.146]
    """
    if n_harmonics is None:
        n_harmonics = int(np.ceil(2000 * n_period)) + 200
    k = 2 * np.arange(n_harmonics) + 1
    a = range_ / 2.0
    c = -1j * 8 * a * np.where(((k - 1) // 2) % 2 == 0, 1.0, -1.0) / (np.pi ** 2 * k ** 2)
    th = np.mod(k * 2 * np.pi / n_period, 2 * np.pi)
    flip = th > np.pi
    th = np.where(flip, 2 * np.pi - th, th)
    c = np.where(flip, np.conj(c), c)
    key = np.round(th * 1e7).astype(np.int64)
    uk, inv = np.unique(key, return_inverse=True)
    amp = np.zeros(uk.size, complex)
    np.add.at(amp, inv, c)
    omega = np.zeros(uk.size)
    omega[inv] = th
    # cached (every scheme of a scan asks for the same lines): hand out read-only arrays
    omega.setflags(write=False)
    amp.setflags(write=False)
    return omega, amp


def predicted_rms(sensitivity, range_: float, n_period: float) -> float:
    """Steady-state rms error ``sqrt(sum |S|^2 |c|^2 / 2)`` for the sampled triangle.

    DC and Nyquist lines count ``Re(S c)^2`` (a constant / alternating sequence).
    """
    om, c = triangle_lines(range_, n_period)
    e = np.asarray(sensitivity(om)) * c
    edge = np.isclose(om, 0.0, atol=1e-12) | np.isclose(om, np.pi, atol=1e-12)
    power = np.where(edge, e.real ** 2, np.abs(e) ** 2 / 2)
    return float(np.sqrt(np.sum(power)))


def evaluate_scan(st: LoopSetup, G, scan_hz: float, ev: dict, *, simulate_time: bool = True,
                  omega_check=None, schemes=FRACTIONAL_SCHEMES) -> dict:
    """One row of Table II for every scheme."""
    spec = st.spec
    n_period = st.fs_hz / scan_hz
    w0 = 2 * np.pi / n_period
    rng = ev["range_um"]
    out = {"scan_hz": scan_hz, "N": n_period, "schemes": {}}
    r = triangle(rng, scan_hz, st.fs_hz, ev["periods"]) if simulate_time else None
    for name in schemes:
        filt = None if name == "PI" else scheme_filter(
            name, n_period, q_taps=spec.q_taps, G=G, n1_vfd=spec.filter.n1,
            lagrange_order=spec.lagrange_order)
        loop = st.plugin_loop(filt)
        s1 = abs(loop.sensitivity(np.array([w0]))[0])
        pred = 100.0 * predicted_rms(loop.sensitivity, rng, n_period) / rng
        row = {"sensitivity_db": 20 * np.log10(s1), "e_rms_pct_predicted": pred,
               "small_gain_max": None, "delay": None, "d": None}
        if filt is not None:
            row["small_gain_max"] = float(np.max(st.small_gain(filt, omega_check)))
            row["delay"], row["d"] = filt.delay, filt.d
        if simulate_time:
            res = simulate(loop, r)
            m = tracking_errors(res.e, r, period_samples=n_period,
                                n_periods=ev["steady_periods"], range_=rng)
            row["e_rms_pct"], row["e_max_pct"] = m.e_rms_pct, m.e_max_pct
        else:
            row["e_rms_pct"], row["e_max_pct"] = pred, None
        out["schemes"][name] = row
    return out


def evaluate(st: LoopSetup, G, *, omega_check, scans=None, simulate_time=None) -> dict:
    """The sweep of ``[evaluation]`` (or ``scans``): ``{"scans": [...], ...}``."""
    ev = st.spec.evaluation
    if ev is None:
        return {}
    scans = ev["scan_hz"] if scans is None else scans
    sim = ev["simulate"] if simulate_time is None else simulate_time
    rows = [evaluate_scan(st, G, float(f), ev, simulate_time=sim, omega_check=omega_check)
            for f in scans]
    return {"scans": rows, "range_um": ev["range_um"], "periods": ev["periods"],
            "steady_periods": ev["steady_periods"], "simulated": bool(sim),
            "e_rms_source": "simulation" if sim else "frequency-domain prediction"}
