"""The pipeline of task ``fir_inverse``: identify, invert, fit, window, certify."""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ...errors import ProblemError
from ...harness.certify import refine_count
from ...result import Certificate, Check
from .evaluate import product_metrics
from .fit import (
    eq9_delay,
    fit_elementwise,
    fit_elementwise_cvxpy,
    fit_joint,
    fit_joint_cvxpy,
    window_taps,
)
from .identify import Estimate, etfe, inverse, run_experiments
from .spec import FITS, FIRSpec, parse_window

__all__ = ["apply_options", "certificate", "fit_filter", "identify"]

_OPTIONS = ("fit", "window", "taps", "tap_energy", "estimate")


def apply_options(spec: FIRSpec, options: dict) -> tuple[FIRSpec, Estimate | None]:
    """Override ``[filter]`` entries from keyword options; return the spec and an estimate.

    Options: ``fit`` (``"elementwise"``/``"joint"``), ``window`` (``"none"`` or a scipy
    window), ``taps`` (``p``; the delay follows eq. 9), ``tap_energy``, and ``estimate``
    (an :class:`~.identify.Estimate` to reuse instead of running the experiments).
    Unknown options raise ``TypeError``.
    """
    unknown = sorted(set(options) - set(_OPTIONS))
    if unknown:
        raise TypeError(f"fir_inverse design: unexpected option(s) {', '.join(unknown)}; "
                        f"accepted: {', '.join(_OPTIONS)}")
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
    est = options.get("estimate")
    if est is not None and not isinstance(est, Estimate):
        raise TypeError(f"estimate: expected an Estimate, got {type(est).__name__}")
    if est is not None and est.G.shape[0] != spec.identification.frequency_samples:
        raise ProblemError(f"estimate: expected {spec.identification.frequency_samples} "
                           f"frequency samples, got {est.G.shape[0]}")
    if changes:
        spec = dataclasses.replace(spec, filter=dataclasses.replace(f, **changes))
    return spec, est


def identify(spec: FIRSpec) -> Estimate:
    """Run the experiments of ``[identification]`` on the stand-in and form the ETFE.

    With ``data`` (measured records), the ETFE is formed from them instead.

    ``excitation = "multisine"`` uses whole periods of ``2 (M - 1)`` samples with a boxcar
    window and no overlap (``segment_window`` and ``overlap`` do not apply).
    """
    idn = spec.identification
    if idn.data is not None:
        u, y = idn.data
        return etfe(u, y, fs_hz=spec.fs_hz, frequency_samples=idn.frequency_samples,
                    window=idn.segment_window, overlap=idn.overlap)
    n = int(round(idn.record_s * spec.fs_hz))
    if idn.excitation == "multisine":
        n = (n // idn.nperseg) * idn.nperseg  # whole periods
        u, y = run_experiments(spec.plant, record_samples=n, snr_db=idn.snr_db, seed=idn.seed,
                               period=idn.nperseg)
        return etfe(u, y, fs_hz=spec.fs_hz, frequency_samples=idn.frequency_samples,
                    window="boxcar", overlap=0.0)
    u, y = run_experiments(spec.plant, record_samples=n, snr_db=idn.snr_db, seed=idn.seed)
    return etfe(u, y, fs_hz=spec.fs_hz, frequency_samples=idn.frequency_samples,
                window=idn.segment_window, overlap=idn.overlap)


def fit_filter(spec: FIRSpec, est: Estimate, *, method: str, solver: str, solver_options):
    """Fit (eq. 11 per element, or jointly) and window; returns ``(fit, taps, info)``."""
    f = spec.filter
    p, q = f.taps, f.delay
    w = f.weight(est.frequency_hz)
    t0 = time.perf_counter()
    info = {}
    if f.fit == "elementwise":
        H, cond, reg = inverse(est.G, cond_max=spec.identification.cond_max,
                               frequency_hz=est.frequency_hz)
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
    seconds = time.perf_counter() - t0
    taps = None if fit.taps is None else window_taps(fit.taps, q, f.window)
    return fit, taps, info, seconds


def certificate(spec: FIRSpec, taps, q: int, metrics: dict | None = None) -> Certificate:
    """The checks of a feedforward inverse, on the true plant, on a grid 8x the fit grid.

    * ``small_gain_band`` -- ``max_band s_max(I - G F z^q) < 1``: the convergence
      condition of plug-in RC / ILC that uses ``F`` as its learning filter (seed 004
      Sec. I, refs. [16, 17]); also bounds every element of the product error.
    * ``diag_error_db`` -- worst ``|20 log10 |(G F z^q)_ii||`` over the band below
      ``evaluation.diag_tolerance_db`` (seed 004 Fig. 4: unity diagonal).
    * ``residual_coupling_db`` -- largest ``20 log10 |(G F)_ij| / |G_ij|`` at the first
      resonance below ``-evaluation.min_reduction_db`` (Sec. V-B: 50-100 dB reduction).

    An FIR filter is BIBO-stable by construction, so no stability check is needed.
    """
    if taps is None:
        return Certificate(())
    ev = spec.evaluation
    n_grid = refine_count(spec.identification.frequency_samples)
    met = metrics or product_metrics(spec.plant, np.asarray(taps, dtype=float), q, ev.band_hz,
                                     n_grid)
    worst_pair = min(met["reduction_db_pairs"], key=met["reduction_db_pairs"].get)
    band = f"[{ev.band_hz[0]:g}, {ev.band_hz[1]:g}] Hz"
    checks = (
        Check("small_gain_band", met["product_error_max_band"], 1.0,
              met["product_error_max_frequency_hz"], n_grid,
              f"max over {band} of s_max(I - G F z^q) on the true plant (RC/ILC learning "
              "filter convergence, seed 004 refs. [16, 17])"),
        Check("diag_error_db", met["diag_error_db"], ev.diag_tolerance_db,
              met["diag_error_frequency_hz"], n_grid,
              f"worst |20 log10 |(G F z^q)_ii|| over {band} (seed 004 Fig. 4)"),
        Check("residual_coupling_db", -met["cross_coupling_reduction_db"], -ev.min_reduction_db,
              met["first_resonance_hz"], len(met["reduction_db_pairs"]),
              "largest 20 log10 |(G F)_ij|/|G_ij| over off-diagonal pairs at the first "
              f"resonance (located on a {n_grid}-point grid; seed 004 Sec. V-B)",
              where={"pair": worst_pair}),
    )
    return Certificate(checks)
