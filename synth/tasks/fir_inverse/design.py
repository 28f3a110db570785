"""The design of task ``fir_inverse``: invert the estimate, fit the FIR matrix, window it.

Omidbeike et al. [1]_ eq. (7)-(16) on the :class:`~synth.measured.identify.Estimate` of the
setup (the per-frequency inverse of :func:`synth.measured.identify.inverse`, the fits of
:mod:`synth.filters.fir_inverse` and :mod:`synth.filters.fir_inverse_joint`).

References
----------
.. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
"""

from __future__ import annotations

import numpy as np

from ...filters.fir_inverse import fit_elementwise, fit_elementwise_cvxpy, window_taps
from ...filters.fir_inverse_joint import fit_joint, fit_joint_cvxpy
from ...measured.identify import Estimate, inverse
from ..contract import Solution
from .setup import Setup
from .spec import FIRFitSpec

__all__ = ["design", "fit_filter"]


def fit_filter(f: FIRFitSpec, est: Estimate, *, cond_max: float, method: str,
               solver: str = "CLARABEL", solver_options=None):
    """The unwindowed least-squares fit of ``f`` to ``est`` (eq. 11 per element, or joint).

    Parameters
    ----------
    f : FIRFitSpec
    est : Estimate
        The estimate ``G_hat(k)``.
    cond_max : float
        Condition number above which the inverse is regularised (eq. 7).
    method : {"cvxpy", "closed_form"}
    solver : str, default "CLARABEL"
        CVXPY solver (method ``"cvxpy"``).
    solver_options : dict, optional
        Passed to :func:`synth.solve.solve`.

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


def design(st: Setup, *, method: str, solver: str, solver_options) -> Solution:
    """Invert and fit the estimate of ``st`` (eq. 7-11), then window the taps (eq. 12-16).

    Parameters
    ----------
    st : Setup
    method : {"cvxpy", "closed_form"}
    solver : str
        CVXPY solver (method ``"cvxpy"``).
    solver_options : dict or None
        Passed to :func:`synth.solve.solve`.

    Returns
    -------
    Solution
        ``values``: ``taps`` as ``[outputs][inputs][p]`` (causal, windowed; ``None`` when
        the fit failed), ``delay`` ``q``, ``taps_count``, ``fit``, ``window``,
        ``tap_energy``, ``weight_bands``, ``fs_hz``, ``outputs``, ``inputs`` and the
        ``identification`` summary.  ``artifacts``: ``estimate``, ``fit`` (the
        unwindowed :class:`~synth.filters.fir_inverse.Fit`), ``unwindowed_taps`` and ``spec``.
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
