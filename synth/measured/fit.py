"""A rational model fitted to a measured frequency response (vector fitting).

Designs that need polynomials -- a ZPETC learning filter, closed-loop poles, a time
simulation -- get them from a measured-only stage through :func:`fit_model` (called by
:func:`synth.plant.design_model`).  The fit is a *design aid*, never the certificate: a
design made on the fit is certified on the data (the ``..._measured`` checks,
docs/design-notes.md "Measured stages").

The model
    Discrete data (``fs_hz`` set) give a :class:`~synth.lti.DiscreteTF` at the data's rate,

    .. math::  \\hat G(z) = z^{-d}\\,\\Big(D + \\sum_{i=1}^{n} \\frac{r_i}{z - p_i}\\Big),

    ``n`` poles (the *order*) and an integer input delay of ``d`` samples; by default the
    model is strictly proper (``D = 0`` in state space, as
    :class:`~synth.harness.plugin_loop.PluginLoop` needs): ``d >= 1``, or ``d = 0`` with
    ``D = 0`` (the seeds' plants: ``d = 1`` and ``D != 0``).  Continuous data give a strictly
    proper :class:`~synth.lti.ContinuousTF`, ``\\sum r_i / (s - p_i)`` (no delay).
    Real coefficients (poles and residues in conjugate pairs); stable poles: an unstable
    pole found by an iteration is reflected into the stable region (``p -> 1/conj(p)``
    in z, ``p -> -conj(p)`` in s) before the residues are solved for, so the reported
    error is the error of the stable model.

The iteration
    Relaxed vector fitting, :mod:`synth.measured.vector_fit` (its docstring: the method,
    the starting poles, and why not a library).

Limits
    A real-coefficient discrete model is real at ``z = -1``: a fractional-sample delay in
    the data cannot be fitted near Nyquist (relative error up to ``|sin(pi tau)|`` there);
    give ``band_hz`` below it (e.g. ``0.9 fs/2``; in a problem file ``[plant.fit] band_hz =
    [0, 22500]`` at 50 kHz, :func:`synth.problem.sections.parse_fit`).  Stability is enforced
    at every iteration; where the unconstrained least-squares fit wants unstable poles (a
    fractional delay over a wide band) the stable fit is markedly worse, and says so.

Weights
    ``weight=None``: ``1/radius`` where the data carry radii (a fit to the noise level of
    each point, scaled so the median weight is ``1/median|H|``), else ``1/|H|``
    (relative error).  ``"relative"``, ``"uniform"`` or an array of per-point weights
    override it.  The *reported* error is always relative, ``|G_hat - H| / |H|``, on the
    returned model (its polynomials, not the internal pole-residue form).

Order selection
    ``order`` given: that order (``[plant.fit] order = n; delay = d`` pins the order and
    delay a selection found, reported in ``design.model_fit``: no search on a redesign).
    Otherwise orders ``1 .. max_order`` (and, for discrete data, the structures
    ``d = 0, D = 0`` and ``d = 1 .. max_delay``) are fitted in turn and the first order
    whose largest relative error over the band is at most ``tol`` is taken (fewest
    parameters, then the shortest delay, among its structures within ``tol``: the
    structures are tried in that order and the first within ``tol`` ends the search, so
    ``candidates`` lists only those tried) -- noise-free data of a rational plant are
    fitted back at their own order.
    When no order reaches ``tol`` (noise, an unmodelled delay) the order and delay of
    least BIC are taken, ``BIC = N log(WRSS/N) + k log N`` with ``N`` real residuals
    (twice the points), the weighted residual sum ``WRSS`` and ``k = 2n + 1`` real
    parameters (poles, residues, D) -- the search stops 3 orders past the best BIC so far --
    and the fit error says how far it is from the data.

Cost
    The search runs on one BLAS thread (:func:`_one_blas_thread`).  Each iteration's
    basis is built once and its ``2N``-row least-squares matrix factorised once (QR, the
    ``R`` factor only), shared by the residue solve and the next relocation
    (:mod:`synth.measured.vector_fit`, "Cost").  The high-order fits of noisy data are
    sensitive to rounding: the non-converging iterations of orders well above the
    data's (an unmodelled fractional delay fitted up to Nyquist) amplify a last-bit
    change in one solve, so their candidates' BIC can move by thousands and a
    BIC-selected order with them; every data file in ``problems/data`` selects the
    same order, delay and criterion with the QR form as with the former two SVD
    solves per iteration.  A fit also stops at an iteration that did not buy a BIC unit
    (:mod:`synth.measured.vector_fit`, "When a fit stops"; the search about 3x cheaper):
    the selected fit of every shipped problem has the same order and delay (the largest
    move: continuous_rc_frd_family's fit for the simulation, its small leading numerator
    coefficient by 9e-7 relative, the simulated tracking errors by <= 6e-5 relative;
    hopeless candidates' reported errors by up to 6e-2), and every selected order,
    delay and criterion on ``problems/data`` is unchanged but five, all on the whole band of
    the noisy ``seed00[01]_measured.csv``, where the fits cannot follow the 0.35-sample delay near
    Nyquist and the BIC is flat across orders 10-14 (Li et al. [1]_, 1 or 3 std radii: order 12
    with delay 0 -> delay 1, a lower BIC, 8218 -> 8112 with 1 std; C.-X. Li et al. (2015) [2]_, 1
    or 3 std: order 14, delay 0 -> order 10, delay 1, BIC 28565 -> 28662, 0.3 %).  Below
    ``0.9 fs/2`` (the band to fit such data in) every selection is unchanged.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
   stages for high-speed scanning using low-pass FIR variable fractional delay filter",
   IEEE/ASME Transactions on Mechatronics.
.. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE Transactions on Automation Science and
   Engineering, 2015.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field

import numpy as np

from ..errors import ProblemError
from ..lti import ContinuousTF, DiscreteTF
from .vector_fit import pole_residue_polynomials, vector_fit_best

__all__ = ["FittedModel", "fit_model", "model_of_fit"]

_PATIENCE = 3   # orders past the best BIC before the selection stops


@dataclass(frozen=True)
class FittedModel:
    """A rational model fitted to a measurement (:func:`fit_model`).

    Attributes
    ----------
    model : DiscreteTF or ContinuousTF
        The fitted model (``z^-delay`` included for discrete data).
    order : int
        Number of poles of the rational part (not counting the ``delay`` poles at z = 0).
    delay : int
        Integer input delay in samples (0 for continuous data).
    fit_error : dict
        Relative error ``|G_hat - H| / |H|`` of ``model`` over the fitted points: ``max``,
        ``rms``, ``worst_hz`` (where the max is), and ``within_radius`` (fraction of the
        points with ``|G_hat - H| <= radius``; ``None`` without radii).
    band_hz : tuple of float
        The band fitted (lowest and highest fitted measured frequency).
    points : int
        Number of measured points fitted.
    criterion : str
        How the order was chosen: ``"given"``, ``"tolerance"`` (first order within
        ``tol``) or ``"bic"``.
    candidates : tuple of dict
        Every ``(order, delay)`` tried with its ``max`` and ``rms`` relative error and BIC.
    """

    model: DiscreteTF | ContinuousTF
    order: int
    delay: int
    fit_error: dict
    band_hz: tuple[float, float]
    points: int
    criterion: str
    tol: float
    candidates: tuple = field(default=(), repr=False)

    def to_dict(self) -> dict:
        """JSON-ready summary (the model as ``num``/``den``)."""
        m = self.model
        return {
            "kind": "discrete" if m.fs_hz is not None else "continuous",
            "fs_hz": m.fs_hz,
            "num": [float(c) for c in m.num],
            "den": [float(c) for c in m.den],
            "order": self.order,
            "delay": self.delay,
            "fit_error": dict(self.fit_error),
            "band_hz": list(self.band_hz),
            "points": self.points,
            "criterion": self.criterion,
            "tol": self.tol,
            "candidates": [dict(c) for c in self.candidates],
        }


def model_of_fit(fit: dict) -> DiscreteTF | ContinuousTF:
    """The model of a fit's :meth:`FittedModel.to_dict` (``design.values["model_fit"]``).

    ``num``/``den`` at ``fs_hz`` (``z^-delay`` is in ``den``), or in s for ``fs_hz = None``.

    Parameters
    ----------
    fit : dict
        ``FittedModel.to_dict()``.

    Raises
    ------
    ValueError
        ``fit`` is not such a dict.

    Examples
    --------
    >>> g = DiscreteTF([0.5], [1.0, -0.5, 0.0], 1000.0)
    >>> d = FittedModel(g, 1, 1, {}, (0.0, 500.0), 11, "given", 1e-3).to_dict()
    >>> m = model_of_fit(d)
    >>> type(m).__name__, m.fs_hz, bool(np.allclose(m.den, g.den))
    ('DiscreteTF', 1000.0, True)
    """
    if not isinstance(fit, dict) or not {"num", "den"} <= set(fit):
        got = sorted(fit) if isinstance(fit, dict) else type(fit).__name__
        raise ValueError(f"fit: expected a model_fit dict (FittedModel.to_dict(): num, den, "
                         f"fs_hz, ...), got {got}")
    fs = fit.get("fs_hz")
    if fs is None:
        return ContinuousTF(fit["num"], fit["den"])
    return DiscreteTF(fit["num"], fit["den"], float(fs))


# -- the public function -----------------------------------------------------------------

def _weights(measurement, H, radius, weight):
    mag = np.abs(H)
    floor = 1e-9 * max(float(np.max(mag)), 1e-300)
    if isinstance(weight, str):
        if weight == "relative":
            return 1.0 / np.maximum(mag, floor)
        if weight == "uniform":
            return np.ones_like(mag)
        raise ValueError(f"weight: expected 'relative', 'uniform', an array or None, got "
                         f"{weight!r}")
    if weight is not None:
        w = np.asarray(weight, dtype=float)
        if w.shape != mag.shape or not np.all(np.isfinite(w)) or np.any(w < 0):
            raise ValueError(f"weight: expected {mag.size} finite values >= 0 (one per "
                             f"fitted point), got shape {w.shape}")
        return w
    if radius is not None and np.all(radius > 0):
        w = 1.0 / radius
        return w
    return 1.0 / np.maximum(mag, floor)


def fit_model(measurement, *, order: int | None = None, max_order: int = 20,
              band_hz=None, weight=None, tol: float = 1e-3, delay: int | None = None,
              max_delay: int = 2, strictly_proper: bool = True) -> FittedModel:
    """Fit a stable rational model to a SISO measured response (module docstring).

    Parameters
    ----------
    measurement : MeasuredResponse
        SISO data; discrete (``fs_hz`` set) or continuous.
    order : int, optional
        The number of poles (not counting the delay); ``None``: selected.
    max_order : int
        Highest order tried by the selection.
    band_hz : (float, float), optional
        Fit only the measured points in ``[lo, hi]`` Hz (default: all of them).
    weight : None, "relative", "uniform" or array_like
        Per-point least-squares weights (module docstring).
    tol : float
        Largest relative error over the band for the first-order-within-tolerance rule.
    delay : int, optional
        The input delay in samples (discrete data); ``None``: selected in
        ``(1 if strictly_proper else 0) .. max_delay``.
    max_delay : int
        Largest delay tried.
    strictly_proper : bool
        Discrete data: require ``delay >= 1`` (no direct feedthrough).

    Returns
    -------
    FittedModel

    Raises
    ------
    ProblemError
        MIMO data, or too few points in the band for the order (``2n + 1`` real parameters
        need at least ``n + 1`` complex points).
    ValueError
        Bad arguments.

    Examples
    --------
    >>> import numpy as np
    >>> from synth.lti import DiscreteTF
    >>> from synth.measured import MeasuredResponse
    >>> # z^-1 (0.2 z + 0.1) / (z^2 - 0.9 z + 0.5)
    >>> g = DiscreteTF([0.2, 0.1], [1.0, -0.9, 0.5, 0.0], 1000.0)
    >>> f = np.linspace(0.0, 500.0, 101)
    >>> m = MeasuredResponse(f, g.frequency_response(2 * np.pi * f / 1000.0), fs_hz=1000.0)
    >>> fit = fit_model(m)
    >>> fit.order, fit.delay, fit.criterion, bool(fit.fit_error["max"] < 1e-9)
    (2, 1, 'tolerance', True)
    >>> bool(np.allclose(fit.model.den, g.den)), bool(np.allclose(fit.model.num, g.num))
    (True, True)
    """
    src = getattr(measurement, "source", "<data>")
    _check_arguments(measurement, src, tol, max_order)
    f_hz, H, radius, omega, weight = _in_band(measurement, band_hz, weight)
    w = _weights(measurement, H, radius, weight)
    discrete = measurement.fs_hz is not None
    band = (float(f_hz[0]), float(f_hz[-1])) if f_hz.size else (np.nan, np.nan)
    orders = _orders(order, max_order, f_hz.size, src)
    structures, x, scale = _structures(omega, discrete, delay, max_delay, strictly_proper)
    with _one_blas_thread():
        chosen, criterion, candidates, fits = _search(
            x, omega, H, w, orders, structures, discrete=discrete, scale=scale,
            fs_hz=measurement.fs_hz, given=order is not None, tol=tol)
    if chosen is None:
        chosen, criterion = min(candidates, key=lambda c: c["bic"]), "bic"
    return _fitted(chosen, criterion, candidates, fits, f_hz, radius, band, tol)


def _check_arguments(measurement, src, tol, max_order):
    """Refuse a non-measurement, MIMO data, a bad ``tol`` or a bad ``max_order``."""
    if not hasattr(measurement, "omega") or not hasattr(measurement, "H"):
        raise ValueError(f"measurement: expected a MeasuredResponse, got "
                         f"{type(measurement).__name__}")
    if measurement.shape != (1, 1):
        o, i = measurement.shape
        raise ProblemError(f"a rational fit needs a SISO (1x1) measured response, got "
                           f"{o}x{i}; fit each channel separately", source=src)
    if not (np.isfinite(tol) and tol > 0):
        raise ValueError(f"tol: expected a positive number, got {tol}")
    if int(max_order) < 1:
        raise ValueError(f"max_order: expected an integer >= 1, got {max_order}")


def _in_band(measurement, band_hz, weight):
    """The measured points in ``band_hz``: ``(f_hz, H, radius, omega, weight)`` there."""
    f_hz = measurement.frequency_hz
    H = measurement.H
    radius = measurement.radius
    keep = np.ones(f_hz.size, bool)
    if band_hz is not None:
        lo, hi = (float(v) for v in band_hz)
        if not lo <= hi:
            raise ValueError(f"band_hz: expected (lo, hi) with lo <= hi, got {band_hz}")
        keep = (f_hz >= lo) & (f_hz <= hi)
    f_hz, H = f_hz[keep], H[keep]
    radius = None if radius is None else radius[keep]
    omega = measurement.omega[keep]
    if weight is not None and not isinstance(weight, str):
        weight = np.asarray(weight, dtype=float)
        if weight.shape == keep.shape:
            weight = weight[keep]
    return f_hz, H, radius, omega, weight


def _orders(order, max_order, points, src):
    """The orders to try: ``order`` or ``1 .. max_order``, those the points can fit."""
    orders = [int(order)] if order is not None else list(range(1, int(max_order) + 1))
    if order is not None and int(order) < 1:
        raise ValueError(f"order: expected an integer >= 1, got {order}")
    need = orders[0] + 1
    if points < need:
        raise ProblemError(f"a rational fit of order {orders[0]} needs at least {need} "
                           f"measured points in the band, got {points}", source=src)
    return [n for n in orders if points >= n + 1]


def _structures(omega, discrete, delay, max_delay, strictly_proper):
    """The ``(delay, feedthrough)`` structures to try, the fit variable ``x`` and its scale."""
    if discrete:
        lo_d = 1 if strictly_proper else 0
        if delay is not None:
            if int(delay) < lo_d:
                raise ValueError(f"delay: expected an integer >= {lo_d}"
                                 f"{' (strictly proper)' if strictly_proper else ''}, got "
                                 f"{delay}")
            structures = [(int(delay), True)]
        else:
            # (delay, feedthrough D of the rational part); z^0 with D = 0 is strictly proper
            structures = ([(0, False)] if strictly_proper else []) + [
                (d, True) for d in range(lo_d, max(int(max_delay), lo_d) + 1)]
        x = np.exp(1j * omega)
        scale = 1.0
    else:
        structures = [(0, False)]
        scale = float(np.max(omega)) if np.max(omega) > 0 else 1.0
        x = 1j * omega / scale
    return structures, x, scale


def _fitted(chosen, criterion, candidates, fits, f_hz, radius, band, tol):
    """The :class:`FittedModel` of the chosen candidate, with its error over the band."""
    n, d = chosen["order"], chosen["delay"]
    model, rel, e = fits[(n, d, chosen["feedthrough"])]
    i = int(np.argmax(rel))
    within = None if radius is None else float(np.mean(e <= radius))
    fit_error = {"max": float(rel[i]), "rms": float(np.sqrt(np.mean(rel**2))),
                 "worst_hz": float(f_hz[i]), "within_radius": within}
    return FittedModel(model=model, order=n, delay=d, fit_error=fit_error, band_hz=band,
                       points=int(f_hz.size), criterion=criterion, tol=float(tol),
                       candidates=tuple(candidates))


def _one_blas_thread():
    """At most one BLAS thread for the fit, where threadpoolctl is installed.

    The fit's least-squares problems are tall and narrow (``2N x (2n + 2)``); a threaded
    LAPACK factorisation of them is no faster on an idle machine and about ten times
    slower on a loaded one (its threads wait for a core).  Without threadpoolctl (an
    optional dependency) the BLAS is left as it is.
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl is in the dev and dask extras
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def _search(x, omega, H, w, orders, structures, *, discrete, scale, fs_hz, given, tol):
    """The order and structure search of :func:`fit_model` (module docstring)."""
    rel_floor = 1e-300
    candidates, fits, raw = [], {}, {}
    chosen, criterion = None, None
    for n in orders:
        here = []
        for d, with_d in structures:
            F = H * x**d if discrete else H
            vf = vector_fit_best(x, omega, F, w, n, raw.get((n - 2, d, with_d)), discrete=discrete,
                          with_d=with_d, scale=scale)
            raw[(n, d, with_d)] = vf
            poles, res, D, _ = vf
            model = _to_model(poles, res, D, d, discrete, scale, fs_hz)
            G = model.frequency_response(omega)
            e = np.abs(G - H)
            rel = e / np.maximum(np.abs(H), rel_floor)
            Nr = 2 * H.size
            wrss = float(np.sum((w * e) ** 2))
            k = 2 * n + int(with_d)
            bic = Nr * np.log(max(wrss, 1e-300) / Nr) + k * np.log(Nr)
            cand = {"order": n, "delay": d, "feedthrough": bool(with_d),
                    "max": float(np.max(rel)), "rms": float(np.sqrt(np.mean(rel**2))),
                    "bic": float(bic)}
            candidates.append(cand)
            here.append(cand)
            fits[(n, d, with_d)] = (model, rel, e)
            if not given and cand["max"] <= tol:
                break   # the structures are in the order of preference: none can win
        if given:
            chosen, criterion = min(here, key=lambda c: c["max"]), "given"
            break
        within_tol = [c for c in here if c["max"] <= tol]
        if within_tol:   # fewest parameters, then the shortest delay
            chosen = min(within_tol, key=lambda c: (c["feedthrough"], c["delay"]))
            criterion = "tolerance"
            break
        best_bic = min(candidates, key=lambda c: c["bic"])
        if n - best_bic["order"] >= _PATIENCE:
            break
    return chosen, criterion, candidates, fits


def _to_model(poles, res, D, d, discrete, scale, fs_hz):
    num, den = pole_residue_polynomials(poles, res, D)
    if discrete:
        # a leading numerator coefficient at rounding level is a feedthrough of zero
        lead = np.flatnonzero(np.abs(num) > 1e-12 * np.max(np.abs(num)))
        num = num[lead[0]:] if lead.size else num
        den = np.concatenate([den, np.zeros(d)])
        return DiscreteTF(num, den, fs_hz)
    # x = s / scale: num(s/scale)/den(s/scale) times scale^n (n = deg den); leading
    # numerator coefficients at rounding level (in x, where they are comparable) dropped
    lead = np.flatnonzero(np.abs(num) > 1e-12 * np.max(np.abs(num)))
    num = num[lead[0]:] if lead.size else num[-1:]
    n, m = den.size - 1, num.size - 1
    p_den = den * scale ** np.arange(0, n + 1)
    p_num = num * scale ** (n - m + np.arange(0, m + 1))
    return ContinuousTF(p_num, p_den)
