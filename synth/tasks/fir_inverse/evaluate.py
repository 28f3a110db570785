"""The evaluation of task ``fir_inverse``: the product and the tracking on the true plant.

:func:`evaluate` computes the product metrics (:mod:`.metrics`) and the triangle tracking of
Omidbeike et al. [1]_ Table I / Fig. 6 (:mod:`.tracking`) on the true stand-in, from the
stored values, and the product metrics on the measured points of a measurement.

References
----------
.. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
.. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE T-ASE, 2015.
"""

from __future__ import annotations

import warnings

import numpy as np

from ...filters.fir_inverse_joint import product_objective
from ...harness.hysteresis import ColemanHodgdon
from ...measured.identify import IllConditionedWarning
from .design import fit_filter
from .metrics import measured_metrics, verification_metrics
from .setup import Setup
from .spec import FIRFitSpec, FIRSpec
from .tracking import tracking

__all__ = ["evaluate"]


def _unwindowed_taps(st: Setup, values: dict, taps: np.ndarray) -> np.ndarray:
    """The least-squares taps before the window, from ``values`` (the windowed ones when
    ``window`` is ``"none"``): the closed form of the fit ``values`` describe, on the
    estimate (``method="cvxpy"`` solves the same least squares)."""
    if values["window"] == "none":
        return taps
    f = FIRFitSpec(taps=int(values["taps_count"]), delay=int(values["delay"]), window=None,
                   fit=values["fit"], tap_energy=float(values["tap_energy"]),
                   weight_bands=tuple(tuple(b) for b in values["weight_bands"]))
    with warnings.catch_warnings():  # the design has reported an ill-conditioned G(k)
        warnings.simplefilter("ignore", IllConditionedWarning)
        fit, _ = fit_filter(f, st.estimate, cond_max=st.spec.identification.cond_max,
                            method="closed_form")
    return fit.taps


def _measured_evaluation(spec: FIRSpec, taps: np.ndarray, q: int) -> dict:
    """``measured`` (one measurement) or ``measured_members`` (a family, each with its
    ``source``): :func:`~.metrics.measured_metrics` on the measured points; ``{}`` without
    a measurement."""
    if not spec.measurements:
        return {}
    ev = spec.evaluation
    per = [measured_metrics(m, taps, q, ev.band_hz, spec.outputs, spec.inputs)
           for m in spec.measurements]
    for met, m in zip(per, spec.measurements, strict=True):
        met.pop("_arrays")
        if spec.family:
            met["source"] = m.source
    return {"measured_members": per} if spec.family else {"measured": per[0]}


def evaluate(st: Setup, values: dict) -> tuple[dict, dict]:
    """The product metrics and the tracking of [1]_ Table I / Fig. 6 on the true plant.

    Parameters
    ----------
    st : Setup
    values : dict
        The design's values (``taps``, ``delay``).

    Returns
    -------
    evaluation : dict
        :func:`~.metrics.product_metrics` (verification grid), ``tracking`` (per axis
        ``ol_e_max_pct, ol_e_rms_pct, ff_e_max_pct, ff_e_rms_pct`` and the coupling),
        ``product_objective_estimate`` / ``_true`` / ``_true_unwindowed`` (on the fit
        grid), ``etfe_median_relative_error``, and with ``evaluation.hysteresis = true``
        ``tracking_hysteresis`` (the Coleman-Hodgdon operator of Li et al. [2]_, 12.5 % loop width,
        on every input; the identification stays linear) and ``hysteresis``.
        With a measurement, ``measured`` (:func:`~.metrics.measured_metrics` on the
        measured points); without a stand-in (a measured ``[plant]``) only ``measured``
        and ``product_objective_estimate`` (no time simulation: it needs a model).
    artifacts : dict
        ``signals`` (and ``signals_hysteresis``): the last period of every run.
    """
    spec, est = st.spec, st.estimate
    plant, ev = spec.plant, spec.evaluation
    taps, q = np.asarray(values["taps"], dtype=float), int(values["delay"])
    measured = _measured_evaluation(spec, taps, q)
    if plant is None:  # the stage as measured: no stand-in to simulate or compare with
        return {**measured,
                "product_objective_estimate": product_objective(est.omega, est.G, taps, q)}, {}
    trk, signals = tracking(plant, taps, q, triangle_hz=ev.triangle_hz, amplitude=ev.amplitude,
                            periods=ev.periods)
    G_true = plant.frequency_response(est.omega)
    evaluation = {
        **verification_metrics(spec, taps, q),
        "tracking": trk,
        "product_objective_estimate": product_objective(est.omega, est.G, taps, q),
        "product_objective_true": product_objective(est.omega, G_true, taps, q),
        "product_objective_true_unwindowed": product_objective(
            est.omega, G_true, _unwindowed_taps(st, values, taps), q),
        ("measured_median_relative_error" if spec.identification.source == "measured"
         else "etfe_median_relative_error"): float(np.median(np.abs(est.G - G_true)
                                                             / np.abs(G_true))),
        **measured,
    }
    artifacts = {"signals": signals}
    if ev.hysteresis:
        h = ColemanHodgdon.default(input_amplitude=ev.amplitude)
        evaluation["tracking_hysteresis"], artifacts["signals_hysteresis"] = tracking(
            plant, taps, q, triangle_hz=ev.triangle_hz, amplitude=ev.amplitude,
            periods=ev.periods, hysteresis=h)
        evaluation["hysteresis"] = {"alpha": h.alpha, "b": h.b, "k": h.k,
                                    "width_ratio": h.width_ratio(ev.amplitude)}
    return evaluation, artifacts
