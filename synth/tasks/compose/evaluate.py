"""Simulation and frequency-domain prediction of each composition (seed 000 eq. 27-28).

The reference is seed 000's triangle of ``range_um`` peak to peak, sampled
(``reference = "sampled"``, :func:`synth.harness.triangle`) or built from its odd harmonics
below Nyquist (``"harmonics"``; the first ``harmonics`` of them when given -- seed 001 Sec.
IV-B uses seven).  The steady-state error of the simulation over the last
``steady_periods`` is reported beside its prediction

.. math::  e_{rms}^2 = \\sum_k |S(e^{j\\omega_k})|^2 |R_k|^2 / 2 ,

where for the sampled triangle the continuous harmonics ``k f_d`` above ``fs/2`` fold to
``omega_k = |((2 pi k f_d/fs + pi) mod 2 pi) - pi|``.  When ``fs/f_d`` is not an integer those
aliases fall *between* the harmonics of the RC period, where ``1 - h`` is about 2, so no
internal model of that period rejects them: the split ``in_band`` / ``aliased`` of the
prediction shows how much of the error they carry.
"""

from __future__ import annotations

import numpy as np

from ...harness import PluginLoop, simulate, tracking_errors, triangle, triangle_from_harmonics

__all__ = ["evaluate_composition", "harmonic_breakdown", "reference"]

_N_CONT = 4001  # continuous odd harmonics summed in the prediction (1/k^2 tail < 1e-4 %)


def reference(ev: dict, scan_hz: float, fs_hz: float, periods: int) -> np.ndarray:
    """The evaluation reference over ``periods`` periods."""
    if ev["reference"] == "sampled":
        return triangle(ev["range_um"], scan_hz, fs_hz, periods)
    return triangle_from_harmonics(ev["range_um"], scan_hz, fs_hz, periods,
                                   _n_odd(ev, scan_hz, fs_hz))


def _n_odd(ev, scan_hz, fs_hz) -> int:
    """Odd harmonics of the ``"harmonics"`` reference: ``ev["harmonics"]`` or all below fs/2."""
    below = max(int((fs_hz / 2 / scan_hz + 1) // 2), 1)
    return min(ev.get("harmonics") or below, below)


def harmonic_breakdown(loop: PluginLoop, ev: dict, scan_hz: float, fs_hz: float) -> dict:
    """Predicted steady-state ``e_rms`` (%) split into in-band harmonics and aliases.

    The sine series ``r = sum_k a_k sin(k w0 n)`` of the triangle is folded to ``[0, pi]``
    (``sin`` of a frequency above ``pi`` is ``-sin`` of its mirror); components that
    land in the same DFT bin of the steady-state window (``steady_periods`` periods) add
    coherently over it and are summed before ``S`` (at the lowest-order one) weights them.

    Returns ``{"e_rms_pct", "in_band_pct", "aliased_pct", "aliased_pi_pct", "top": [...]}``
    (``aliased_pi_pct``: the aliases through the PI loop alone, ``|S_0|``); ``top`` lists
    the harmonics carrying the most error (order, folded frequency, ``|S|``, share in %);
    ``in_band_pct`` / ``aliased_pct`` split the error by whether the first continuous
    harmonic on a folded frequency lies below Nyquist.
    """
    a = ev["range_um"] / 2.0
    if ev["reference"] == "sampled":
        k = 2 * np.arange(_N_CONT) + 1
    else:
        k = 2 * np.arange(_n_odd(ev, scan_hz, fs_hz)) + 1
    amp = 8.0 * a / (np.pi**2 * k**2) * np.where(((k - 1) // 2) % 2 == 0, 1.0, -1.0)
    w = np.mod(2 * np.pi * k * scan_hz / fs_hz, 2 * np.pi)
    mirrored = w > np.pi
    wf = np.where(mirrored, 2 * np.pi - w, w)
    coef = np.where(mirrored, -amp, amp)
    # components in the same DFT bin of the steady-state window add coherently over it
    m_win = int(round(ev["steady_periods"] * fs_hz / scan_hz))
    key = np.round(wf * m_win / (2 * np.pi)).astype(np.int64)
    _, inv = np.unique(key, return_inverse=True)
    first = np.full(inv.max() + 1, k.size)
    np.minimum.at(first, inv, np.arange(k.size))
    uniq = wf[first]
    c = np.zeros(uniq.size)
    np.add.at(c, inv, coef)
    s = np.abs(loop.sensitivity(uniq))
    p = s**2 * c**2 * np.where((uniq < 1e-12) | (uniq > np.pi - 1e-12), 1.0, 0.5)
    alias = 2 * np.pi * k[first] * scan_hz / fs_hz > np.pi
    rng = 2.0 * a
    total = p.sum()
    order = np.argsort(p)[::-1][:6]
    top = [{"k": int(k[first[i]]), "folded_hz": float(uniq[i] * fs_hz / (2 * np.pi)),
            "aliased": bool(alias[i]), "abs_S": float(s[i]),
            "share_pct": float(100 * p[i] / total) if total > 0 else 0.0} for i in order]
    s0 = np.abs(loop.baseline_sensitivity(uniq[alias]))
    p0 = s0**2 * c[alias] ** 2 * 0.5
    return {"e_rms_pct": float(np.sqrt(total) / rng * 100),
            "in_band_pct": float(np.sqrt(p[~alias].sum()) / rng * 100),
            "aliased_pct": float(np.sqrt(p[alias].sum()) / rng * 100),
            "aliased_pi_pct": float(np.sqrt(p0.sum()) / rng * 100), "top": top}


def evaluate_composition(comp, ev: dict, fs_hz: float) -> tuple[dict, np.ndarray]:
    """Simulated steady-state errors and the prediction for one composition."""
    scan = comp.scan_hz
    n_period = fs_hz / scan
    r = reference(ev, scan, fs_hz, ev["periods"])
    loop = comp.build(r.size)
    res = simulate(loop, r)
    m = tracking_errors(res.e, r, period_samples=n_period, n_periods=ev["steady_periods"],
                        range_=ev["range_um"])
    pred = harmonic_breakdown(comp.loop, ev, scan, fs_hz)
    w1 = np.array([2 * np.pi * scan / fs_hz])
    out = {"e_rms_pct": m.e_rms_pct, "e_max_pct": m.e_max_pct,
           "sensitivity_db": float(20 * np.log10(np.abs(comp.loop.sensitivity(w1))[0])),
           "predicted": pred}
    return out, res.e
