"""The Table II sweep: sensitivity at the fundamental, small-gain values, and steady-state
``e_max`` / ``e_rms`` (Li et al. [1]_ eq. 27-28), predicted exactly and simulated.

The prediction is :func:`synth.harness.steady_state.periodic_steady_state`: the sampled triangle
over its whole sample period (``p`` samples holding ``q`` scan periods, ``fs/f = p/q``;
:func:`~synth.harness.steady_state.sample_period`) through the scheme loop's sensitivity on the
``p`` DFT bins -- every alias of the sampled triangle included, nothing truncated.  The
simulated errors are :func:`~synth.harness.metrics.tracking_errors` of the ring-buffer
simulation over the last ``steady_periods`` periods.

Per scan, what does not depend on the scheme is computed once: the bins, the baseline loop's
responses on them (in its eigenbasis, :meth:`~synth.harness.PluginLoop.baseline_responses`),
the reference and its FFT; the schemes' sensitivities on all bins are one array, and their
steady-state rms is Parseval's sum over the sample period
(:func:`~synth.harness.steady_state.periodic_rms`: the exact steady state of
:func:`~synth.harness.steady_state.periodic_steady_state` without its inverse FFT, the error
signal not being reported).  Nothing here depends on the design but ``G``, so one design
serves a whole sweep.

A scan rate with no sample period of at most
:data:`~synth.harness.steady_state.MAX_PERIOD_SAMPLES` samples (any float rate a lab's
experiment needs) has an almost periodic steady state: its prediction is the triangle's
harmonic series through each scheme's sensitivity, the powers of the non-coinciding aliases
added, with the bound of the harmonics not summed stated in the row's ``steady_state``
(:func:`synth.harness.almost_periodic.triangle_series_rms`).

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
"""

from __future__ import annotations

import numpy as np

from ...harness.almost_periodic import triangle_series_rms
from ...harness.metrics import tracking_errors
from ...harness.signals import triangle
from ...harness.simulate import simulate
from ...harness.steady_state import periodic_rms, sample_period
from .schemes import FRACTIONAL_SCHEMES, scheme_filter
from .setup import Setup

__all__ = ["evaluate", "evaluate_scan", "OMEGA_CHECK"]

#: Grid of the per-scan small-gain value ``small_gain_max`` (rad/sample).
OMEGA_CHECK = np.linspace(0, np.pi, 801)


def evaluate_scan(st: Setup, G, scan_hz: float, ev: dict, *, simulate_time: bool = True,
                  omega_check=OMEGA_CHECK, schemes=FRACTIONAL_SCHEMES) -> dict:
    """One row of Table II for every scheme.

    Parameters
    ----------
    st : Setup
    G : ndarray
        The designed Farrow matrix.
    scan_hz : float
        Scan frequency (Hz): any rate below the loop's limits.
    ev : dict
        The ``[evaluation]`` section (``range_um``, ``periods``, ``steady_periods``).
    simulate_time : bool, default True
        Run the time simulation (else the errors are the prediction).
    omega_check : array_like
        Grid of ``small_gain_max`` (rad/sample).
    schemes : sequence of str
        Of :data:`~.schemes.FRACTIONAL_SCHEMES`.

    Returns
    -------
    dict
        ``scan_hz``, ``N`` and per scheme ``sensitivity_db`` (|S| at the fundamental),
        ``e_rms_pct_predicted`` (the steady state), ``small_gain_max`` (eq. 21
        on ``omega_check``), ``delay``, ``d``, ``e_rms_pct`` and ``e_max_pct`` (simulated;
        without simulation the prediction and None).  For a rate with no short sample
        period also ``steady_state``: the series' harmonics and per scheme the bound of
        ``e_rms_pct_predicted`` (:func:`_series_prediction`).
    """
    spec = st.spec
    n_period = st.fs_hz / scan_hz
    w0 = 2 * np.pi / n_period
    rng = ev["range_um"]
    filts = {name: None if name == "PI" else scheme_filter(
        name, n_period, q_taps=spec.q_taps, G=G, n1_vfd=spec.filter.n1,
        lagrange_order=spec.lagrange_order) for name in schemes}
    loops = {name: st.plugin_loop(f) for name, f in filts.items()}
    try:
        p, q = sample_period(st.fs_hz, scan_hz)
    except ValueError:  # no short sample period: the almost periodic steady state
        s_fund, preds, steady = _series_prediction(st, loops, schemes, w0, scan_hz, rng)
    else:
        s_fund, preds = _periodic_prediction(st, loops, schemes, w0, scan_hz, rng, p, q)
        steady = None
    out = {"scan_hz": scan_hz, "N": n_period, "schemes": {}}
    if steady is not None:
        out["steady_state"] = steady
    r = triangle(rng, scan_hz, st.fs_hz, ev["periods"]) if simulate_time else None
    for name, s1, pred in zip(schemes, s_fund, preds, strict=True):
        filt, loop = filts[name], loops[name]
        row = {"sensitivity_db": 20 * np.log10(abs(s1)),
               "e_rms_pct_predicted": float(pred),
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
            row["e_rms_pct"], row["e_max_pct"] = float(pred), None
        out["schemes"][name] = row
    return out


def _periodic_prediction(st: Setup, loops, schemes, w0, scan_hz, rng, p, q):
    """``(S at w0, e_rms_pct)`` per scheme: the exact steady state over the sample period."""
    r_period = triangle(rng, scan_hz, st.fs_hz, q)  # one sample period: p samples
    # the p//2 + 1 DFT bins and the fundamental: the baseline responses once for all schemes
    omega = np.append(2.0 * np.pi * np.arange(p // 2 + 1) / p, w0)
    base = st.baseline.baseline_responses(omega, modal=True)
    sens = np.stack([loops[name].sensitivity(omega, baseline=base) for name in schemes])
    preds = periodic_rms(sens[:, :-1], r_period, fs_hz=st.fs_hz, scan_hz=scan_hz,
                         range_=rng)[1]
    return sens[:, -1], preds


def _series_prediction(st: Setup, loops, schemes, w0, scan_hz, rng):
    """``(S at w0, e_rms_pct, steady_state)`` per scheme: the almost periodic steady state.

    ``steady_state`` is ``{"kind": "almost periodic", "harmonics": K odd harmonics summed,
    "tail_bound_pct": {scheme: bound of |e_rms_pct_predicted - the true value|},
    "sup_abs_S": {scheme: the sup |S| of that bound}}``
    (:func:`synth.harness.almost_periodic.triangle_series_rms`).
    """
    def sens(omega):
        base = st.baseline.baseline_responses(omega, modal=True)
        return np.stack([loops[name].sensitivity(omega, baseline=base) for name in schemes])

    res = triangle_series_rms(sens, rng, scan_hz=scan_hz, fs_hz=st.fs_hz)
    steady = {"kind": "almost periodic", "harmonics": res.harmonics,
              "converged": res.converged,
              "tail_bound_pct": dict(zip(schemes, res.tail_bound_pct.tolist(), strict=True)),
              "sup_abs_S": dict(zip(schemes, res.s_max.tolist(), strict=True))}
    return sens(np.array([w0]))[:, 0], res.e_rms_pct, steady


def evaluate(st: Setup, values: dict) -> tuple[dict, dict]:
    """The sweep of ``[evaluation]`` (or of the ``scans`` option) for the designed ``G``.

    Parameters
    ----------
    st : Setup
        Its ``scans`` and ``simulate`` (the options) override ``[evaluation]``.
    values : dict
        The design's values (``G``).

    Returns
    -------
    evaluation : dict
        ``{"scans": [...], "range_um", "periods", "steady_periods", "simulated",
        "e_rms_source"}`` (empty without an ``[evaluation]`` section).
    artifacts : dict
        Empty (the loops are rebuilt from the setup on demand).
    """
    ev = st.spec.evaluation
    if ev is None:
        return {}, {}
    G = np.asarray(values["G"], dtype=float)
    scans = ev["scan_hz"] if st.scans is None else st.scans
    sim = ev["simulate"] if st.simulate is None else st.simulate
    rows = [evaluate_scan(st, G, float(f), ev, simulate_time=sim) for f in scans]
    return ({"scans": rows, "range_um": ev["range_um"], "periods": ev["periods"],
             "steady_periods": ev["steady_periods"], "simulated": bool(sim),
             "e_rms_source": "simulation" if sim else "frequency-domain prediction"}, {})
