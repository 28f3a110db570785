"""Task ``fir_inverse``: model-less MIMO FIR inverse feedforward (seed 004).

Omidbeike, Eielsen, Yong, Fleming, "Multivariable model-less feedforward control
of a monolithic nanopositioning stage with FIR filter inversion".  The pipeline:

1. identification (Sec. IV): one white-noise experiment per input on the
   documented 3x3 stand-in plant (:mod:`.plant`; the seed publishes no model),
   ETFE with Welch averaging on 4001 frequency samples (eq. 4-6);
2. per-frequency inverse ``H(k) = G_hat(k)^-1`` (eq. 7) with condition numbers,
   regularised above ``identification.cond_max`` (with a warning);
3. the least-squares FIR fit of each element, ``p`` taps, delay ``q`` by eq. (9),
   ``W(k) = 1`` (eq. 8-11), or -- beyond the seed -- the joint fit of the product
   ``sum_k ||G_hat(k) F(k) - I e^{-j w_k q}||_F^2``; optional tap-energy regulariser
   and piecewise-constant weights ``W(k)`` (``filter.weight_bands``);
4. windowing (eq. 12-16): Hann by default, ``"none"``, or any scipy window;
5. evaluation on the true stand-in plant: diagonal error and cross-coupling
   reduction of ``G F``, and 20 Hz triangle tracking open loop vs feedforward
   (Table I, Fig. 6).

Methods
-------
``"cvxpy"``
    The least squares as a (QR-/Cholesky-compressed) CVXPY problem, solved through
    :func:`synth.solve.solve` (Clarabel by default).
``"closed_form"``
    Householder QR of the stacked system (element-wise), or Cholesky with one
    refinement step on the true residual (joint).

Options (keyword-only, override ``[filter]``)
---------------------------------------------
``fit`` (``"elementwise"`` | ``"joint"``), ``window`` (``"none"`` or a scipy window),
``taps`` (``p``; the delay follows eq. 9), ``tap_energy`` (float >= 0), ``estimate``
(an :class:`~.identify.Estimate` to reuse, e.g. ``design.artifacts["estimate"]``).
"""

from __future__ import annotations

import numpy as np

from ...harness.certify import refine_count
from ...harness.hysteresis import ColemanHodgdon
from ...result import Design
from .core import apply_options, certificate, fit_filter, identify
from .evaluate import product_metrics, tracking
from .fit import product_objective
from .identify import Estimate, IllConditionedWarning
from .plot import plot
from .spec import FIRSpec, parse_spec

TASK = "fir_inverse"
METHODS = ("cvxpy", "closed_form")

__all__ = ["TASK", "METHODS", "Estimate", "FIRSpec", "IllConditionedWarning", "parse_spec",
           "design", "certify", "plot", "export_tables"]


def design(problem, *, method: str = "cvxpy", solver: str = "CLARABEL", solver_options=None,
           evaluate: bool = True, **options) -> Design:
    """Identify, invert and fit the MIMO FIR feedforward of ``problem``.

    Parameters
    ----------
    problem : synth.problem.Problem
        A loaded ``fir_inverse`` problem.
    method : {"cvxpy", "closed_form"}
    solver : str
    solver_options : dict, optional
    evaluate : bool
        Also evaluate on the true stand-in plant (product metrics, tracking).
    **options
        ``fit``, ``window``, ``taps``, ``tap_energy``, ``estimate`` (module docstring).

    Returns
    -------
    Design
        ``values``: ``taps`` as ``[outputs][inputs][p]`` (causal, windowed), ``delay``
        ``q``, ``fit``, ``window``, ``fs_hz``, ``identification`` summary.
        ``evaluation``: ``cross_coupling_reduction_db``, ``diag_error_db``,
        ``tracking`` (per axis ``ol_e_max_pct, ol_e_rms_pct, ff_e_max_pct,
        ff_e_rms_pct``), the product errors, and with ``evaluation.hysteresis = true``
        ``tracking_hysteresis`` (the same with seed 001's Coleman-Hodgdon operator,
        12.5 % loop width, on every input; identification stays linear).

    Raises
    ------
    TypeError
        Unknown options.
    synth.ProblemError
        Bad measured data or ``taps`` above the number of frequency samples.
    """
    if method not in METHODS:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    spec, est = apply_options(problem.spec, options)
    if est is None:
        est = identify(spec)
    fit, taps, info, seconds = fit_filter(spec, est, method=method, solver=solver,
                                          solver_options=solver_options)
    f = spec.filter
    q = fit.delay
    plant = spec.plant
    values = {
        "taps": None if taps is None else taps,
        "delay": q,
        "taps_count": f.taps,
        "fit": f.fit,
        "window": "none" if f.window is None else f.window,
        "tap_energy": f.tap_energy,
        "weight_bands": [list(b) for b in f.weight_bands],
        "fs_hz": spec.fs_hz,
        "outputs": list(plant.outputs),
        "inputs": list(plant.inputs),
        "identification": {
            "frequency_samples": int(est.G.shape[0]),
            "welch_segments": est.segments,
            **info,
        },
    }
    evaluation, artifacts = {}, {"estimate": est, "fit": fit, "spec": spec}
    metrics = None
    if taps is not None and evaluate:
        ev = spec.evaluation
        metrics = product_metrics(plant, taps, q, ev.band_hz,
                                  refine_count(spec.identification.frequency_samples))
        trk, signals = tracking(plant, taps, q, triangle_hz=ev.triangle_hz,
                                amplitude=ev.amplitude, periods=ev.periods)
        G_true = plant.frequency_response(est.omega)
        rel = np.abs(est.G - G_true) / np.abs(G_true)
        evaluation = {
            **metrics,
            "tracking": trk,
            "product_objective_estimate": product_objective(est.omega, est.G, taps, q),
            "product_objective_true": product_objective(est.omega, G_true, taps, q),
            "product_objective_true_unwindowed": product_objective(est.omega, G_true,
                                                                   fit.taps, q),
            "etfe_median_relative_error": float(np.median(rel)),
        }
        if ev.hysteresis:
            h = ColemanHodgdon.default(input_amplitude=ev.amplitude)
            evaluation["tracking_hysteresis"], artifacts["signals_hysteresis"] = tracking(
                plant, taps, q, triangle_hz=ev.triangle_hz, amplitude=ev.amplitude,
                periods=ev.periods, hysteresis=h)
            evaluation["hysteresis"] = {"alpha": h.alpha, "b": h.b, "k": h.k,
                                        "width_ratio": h.width_ratio(ev.amplitude)}
        artifacts["signals"] = signals
        artifacts["unwindowed_taps"] = fit.taps
    cert = certificate(spec, taps, q, metrics)
    msg = "" if taps is not None else f"the least-squares fit ended with status {fit.status}"
    return Design(task=TASK, method=method, solver=solver if method == "cvxpy" else None,
                  status=fit.status, objective=fit.objective, solve_seconds=seconds,
                  values=values, certificate=cert, problem=problem, evaluation=evaluation,
                  message=msg, artifacts=artifacts)


def certify(problem, values: dict):
    """Re-evaluate the certificate of stored design ``values`` (``synth check``)."""
    taps = values.get("taps")
    return certificate(problem.spec, None if taps is None else np.asarray(taps, dtype=float),
                       int(values["delay"]))


def export_tables(design_dict: dict):
    """Coefficient tables ``f_<output>_<input>`` (causal taps) and their metadata."""
    v = design_dict["design"]
    taps = np.asarray(v["taps"], dtype=float)
    tables = {}
    for i in range(len(v["outputs"])):
        for j in range(len(v["inputs"])):
            tables[f"f_{i}_{j}"] = taps[i, j]
    meta = {"fs_hz": v["fs_hz"], "delay": v["delay"], "taps": v["taps_count"],
            "window": str(v["window"]), "fit": v["fit"],
            "channels": "f_i_j: " + ", ".join(f"{i}={o}" for i, o in enumerate(v["outputs"]))
                        + " <- " + ", ".join(f"{j}={n}" for j, n in enumerate(v["inputs"])),
            "note": "u_i(n) = sum_j sum_t f_i_j[t] r_j(n - t); G F ~ I z^-delay (seed 004 eq. 17)"}
    return tables, meta

