"""The contract steps of task ``fir_inverse``: setup, design, certificate, evaluate.

* :func:`setup` applies the options to ``[filter]`` and runs the identification (or
  reuses an ``estimate``): the design sees the :class:`~synth.measured.identify.Estimate`
  only, never the stand-in's polynomials (seed 004 is model-less);
* :func:`design` inverts the estimate, fits the FIR matrix and windows it;
* :func:`certificate` and :func:`evaluate` judge the stored taps on the *true* stand-in
  (:mod:`.evaluate`), from the JSON values alone, and -- where the problem has a
  measurement (``[plant] kind = "frd"`` / ``"records"``, or ``[plant.measured]``) -- on
  the measured points (the ``*_measured`` checks, worst over each uncertainty disc).
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass

import numpy as np

from ...errors import ProblemError
from ...harness.certify import check_from_values, merge_members, refine_count
from ...harness.hysteresis import ColemanHodgdon
from ...measured.identify import Estimate, IllConditionedWarning, inverse
from ...result import Certificate, Check
from ..contract import Solution
from .continuum import continuum_checks
from .evaluate import measured_metrics, product_metrics, tracking
from .experiment import identify
from .fit import (
    eq9_delay,
    fit_elementwise,
    fit_elementwise_cvxpy,
    fit_joint,
    fit_joint_cvxpy,
    product_objective,
    window_taps,
)
from .spec import FITS, FIRFitSpec, FIRSpec, parse_window

__all__ = ["FIRSetup", "OPTIONS", "certificate", "design", "evaluate", "fit_filter", "setup"]

#: The keyword options of ``synthesize(...)`` for this task (they override ``[filter]``).
OPTIONS = {
    "fit": "'elementwise' (seed 004 eq. 11, per element of G^-1) or 'joint' (the product "
           "G F, beyond the seed); overrides filter.fit",
    "window": "'none' or a scipy.signal.get_window window, centred on the delay (eq. 12-16); "
              "overrides filter.window",
    "taps": "p, the number of taps (1 <= p <= frequency_samples); the delay follows eq. (9)",
    "tap_energy": "weight >= 0 of the tap-energy regulariser lambda ||a||^2; overrides "
                  "filter.tap_energy",
    "estimate": "an Estimate to reuse (e.g. design.artifacts['estimate']): skips the "
                "identification",
}


@dataclass(frozen=True)
class FIRSetup:
    """What the design of a ``fir_inverse`` problem starts from.

    Attributes
    ----------
    spec : FIRSpec
        The problem with the options applied to ``[filter]``.
    estimate : Estimate
        The ETFE of the identification (what the design reads; the certificate and the
        evaluation read ``spec.plant``, the true stand-in).
    """

    spec: FIRSpec
    estimate: Estimate


def _apply_options(spec: FIRSpec, options: dict) -> FIRSpec:
    """``spec`` with the ``[filter]`` entries of ``options`` (:data:`OPTIONS`) overridden."""
    f = spec.filter
    changes = {}
    if "fit" in options:
        if options["fit"] not in FITS:
            raise ValueError(f"fit: expected one of {', '.join(FITS)}, got {options['fit']!r}")
        changes["fit"] = options["fit"]
    if "window" in options:
        changes["window"] = parse_window(options["window"])
    if "taps" in options:
        p = options["taps"]
        m_grid = spec.identification.frequency_samples
        if isinstance(p, bool) or not isinstance(p, int | np.integer) or not 1 <= p <= m_grid:
            raise ProblemError(f"taps: expected an integer in [1, frequency_samples = {m_grid}] "
                               f"(eq. 11 needs at least as many frequency samples as "
                               f"unknowns), got {p!r}")
        changes["taps"] = int(p)
        changes["delay"] = eq9_delay(int(p))
    if "tap_energy" in options:
        lam = float(options["tap_energy"])
        if not (np.isfinite(lam) and lam >= 0):
            raise ValueError(f"tap_energy: expected a finite non-negative number, got {lam}")
        changes["tap_energy"] = lam
    if changes:
        spec = dataclasses.replace(spec, filter=dataclasses.replace(f, **changes))
    return spec


def setup(spec: FIRSpec, **options) -> FIRSetup:
    """Apply the options (:data:`OPTIONS`) and run (or reuse) the identification.

    Raises
    ------
    TypeError
        ``estimate`` is not an :class:`~synth.measured.identify.Estimate`.
    ValueError
        A bad ``fit`` or ``tap_energy``, an unknown ``window``.
    synth.ProblemError
        ``taps`` above the frequency samples, an estimate on another grid, or bad
        measured records.
    """
    spec = _apply_options(spec, options)
    est = options.get("estimate")
    if est is None:
        return FIRSetup(spec, identify(spec))
    if not isinstance(est, Estimate):
        raise TypeError(f"estimate: expected an Estimate, got {type(est).__name__}")
    if est.G.shape[0] != spec.identification.frequency_samples:
        raise ProblemError(f"estimate: expected {spec.identification.frequency_samples} "
                           f"frequency samples, got {est.G.shape[0]}")
    return FIRSetup(spec, est)


def fit_filter(f: FIRFitSpec, est: Estimate, *, cond_max: float, method: str,
               solver: str = "CLARABEL", solver_options=None):
    """The unwindowed least-squares fit of ``f`` to ``est`` (eq. 11 per element, or joint).

    Returns
    -------
    fit : Fit
    info : dict
        ``regularised_frequencies`` (eq. 7 above ``cond_max``), ``cond_max``,
        ``cond_max_frequency_hz``, ``cond_median`` of ``G_hat(k)``.
    """
    p, q = f.taps, f.delay
    w = f.weight(est.frequency_hz)
    info = {}
    if f.fit == "elementwise":
        H, cond, reg = inverse(est.G, cond_max=cond_max, frequency_hz=est.frequency_hz)
        info["regularised_frequencies"] = int(reg.sum())
        if method == "closed_form":
            fit = fit_elementwise(est.omega, H, p, q, weight=w, tap_energy=f.tap_energy)
        else:
            fit = fit_elementwise_cvxpy(est.omega, H, p, q, weight=w,
                                        tap_energy=f.tap_energy,
                                        solver=solver, solver_options=solver_options)
    else:
        s = np.linalg.svd(est.G, compute_uv=False)
        with np.errstate(divide="ignore"):
            cond = s[:, 0] / s[:, -1]
        info["regularised_frequencies"] = 0  # the joint fit inverts no G(k)
        if method == "closed_form":
            fit = fit_joint(est.omega, est.G, p, q, weight=w, tap_energy=f.tap_energy)
        else:
            fit = fit_joint_cvxpy(est.omega, est.G, p, q, weight=w, tap_energy=f.tap_energy,
                                  solver=solver, solver_options=solver_options)
    k = int(np.argmax(cond))
    info.update(cond_max=float(cond[k]), cond_max_frequency_hz=float(est.frequency_hz[k]),
                cond_median=float(np.median(cond)))
    return fit, info


def design(st: FIRSetup, *, method: str, solver: str, solver_options) -> Solution:
    """Invert and fit the estimate of ``st`` (eq. 7-11), then window the taps (eq. 12-16).

    Returns
    -------
    Solution
        ``values``: ``taps`` as ``[outputs][inputs][p]`` (causal, windowed; ``None`` when
        the fit failed), ``delay`` ``q``, ``taps_count``, ``fit``, ``window``,
        ``tap_energy``, ``weight_bands``, ``fs_hz``, ``outputs``, ``inputs`` and the
        ``identification`` summary.  ``artifacts``: ``estimate``, ``fit`` (the
        unwindowed :class:`~.fit.Fit`), ``unwindowed_taps`` and ``spec``.
    """
    spec, est = st.spec, st.estimate
    f = spec.filter
    fit, info = fit_filter(f, est, cond_max=spec.identification.cond_max, method=method,
                           solver=solver, solver_options=solver_options)
    taps = None if fit.taps is None else window_taps(fit.taps, f.delay, f.window)
    ident = {"frequency_samples": int(est.G.shape[0]), "welch_segments": est.segments, **info}
    if spec.identification.source == "measured":
        m = spec.measurement
        ident = {"source": "measured", "file": m.source, **ident, "band_hz": list(m.band_hz),
                 "largest_gap_hz": m.largest_gap_hz, "discs": m.radius is not None}
        if spec.family:  # one joint fit over every member's points
            ident.update(file=None, files=[x.source for x in spec.family],
                         band_hz=[min(x.band_hz[0] for x in spec.family),
                                  max(x.band_hz[1] for x in spec.family)],
                         largest_gap_hz=max(x.largest_gap_hz for x in spec.family),
                         discs=all(x.radius is not None for x in spec.family))
    values = {
        "taps": taps,
        "delay": f.delay,
        "taps_count": f.taps,
        "fit": f.fit,
        "window": "none" if f.window is None else f.window,
        "tap_energy": f.tap_energy,
        "weight_bands": [list(b) for b in f.weight_bands],
        "fs_hz": spec.fs_hz,
        "outputs": list(spec.outputs),
        "inputs": list(spec.inputs),
        "identification": ident,
    }
    msg = "" if taps is not None else f"the least-squares fit ended with status {fit.status}"
    return Solution(values, fit.status, fit.objective, msg,
                    {"estimate": est, "fit": fit, "unwindowed_taps": fit.taps, "spec": spec})


def _metrics(spec: FIRSpec, taps, q: int) -> dict:
    """:func:`~.evaluate.product_metrics` on the verification grid (8x the fit grid)."""
    return product_metrics(spec.plant, np.asarray(taps, dtype=float), int(q),
                           spec.evaluation.band_hz,
                           refine_count(spec.identification.frequency_samples))


def certificate(st: FIRSetup, values: dict) -> Certificate:
    """The checks of a feedforward inverse, on the true plant, on a grid 8x the fit grid.

    * ``small_gain_band`` -- ``max_band s_max(I - G F z^q) < 1``: the convergence
      condition of plug-in RC / ILC that uses ``F`` as its learning filter (seed 004
      Sec. I, refs. [16, 17]); also bounds every element of the product error.
    * ``diag_error_db`` -- worst ``|20 log10 |(G F z^q)_ii||`` over the band below
      ``evaluation.diag_tolerance_db`` (seed 004 Fig. 4: unity diagonal).
    * ``residual_coupling_db`` -- largest ``20 log10 |(G F)_ij| / |G_ij|`` at the first
      resonance below ``-evaluation.min_reduction_db`` (Sec. V-B: 50-100 dB reduction).

    These three need the stand-in (they are skipped for a measured ``[plant]``).  With a
    measurement, the same conditions on the measured points: ``small_gain_band_measured``,
    ``diag_error_db_measured`` and ``residual_coupling_db_measured``
    (:func:`_measured_checks`), beside them.

    Only ``values["taps"]`` and ``values["delay"]`` are read; without taps (a failed
    fit) there is nothing to check.  An FIR filter is BIBO-stable by construction, so no
    stability check is needed.
    """
    if values.get("taps") is None:
        return Certificate(())
    spec = st.spec
    checks = () if spec.plant is None else _model_checks(spec, values)
    if spec.measurements:  # a family: each check the worst member's, every member listed
        checks += tuple(merge_members([_measured_checks(spec, values, m)
                                       for m in spec.measurements],
                                      [m.source for m in spec.measurements]))
    return Certificate(checks)


def _model_checks(spec: FIRSpec, values: dict) -> tuple:
    """The three checks on the stand-in, on the verification grid; the two band checks
    also proven between its points (:mod:`.continuum`) when the plant offers its modal
    polynomials (``plant.model``), sampled otherwise."""
    ev = spec.evaluation
    met = _metrics(spec, values["taps"], values["delay"])
    n_grid = met["grid_points"]
    worst_pair = min(met["reduction_db_pairs"], key=met["reduction_db_pairs"].get)
    model = getattr(spec.plant, "model", None)
    band = f"[{ev.band_hz[0]:g}, {ev.band_hz[1]:g}] Hz"
    if model is not None:  # the modal polynomials: proven between the grid points
        checks = continuum_checks(model, values["taps"], values["delay"],
                                  np.linspace(0.0, np.pi, n_grid), ev.band_hz,
                                  ev.diag_tolerance_db)
    else:  # a plant that offers its frequency response only: sampled
        checks = (
            Check("small_gain_band", met["product_error_max_band"], 1.0,
                  met["product_error_max_frequency_hz"], n_grid,
                  f"max over {band} of s_max(I - G F z^q) on the true plant (RC/ILC learning "
                  "filter convergence, seed 004 refs. [16, 17])"),
            Check("diag_error_db", met["diag_error_db"], ev.diag_tolerance_db,
                  met["diag_error_frequency_hz"], n_grid,
                  f"worst |20 log10 |(G F z^q)_ii|| over {band} (seed 004 Fig. 4)"))
    checks = checks + (
        Check("residual_coupling_db", -met["cross_coupling_reduction_db"], -ev.min_reduction_db,
              met["first_resonance_hz"], len(met["reduction_db_pairs"]),
              "largest 20 log10 |(G F)_ij|/|G_ij| over off-diagonal pairs at the first "
              f"resonance (located on a {n_grid}-point grid; seed 004 Sec. V-B)",
              where={"pair": worst_pair}),
    )
    return checks


def _measured_checks(spec: FIRSpec, values: dict, m) -> tuple:
    """The model checks' conditions on the points of the measurement ``m`` (``*_measured``).

    Evaluated at the measured frequencies inside ``evaluation.band_hz`` only, at the
    worst plant of each uncertainty disc where radii are given (:func:`measured_metrics`);
    each check's ``where`` reports the measured band, the largest gap between measured
    points and the points used.  Nothing is claimed between the measured points.
    """
    ev = spec.evaluation
    met = measured_metrics(m, values["taps"], values["delay"], ev.band_hz, spec.outputs,
                           spec.inputs)
    arr = met.pop("_arrays")
    lo, hi = m.band_hz
    band = f"[{ev.band_hz[0]:g}, {ev.band_hz[1]:g}] Hz"
    covered = max(lo, ev.band_hz[0]), min(hi, ev.band_hz[1])
    disc = (" at the worst plant of each uncertainty disc (radius from the data)"
            if met["discs"] else " (no radii: the data taken as exact)")
    claim = (f"; on the {met['points_in_band']} measured points in {band} only "
             f"(measured {lo:g} to {hi:g} Hz, largest gap {m.largest_gap_hz:g} Hz: nothing "
             "is claimed between the points")
    if covered != tuple(ev.band_hz):
        claim += f", nor in the part of {band} outside {covered[0]:g} to {covered[1]:g} Hz"
    claim += ")"
    where = {"band_hz": [lo, hi], "largest_gap_hz": m.largest_gap_hz,
             "points": met["points_in_band"], "source": m.source}

    def check(name, vals, bound, freqs, description, **extra):
        c = check_from_values(name, vals, bound=bound, frequency_hz=freqs,
                              description=description + disc + claim)
        return dataclasses.replace(c, where={**where, **extra})

    worst_pair = min(met["reduction_db_pairs_worst"], key=met["reduction_db_pairs_worst"].get)
    return (
        check("small_gain_band_measured", arr["product_error_worst"], 1.0, arr["frequency_hz"],
              "s_max(I - G F z^q) on the measured response (bounded by s_max(I - G_hat F "
              "z^q) + r s_max(F) over the disc)"),
        check("diag_error_db_measured", arr["diag_error_db_worst"].max(axis=1),
              ev.diag_tolerance_db, arr["frequency_hz"],
              "worst |20 log10 |(G F z^q)_ii|| on the measured response (seed 004 Fig. 4)"),
        check("residual_coupling_db_measured", [-met["cross_coupling_reduction_db_worst"]],
              -ev.min_reduction_db, [met["first_resonance_hz"]],
              "largest 20 log10 |(G F)_ij|/|G_ij| over off-diagonal pairs at the first "
              "resonance of the measured response (seed 004 Sec. V-B)", pair=worst_pair),
    )


def _unwindowed_taps(st: FIRSetup, values: dict, taps: np.ndarray) -> np.ndarray:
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


def evaluate(st: FIRSetup, values: dict) -> tuple[dict, dict]:
    """The product metrics and the tracking of seed 004 Table I / Fig. 6 on the true plant.

    Returns
    -------
    evaluation : dict
        :func:`~.evaluate.product_metrics` (verification grid), ``tracking`` (per axis
        ``ol_e_max_pct, ol_e_rms_pct, ff_e_max_pct, ff_e_rms_pct`` and the coupling),
        ``product_objective_estimate`` / ``_true`` / ``_true_unwindowed`` (on the fit
        grid), ``etfe_median_relative_error``, and with ``evaluation.hysteresis = true``
        ``tracking_hysteresis`` (seed 001's Coleman-Hodgdon operator, 12.5 % loop width,
        on every input; the identification stays linear) and ``hysteresis``.
        With a measurement, ``measured`` (:func:`~.evaluate.measured_metrics` on the
        measured points); without a stand-in (a measured ``[plant]``) only ``measured``
        and ``product_objective_estimate`` (no time simulation: it needs a model).
    artifacts : dict
        ``signals`` (and ``signals_hysteresis``): the last period of every run.
    """
    spec, est = st.spec, st.estimate
    plant, ev = spec.plant, spec.evaluation
    taps, q = np.asarray(values["taps"], dtype=float), int(values["delay"])
    measured = {}
    if spec.measurements:
        per = [measured_metrics(m, taps, q, ev.band_hz, spec.outputs, spec.inputs)
               for m in spec.measurements]
        for met, m in zip(per, spec.measurements, strict=True):
            met.pop("_arrays")
            if spec.family:
                met["source"] = m.source
        measured = {"measured_members": per} if spec.family else {"measured": per[0]}
    if plant is None:  # the stage as measured: no stand-in to simulate or compare with
        return {**measured,
                "product_objective_estimate": product_objective(est.omega, est.G, taps, q)}, {}
    trk, signals = tracking(plant, taps, q, triangle_hz=ev.triangle_hz, amplitude=ev.amplitude,
                            periods=ev.periods)
    G_true = plant.frequency_response(est.omega)
    evaluation = {
        **_metrics(spec, taps, q),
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
