"""The designed parts of a composition: learning filters and F(z,d).

Four kinds of part, each interchangeable:

* **learning filter** -- ``zpetc`` (Li et al. [1]_ eq. 17-18 on the closed loop ``T`` with
  the ``beta`` normalisation, C.-X. Li et al. (2015) [2]_ eq. 5 on the plant ``P`` with the
  ``B_u(1)^2`` one) or ``fir_inverse`` (Omidbeike et al. [4]_: an FIR fitted to the ETFE of a
  white-noise experiment on the baseline closed loop -- ``T`` for reference injection,
  ``P = (y/d)/(u_t/d)`` from a plant-input experiment for plant-input injection).  Either
  gives causal stages ``C_i`` and the phase lead ``m`` of ``z^m C_i``.
* **delay** (the fractional part of the period ``N = periods fs/f_d``) -- ``round``
  (``N~ = round(N)``), ``lagrange`` (eq. 24-25, ``N~ = floor(N) - floor((M-1)/2)``),
  ``vfd`` (F(z,d) of the ``vfd`` task, ``N~ = floor(N)``), ``thiran`` (all-pass, Eielsen
  et al. [3]_ Sec. 4.2.2 / ref. 45).
* **low-pass** -- ``none``, ``family`` (``(a z^-1 + b + a z)^i``, C.-X. Li et al. (2015)
  [2]_ eq. 10), ``fir`` (zero-phase, mrc_lowpass's general FIR), ``butterworth`` (Eielsen
  et al. [3]_'s ``Q(s)``, digital by the bilinear transform with prewarping at its cutoff;
  with ``delay_offset = "group_delay"`` the delay line is shortened by its DC group delay
  ``delta``, Eielsen et al. [3]_ Sec. 4.2.2's ``tau_p - delta``, and the delay part splits
  ``N - delta``).
* **internal model** -- ``rc`` and ``mrc``.

The RC chain they form is described in :mod:`.loops`.  Every part that is designed (a
learning filter identified and fitted, an F(z,d) solved) comes out of :func:`learning_filter`
and :func:`delay_design` with the status of its solve; :func:`.loops.compose` only assembles
stored parts, so a design and its JSON values give the same loop.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
.. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE Transactions on Automation Science and
   Engineering, 2015.
.. [3] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning".
.. [4] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
"""

from __future__ import annotations

import numpy as np

from ...factored import causal_sections
from ...filters.fir_inverse import fit_elementwise, fit_elementwise_cvxpy, window_taps
from ...filters.fir_inverse_joint import fit_joint, fit_joint_cvxpy
from ...filters.zpetc import zpetc
from ...harness import PluginLoop, Stage, simulate
from ...lti import feedback, fir_response
from ...measured.identify import etfe
from ...plant import require_model
from .certify import f_independent_factor
from .fractional import design_combined, design_wls
from .loops import Learning

__all__ = ["learning_filter", "delay_design"]


def _identify(loop: PluginLoop, learn: dict, inverts: str):
    """White-noise experiment on the baseline loop and its ETFE (Omidbeike et al. [4]_ Sec. IV,
    eq. 4-6).

    References
    ----------
    .. [4] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
       feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
    """
    rng = np.random.default_rng(learn["seed"])
    n = learn["record_samples"]
    x = rng.standard_normal(n)
    fs = loop.fs_hz
    if inverts == "T":
        clean = simulate(loop, x).y
        sigma = np.std(clean) / 10 ** (learn["snr_db"] / 20)
        noise = sigma * rng.standard_normal(n)
        res = simulate(loop, x, noise=noise)
        est = etfe(x[None, :, None], (res.y + noise)[None, :, None], fs_hz=fs,
                   frequency_samples=learn["frequency_samples"])
        return est.omega, est.G[:, 0, 0]
    clean = simulate(loop, np.zeros(n), d_in=x).y
    sigma = np.std(clean) / 10 ** (learn["snr_db"] / 20)
    noise = sigma * rng.standard_normal(n)
    res = simulate(loop, np.zeros(n), d_in=x, noise=noise)
    k = learn["frequency_samples"]
    ey = etfe(x[None, :, None], (res.y + noise)[None, :, None], fs_hz=fs, frequency_samples=k)
    eu = etfe(x[None, :, None], (res.u + x)[None, :, None], fs_hz=fs, frequency_samples=k)
    return ey.omega, ey.G[:, 0, 0] / eu.G[:, 0, 0]


def _measured_loop(st, m, inverts: str):
    """What the FIR inverse inverts, on the measurement ``m``'s grid: ``T = C G/(1 + C G)``
    closed on the measured ``G`` (reference injection; ``T(0) = 1`` with the PI
    integrator) or the measured ``G`` itself (plant input)."""
    if inverts == "P":
        return m.omega, m.H
    with np.errstate(divide="ignore", invalid="ignore"):  # the integrator's pole at 0 Hz
        inv_c = 1.0 / st.controller.frequency_response(m.omega)
    inv_c = np.where(np.isfinite(inv_c), inv_c, 0.0)
    return m.omega, m.H / (inv_c + m.H)


def measured_fit_data(st, inverts: str):
    """The fit's points for ``learning.data = "measurement"``: every member's measured loop
    (:func:`_measured_loop`) stacked point after point, ``(omega, g, sizes)``.

    One measurement gives its own points; a family (``st.members``) gives the joint fit to
    all of them: the least squares on the stacked points is the sum of the members' sums of
    squares, one filter for all (the ``fir_inverse`` task's ``measured_estimate`` stacks a
    family the same way).
    """
    loops = [_measured_loop(st, m, inverts) for m in st.members]
    return (np.concatenate([w for w, _ in loops]), np.concatenate([g for _, g in loops]),
            [int(w.size) for w, _ in loops])


def learning_filter(st, scheme, *, method: str = "cvxpy", solver: str = "CLARABEL",
                    solver_options=None) -> tuple[Learning | None, str]:
    """The learning filter of ``scheme`` and the status of its fit.

    ``st`` is the task's setup (``plant``, ``controller``, ``baseline``).  The ZPETC is a
    closed form (status ``"optimal"``); the FIR fit is Omidbeike et al. [4]_'s least squares through
    CVXPY (``method="cvxpy"``) or its QR / Cholesky closed form (``"closed_form"``) -- the
    ``fir_inverse`` task's functions.  A failed fit gives ``(None, status)``.  With
    ``learning.data = "measurement"`` the FIR is fitted to the loop closed on the stage's
    measured response (:func:`_measured_loop`) instead of a simulated experiment's ETFE; for
    a family, one fit to every member's loop at once (:func:`measured_fit_data`; ``info``
    then lists the ``members``, their stacked ``fit_points`` and each member's
    ``member_residual_max``, ``etfe_points`` counting the distinct frequencies).

    Parameters
    ----------
    st : Setup
    scheme : SchemeSpec
    method : {"cvxpy", "closed_form"}
        How the FIR is fitted.
    solver : str
        The CVXPY solver.
    solver_options : dict or None
        Passed to :func:`synth.solve.solve`.

    References
    ----------
    .. [4] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
       feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
    """
    learn = scheme.learning
    inverts = "T" if scheme.inject == "reference" else "P"
    if learn["kind"] == "zpetc":
        plant = require_model(st.plant, needed_for="the ZPETC learning filter (seed 000 eq. "
                                                   "17-18, seed 001 eq. 5)")
        target = feedback(plant, st.controller) if inverts == "T" else plant
        inv = zpetc(target, normalisation=learn["normalisation"])
        # a cascade of sections: the expanded b of a 100 kHz loop's inverse loses 11 digits
        stages = tuple(Stage.from_factors("filter", *f) for f in causal_sections(*inv.factors))
        return Learning("zpetc", stages, inv.m, inverts,
                        {"n_u": inv.n_u, "r": inv.r, "scale": inv.scale,
                         "normalisation": inv.normalisation,
                         "b": inv.b.tolist(), "a": inv.a.tolist()}), "optimal"
    measured = learn.get("data") == "measurement"
    if measured:
        omega, g, sizes = measured_fit_data(st, inverts)
    else:
        omega, g = _identify(st.baseline, learn, inverts)
    p, q = learn["taps"], learn["delay"]
    cvx = dict(solver=solver, solver_options=solver_options)
    if learn["fit"] == "joint":
        fit = (fit_joint_cvxpy(omega, g[:, None, None], p, q, **cvx) if method == "cvxpy"
               else fit_joint(omega, g[:, None, None], p, q))
    else:
        h = (1.0 / g)[:, None, None]
        fit = (fit_elementwise_cvxpy(omega, h, p, q, **cvx) if method == "cvxpy"
               else fit_elementwise(omega, h, p, q))
    if fit.taps is None:
        return None, fit.status
    taps = window_taps(fit.taps[0, 0], q, learn["window"])
    resid = np.abs(1.0 - np.exp(1j * omega * q) * fir_response(taps, omega) * g)
    info = {"taps": taps.tolist(), "delay": q, "fit": learn["fit"], "window": learn["window"],
            "etfe_points": int(omega.size), "estimate_residual_max": float(np.max(resid))}
    if measured and len(sizes) > 1:  # a family: one fit to every member's points
        ends = np.cumsum(sizes)
        info.update(etfe_points=int(np.unique(omega).size), fit_points=int(omega.size),
                    members=[m.source for m in st.members],
                    member_residual_max=[float(np.max(r)) for r in np.split(resid, ends[:-1])])
    return Learning("fir_inverse", (Stage.filter(taps),), q, inverts, info), fit.status


def delay_design(st, scheme, learning: Learning, *, solver: str = "CLARABEL",
                 solver_options=None) -> tuple[np.ndarray | None, dict]:
    """F(z,d) of a ``vfd`` delay: ``(G, record)``, ``G`` None when the solve failed.

    ``design = "wls"``: Li et al. [1]_ eq. (16) by QR (the ``vfd`` task's closed form);
    ``"combined"``: the redesign under the combined loop's small-gain condition
    (:func:`.fractional.design_combined` with the factor of :mod:`.certify`).  ``record``
    holds ``design`` and ``status`` (and the solve's statistics for ``"combined"``).

    Parameters
    ----------
    st : Setup
    scheme : SchemeSpec
        A scheme whose delay is ``vfd``.
    learning : Learning
        Its learning filter (``"combined"``: it enters ``g``).
    solver : str
        The CVXPY solver.
    solver_options : dict or None
        Passed to :func:`synth.solve.solve`.

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
       nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
       delay filter", IEEE/ASME Transactions on Mechatronics.
    """
    v = scheme.vfd
    if v.design == "wls":
        return design_wls(v), {"design": "wls", "status": "optimal"}
    res = design_combined(v, f_independent_factor(st.baseline, scheme, learning),
                          solver=solver, solver_options=solver_options)
    return res["G"], ({k: res[k] for k in ("status", "objective", "rounds", "converged",
                                           "constrained_points", "worst", "seconds")}
                      | {"design": "combined"})

