"""Simulation and the exact periodic steady state of each composition (Li et al. [1]_ eq. 27-28).

The reference is Li et al. [1]_'s triangle of ``range_um`` peak to peak, sampled
(``reference = "sampled"``, :func:`synth.harness.triangle`) or built from its odd harmonics
below Nyquist (``"harmonics"``; the first ``harmonics`` of them when given -- C.-X. Li et
al. (2015) [2]_ Sec. IV-B uses seven).  The steady-state error of the simulation over the last
``steady_periods`` (:func:`synth.harness.tracking_errors`) is reported beside its
prediction, the exact periodic steady state of the loop
(:func:`synth.harness.steady_state.periodic_steady_state`: the reference over its whole sample
period ``p`` samples = ``q`` scan periods, ``fs/f_d = p/q``, its DFT weighted by ``S`` on
the bins ``2 pi k/p``; every alias included).

For the sampled triangle the continuous harmonic ``j f_d`` lands on bin ``k = +-j q mod p``.
A bin whose lowest such harmonic lies below Nyquist (``2 j q < p``) is *in band*; the
others hold only *aliases*.  When ``fs/f_d`` is not an integer the aliases fall *between*
the harmonics of the RC period, where ``1 - h`` is about 2, so no internal model of that
period rejects them: the split ``in_band`` / ``aliased`` of the prediction shows how much
of the error they carry.
A rate with no sample period of at most
:data:`~synth.harness.steady_state.MAX_PERIOD_SAMPLES` samples gets the almost periodic
steady state (:func:`series_steady_state`).

:func:`evaluate` is the task's evaluation hook (:meth:`synth.tasks.contract.Task.evaluate`):
:func:`evaluate_composition` of every complete scheme at every scan frequency, beside the
PI loop's prediction.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
.. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE Transactions on Automation Science and
   Engineering, 2015.
"""

from __future__ import annotations

import numpy as np

from ...harness import simulate, small_gain, tracking_errors, triangle, triangle_from_harmonics
from ...harness.almost_periodic import folded_omega, triangle_series_rms
from ...harness.signals import triangle_harmonics
from ...harness.steady_state import periodic_steady_state, sample_period
from .loops import compositions

__all__ = ["evaluate", "evaluate_composition", "predicted_steady_state", "reference"]


def reference(ev: dict, scan_hz: float, fs_hz: float, periods: int) -> np.ndarray:
    """The evaluation reference over ``periods`` periods.

    Parameters
    ----------
    ev : dict
        The ``[evaluation]`` table.
    scan_hz : float
        Scan frequency (Hz).
    fs_hz : float
        Sampling rate (Hz).
    periods : int
        Scan periods.
    """
    if ev["reference"] == "sampled":
        return triangle(ev["range_um"], scan_hz, fs_hz, periods)
    return triangle_from_harmonics(ev["range_um"], scan_hz, fs_hz, periods,
                                   _n_odd(ev, scan_hz, fs_hz))


def _n_odd(ev, scan_hz, fs_hz) -> int:
    """Odd harmonics of the ``"harmonics"`` reference: ``ev["harmonics"]`` or all below fs/2."""
    below = max(int((fs_hz / 2 / scan_hz + 1) // 2), 1)
    return min(ev.get("harmonics") or below, below)


def predicted_steady_state(loop, ev: dict, scan_hz: float, fs_hz: float, *,
                           window: slice | None = None) -> dict:
    """Exact steady-state error (% of ``range_um``) split into in-band bins and aliases.

    ``e_rms_pct`` is the rms over the whole sample period.  When ``fs/f_d`` is not an
    integer the aliases beat against the harmonics over it (at 1587.3 Hz, ``p = 500000``
    samples: 10 s), so a window of ``steady_periods`` scan periods sees a part of that
    beat: with ``window`` (a slice of a record whose sample 0 is a period boundary, as the
    simulation's) the exact steady-state error on those very samples is given too
    (``window_e_rms_pct``, ``window_e_max_pct``) -- what a simulation converges to.

    Parameters
    ----------
    loop : synth.harness.PluginLoop
    ev : dict
        The ``[evaluation]`` table.
    scan_hz : float
        Scan frequency (Hz).
    fs_hz : float
        Sampling rate (Hz).
    window : slice, optional
        Samples of a simulated record (its sample 0 a period boundary).

    Returns
    -------
    dict
        ``e_rms_pct``, ``e_max_pct`` (:func:`~synth.harness.steady_state.periodic_steady_state`),
        ``in_band_pct`` / ``aliased_pct`` (the rms of the bins of each kind, see the module
        docstring; their squares add up to ``e_rms_pct**2``), ``aliased_pi_pct`` (the
        aliased bins through the PI loop alone, ``|S_0|``), ``samples`` / ``periods``
        (``p``, ``q``) and ``top``: the six bins carrying the most error (``k`` the lowest
        harmonic order on the bin, its frequency ``folded_hz``, ``aliased``, ``abs_S``,
        ``share_pct`` of ``e_rms**2``).
    """
    try:
        p, q = sample_period(fs_hz, scan_hz)
    except ValueError:  # no short sample period: the almost periodic steady state
        return series_steady_state(loop, ev, scan_hz, fs_hz)
    r = reference(ev, scan_hz, fs_hz, q)
    omega = 2 * np.pi * np.arange(p // 2 + 1) / p
    s = loop.sensitivity(omega)
    ss = periodic_steady_state(s, r, fs_hz=fs_hz, scan_hz=scan_hz, range_=ev["range_um"])
    rk = np.fft.rfft(r) / p
    wk = np.full(omega.size, 2.0)
    wk[0] = 1.0
    if p % 2 == 0:
        wk[-1] = 1.0
    power = wk * np.abs(rk * s) ** 2
    a = (np.arange(omega.size) * pow(q, -1, p)) % p if p > 1 else np.zeros(omega.size, int)
    order = np.minimum(a, p - a)                      # lowest harmonic j with j q = +-k mod p
    alias = 2 * order * q > p
    rng = ev["range_um"]
    total = power.sum()
    top = np.argsort(power)[::-1][:6]
    s0 = loop.baseline_sensitivity(omega[alias])
    p0 = wk[alias] * np.abs(rk[alias] * s0) ** 2
    out = {"e_rms_pct": ss.e_rms_pct, "e_max_pct": ss.e_max_pct,
           "in_band_pct": float(np.sqrt(power[~alias].sum()) / rng * 100),
           "aliased_pct": float(np.sqrt(power[alias].sum()) / rng * 100),
           "aliased_pi_pct": float(np.sqrt(p0.sum()) / rng * 100),
           "samples": p, "periods": q,
           "top": [{"k": int(order[i]), "folded_hz": float(omega[i] * fs_hz / (2 * np.pi)),
                    "aliased": bool(alias[i]), "abs_S": float(np.abs(s[i])),
                    "share_pct": float(100 * power[i] / total) if total > 0 else 0.0}
                   for i in top]}
    if window is not None:
        ew = ss.e[np.arange(window.start, window.stop) % p]
        out["window_e_rms_pct"] = float(np.sqrt(np.mean(ew ** 2)) / rng * 100)
        out["window_e_max_pct"] = float(np.max(np.abs(ew)) / rng * 100)
    return out


def series_steady_state(loop, ev: dict, scan_hz: float, fs_hz: float) -> dict:
    """:func:`predicted_steady_state` at a rate with no short sample period: the reference's
    odd harmonics through ``S`` at their folded frequencies, their powers added.

    The sampled triangle's series is summed until its tail bound is within 1e-4
    (:func:`synth.harness.almost_periodic.triangle_series_rms`); the ``"harmonics"``
    reference has only its harmonics below Nyquist, so its series is exact.  A harmonic above
    fs/2 is *aliased* (the split of the module docstring).  ``e_max_pct``, ``samples``,
    ``periods`` and the window's values are None (an almost periodic error has no period to
    take them over); ``steady_state`` records the series (``harmonics``, ``tail_bound_pct``).

    Parameters
    ----------
    loop : synth.harness.PluginLoop
    ev : dict
        The ``[evaluation]`` table.
    scan_hz, fs_hz : float
        Scan frequency and sampling rate (Hz).
    """
    rng = ev["range_um"]
    if ev["reference"] == "sampled":
        res = triangle_series_rms(loop.sensitivity, rng, scan_hz=scan_hz, fs_hz=fs_hz)
        h, bound = triangle_harmonics(rng, res.harmonics), float(res.tail_bound_pct[0])
    else:
        h, bound = triangle_harmonics(rng, _n_odd(ev, scan_hz, fs_hz)), 0.0
    w = folded_omega(h.orders, scan_hz, fs_hz)
    s = loop.sensitivity(w)
    power = h.magnitudes ** 2 / 2 * np.abs(s) ** 2
    alias = 2 * h.orders * scan_hz > fs_hz
    p0 = h.magnitudes[alias] ** 2 / 2 * np.abs(loop.baseline_sensitivity(w[alias])) ** 2
    total = power.sum()
    top = np.argsort(power)[::-1][:6]
    return {"e_rms_pct": float(np.sqrt(total) / rng * 100), "e_max_pct": None,
            "in_band_pct": float(np.sqrt(power[~alias].sum()) / rng * 100),
            "aliased_pct": float(np.sqrt(power[alias].sum()) / rng * 100),
            "aliased_pi_pct": float(np.sqrt(p0.sum()) / rng * 100),
            "samples": None, "periods": None,
            "top": [{"k": int(h.orders[i]), "folded_hz": float(w[i] * fs_hz / (2 * np.pi)),
                     "aliased": bool(alias[i]), "abs_S": float(np.abs(s[i])),
                     "share_pct": float(100 * power[i] / total) if total > 0 else 0.0}
                    for i in top],
            "window_e_rms_pct": None, "window_e_max_pct": None,
            "steady_state": {"kind": "almost periodic", "harmonics": int(h.orders.size),
                             "tail_bound_pct": bound}}


def evaluate_composition(comp, ev: dict, fs_hz: float) -> tuple[dict, np.ndarray]:
    """Simulated steady-state errors and the exact prediction for one composition.

    Parameters
    ----------
    comp : Composition
    ev : dict
        The ``[evaluation]`` table.
    fs_hz : float
        Sampling rate (Hz).
    """
    scan = comp.scan_hz
    r = reference(ev, scan, fs_hz, ev["periods"])
    res = simulate(comp.build(r.size), r)
    m = tracking_errors(res.e, r, period_samples=fs_hz / scan, n_periods=ev["steady_periods"],
                        range_=ev["range_um"])
    w1 = np.array([2 * np.pi * scan / fs_hz])
    out = {"e_rms_pct": m.e_rms_pct, "e_max_pct": m.e_max_pct,
           "sensitivity_db": float(20 * np.log10(np.abs(comp.loop.sensitivity(w1))[0])),
           "predicted": predicted_steady_state(comp.loop, ev, scan, fs_hz, window=m.window)}
    return out, res.e


def evaluate(st, values: dict) -> tuple[dict, dict]:
    """Simulate every scheme at every scan; the exact steady state beside it.

    ``st`` is the task's :class:`~.setup.Setup`, ``values`` the designed values.

    Parameters
    ----------
    st : Setup
    values : dict
        The designed values.

    Returns
    -------
    evaluation : dict
        ``scans``: per scan ``{scan_hz, N, PI: {predicted_e_rms_pct}, schemes: {name:
        {e_rms_pct, e_max_pct, sensitivity_db, small_gain_max, predicted}}}``, plus
        ``reference`` and ``range_um`` (empty without an ``[evaluation]`` table).
    artifacts : dict
        ``compositions`` and the error ``traces`` per ``(scheme, scan)``.
    """
    ev = st.spec.evaluation
    comps = compositions(st, values)
    if not ev:
        return {}, {"compositions": comps}
    fs = st.fs_hz
    omega = np.linspace(0.0, np.pi, 4097)
    scans, traces = [], {}
    for scan in st.spec.scan_hz:
        pi = predicted_steady_state(st.baseline, ev, scan, fs)
        row = {"scan_hz": scan, "N": fs / scan, "schemes": {},
               "PI": {"predicted_e_rms_pct": pi["e_rms_pct"]}}
        for name, per in comps.items():
            res, traces[(name, scan)] = evaluate_composition(per[scan], ev, fs)
            res["small_gain_max"] = float(np.max(small_gain(per[scan].loop, omega)))
            row["schemes"][name] = res
        scans.append(row)
    return ({"scans": scans, "reference": ev["reference"], "range_um": ev["range_um"]},
            {"compositions": comps, "traces": traces})
