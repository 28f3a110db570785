"""The damping and tracking control law of Eielsen et al. [1]_ (Sec. 3.2, 4.1): responses and
J_C tuning.

``C(s) = k_i/s`` (I) or ``(k_p s + k_i)/s`` (PI), reconstruction and anti-aliasing
filters ``W_a = W_r`` (second-order Butterworth, eq. 17, or first-order, eq. 18),
``G-bar = W_r G W_a`` and ``T-bar = C G-bar/(1 + C G-bar)``, ``S-bar = 1 - T-bar``
(eq. 8).  ``(k_i, omega_c)`` minimise ``J_C = || 1 - |T-bar| ||_2`` (eq. 20) subject
to closed-loop stability.

The plant is read through its frequency response (:mod:`synth.plant`); only the
closed-loop poles (the stability constraint of eq. 20) need its polynomials, asked for
through :func:`synth.plant.require_model`.  A measured plant without a model is tuned on
its measured points, with the constraint of eq. (20) checked by :func:`rhp_count` (the
winding of ``1 + L`` on the data: not a proof between the points).

References
----------
.. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning" (docs/references.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize

from ...filters.analog import filter_tf
from ...lti import ContinuousTF
from ...measured import MeasuredResponse
from ...plant import measurements_of, require_model
from .datagrid import in_band, on_grid

__all__ = ["LawTuning", "closed_loop_poles", "closed_loop_stable", "controller_chain",
           "law_tf", "loop_responses", "jc_cost", "rhp_count", "tune_law"]


def law_tf(law: str, kp: float, ki: float) -> ContinuousTF:
    """``C(s) = k_i/s`` (``"I"``) or ``(k_p s + k_i)/s`` (``"PI"``), Sec. 3.2.

    Parameters
    ----------
    law : {"PI", "I"}
    kp : float
    ki : float
    """
    if law == "I":
        return ContinuousTF([ki], [1.0, 0.0])
    if law == "PI":
        return ContinuousTF([kp, ki], [1.0, 0.0])
    raise ValueError(f"law: expected 'PI' or 'I', got {law!r}")


def closed_loop_poles(plant, law, kp, ki, order, cutoff_rad_s) -> np.ndarray:
    """Poles of ``T-bar``: roots of ``den(L) + num(L)`` with ``L = C W_r G W_a``.

    Needs the plant's model (:func:`synth.plant.require_model`).

    Parameters
    ----------
    plant : synth.plant.Plant
        The continuous stage ``G(s)``.
    law : {"PI", "I"}
    kp : float
        Proportional gain (unused by the I law).
    ki : float
        Integral gain.
    order : int
        Order of ``W_a = W_r`` (2: eq. 17; 1: eq. 18).
    cutoff_rad_s : float
        Their cutoff ``omega_c`` (rad/s).
    """
    model = require_model(plant, needed_for="the closed-loop poles of T-bar (the stability "
                                            "constraint of seed 003 eq. 20)")
    return np.roots(_characteristic(model, law, kp, ki, order, cutoff_rad_s))


def _characteristic(model, law, kp, ki, order, cutoff_rad_s) -> np.ndarray:
    """``den(L) + num(L)``, ``L = C W_r G W_a`` (descending powers of ``s``)."""
    return _chain_sum(law_tf(law, kp, ki), filter_tf(order, cutoff_rad_s), model)


def _chain_sum(c, w, model) -> np.ndarray:
    return np.polyadd(_chain(c.den, w.den, model.den), _chain(c.num, w.num, model.num))


def _chain(c, w, g) -> np.ndarray:
    # ((C W) G) W as ContinuousTF.__mul__ forms it (np.polymul of trimmed coefficients is
    # np.convolve), without the intermediate objects: called for every J_C evaluation
    return np.convolve(np.convolve(np.convolve(c, w), g), w)


def _stable_many(model, law, kp, kis, order, cutoffs) -> np.ndarray:
    """:func:`closed_loop_stable` of a model for every ``(k_i, cutoff)`` of a grid (shape
    ``(len(kis), len(cutoffs))``): the companion matrices of :func:`numpy.roots`, their
    eigenvalues in one batched call (the same LAPACK call per matrix as ``np.roots``)."""
    filters = [filter_tf(order, c) for c in cutoffs]
    laws = [law_tf(law, kp, k) for k in kis]
    if any(not np.array_equal(x.den, laws[0].den) for x in laws):   # pragma: no cover
        raise RuntimeError("the law's denominator depends on k_i")
    dens = [_chain(laws[0].den, w.den, model.den) for w in filters]   # den(L): no k_i
    polys = [np.polyadd(d, _chain(c.num, w.num, model.num)) for c in laws
             for w, d in zip(filters, dens, strict=True)]
    n = polys[0].size
    if any(p.size != n or p[0] == 0 or p[-1] == 0 or not np.all(np.isfinite(p))
           for p in polys) or n < 2:   # np.roots would trim: as it does
        return np.array([[closed_loop_stable(model, law, kp, k, order, c) for c in cutoffs]
                         for k in kis])
    comp = np.zeros((len(polys), n - 1, n - 1))
    comp[:, np.arange(1, n - 1), np.arange(n - 2)] = 1.0
    comp[:, 0, :] = -np.array([p[1:] / p[0] for p in polys])
    top = np.max(np.linalg.eigvals(comp).real, axis=1)
    return ~(top >= 0).reshape(len(kis), len(cutoffs))


def controller_chain(law, kp, ki, order, cutoff_rad_s, omega_rad_s) -> np.ndarray:
    """``K = C W_r W_a`` on a grid (rad/s): the loop is ``L = K G``.

    Parameters
    ----------
    law : {"PI", "I"}
    kp : float
    ki : float
    order : int
    cutoff_rad_s : float
    omega_rad_s : array_like
        Frequencies (rad/s).
    """
    wf = filter_tf(order, cutoff_rad_s).frequency_response(omega_rad_s)
    return law_tf(law, kp, ki).frequency_response(omega_rad_s) * wf * wf


def rhp_count(m: MeasuredResponse, law, kp, ki, order, cutoff_rad_s) -> float:
    """Closed-loop RHP poles implied by the winding of ``1 + L`` on the measured points.

    With a stable plant (and stable filters) ``L = C W_r G W_a`` has one pole at ``s = 0``
    (the integrator) and the rest in the left half plane.  By the argument principle the
    phase of ``1 + L(j omega)`` changes by ``(pi/2) (1 - 2 Z)`` as ``omega`` runs over
    ``(0, inf)`` when ``Z`` closed-loop poles lie in the right half plane, so
    ``Z = 1/2 - Delta arg(1 + L)/pi``.  On data the phase change is that from the first
    to the last measured point, unwrapped between neighbours: a stable loop gives a value
    near 0 (exactly 0 when ``arg(1 + L)`` is ``-pi/2`` at the first point and 0 at the last;
    the offsets are the loop's phase left at the band's ends), an unstable one near 2, 4.

    ``inf`` when some point's uncertainty disc puts ``L`` through ``-1`` (then the data
    cannot decide), or when ``1 + L`` turns by more than ``pi/2`` between two neighbouring
    points (the unwrapping cannot follow it).  **Not a proof between the measured points**:
    an encirclement narrower than the largest gap is missed, and so is anything outside
    the measured band.

    Parameters
    ----------
    m : MeasuredResponse
        Continuous-time data of the stage (radii honoured when given).
    law : {"PI", "I"}
    kp : float
    ki : float
    order : int
    cutoff_rad_s : float

    References
    ----------
    .. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
       repetitive control: application in nanopositioning" (docs/references.md).

    Examples
    --------
    Eielsen et al. [1]_'s model sampled on 1500 log points, at its Table 2 law: stable.

    >>> from synth.measured import MeasuredResponse
    >>> g = ContinuousTF([2.17e6], [1.0, 144.0, 1.96e7])
    >>> f = np.geomspace(1.0, 5e4, 1500)
    >>> m = MeasuredResponse(f, g.frequency_response(2 * np.pi * f))
    >>> round(rhp_count(m, "PI", 1.0, 8380.0, 2, 2 * np.pi * 744.0), 2)
    0.0
    """
    pos = m.frequency_hz > 0                     # the integrator's pole at omega = 0
    w, h = m.omega[pos], m.H[pos]
    k = controller_chain(law, kp, ki, order, cutoff_rad_s, w)
    one = 1.0 + k * h
    if m.radius is not None and np.any(np.abs(one) <= np.abs(k) * m.radius[pos]):
        return float("inf")
    step = np.angle(one[1:] / one[:-1])
    if np.any(np.abs(step) > np.pi / 2):
        return float("inf")
    return 0.5 - float(np.sum(step)) / np.pi


def closed_loop_stable(plant, law, kp, ki, order, cutoff_rad_s) -> bool:
    """The stability constraint of eq. (20): poles of the model, else the count on data.

    With a model: every pole of ``T-bar`` has a negative real part
    (:func:`closed_loop_poles`).  A measured plant only: no closed-loop RHP pole counted by
    :func:`rhp_count` on all its measured points -- a winding count on samples, not a
    proof between them (docs/tasks/continuous_rc.md, "From measurements").

    Parameters
    ----------
    plant : synth.plant.Plant
        With a model, or measured only (``model`` is ``None``).
    law : {"PI", "I"}
    kp : float
    ki : float
    order : int
    cutoff_rad_s : float
    """
    if getattr(plant, "model", None) is not None:
        return not np.max(closed_loop_poles(plant, law, kp, ki, order, cutoff_rad_s).real) >= 0
    return bool(rhp_count(plant.measurement, law, kp, ki, order, cutoff_rad_s) < 0.5)


def loop_responses(plant, law, kp, ki, order, cutoff_rad_s, omega_rad_s):
    """``(T-bar, S-bar)`` on a grid (rad/s), eq. (8), from ``plant.frequency_response``.

    Parameters
    ----------
    plant : synth.plant.Plant or MeasuredResponse
        Anything with ``frequency_response`` (rad/s).
    law : {"PI", "I"}
    kp : float
    ki : float
    order : int
    cutoff_rad_s : float
    omega_rad_s : array_like
        Frequencies (rad/s).

    References
    ----------
    .. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
       repetitive control: application in nanopositioning" (docs/references.md).

    Examples
    --------
    Eielsen et al. [1]_ Table 1 / Table 2 (PI): ``T-bar`` has unity DC gain (integral action):

    >>> import numpy as np
    >>> g = ContinuousTF([2.17e6], [1.0, 144.0, 1.96e7])
    >>> t, s = loop_responses(g, "PI", 1.0, 8380.0, 2, 2 * np.pi * 744, np.array([1e-3]))
    >>> round(float(abs(t[0])), 6), bool(abs(s[0]) < 1e-5)
    (1.0, True)
    """
    w = np.asarray(omega_rad_s, dtype=float)
    wf = filter_tf(order, cutoff_rad_s).frequency_response(w)
    ol = _open_loop(law_tf(law, kp, ki).frequency_response(w), wf, plant.frequency_response(w))
    return ol / (1.0 + ol), 1.0 / (1.0 + ol)


def _open_loop(law_response, filter_response, plant_response):
    """``L = C W_r G W_a`` from the responses (``W_a = W_r``), in this order of products."""
    return law_response * filter_response * plant_response * filter_response


def jc_cost(plant, law, kp, ki, order, cutoff_rad_s, omega_rad_s) -> float:
    """``J_C`` of eq. (20): ``sqrt(int (1 - |T-bar|)^2 d omega)`` (trapezoid, rad/s measure).

    ``inf`` when the closed loop is unstable or a gain is not positive (the
    constraints of the arg min below eq. 20; :func:`closed_loop_stable`).  A measured
    plant's ``omega_rad_s`` is a subset of its measured grid.

    Parameters
    ----------
    plant : synth.plant.Plant
    law : {"PI", "I"}
    kp : float
    ki : float
    order : int
    cutoff_rad_s : float
    omega_rad_s : ndarray
        The grid of the L2 norm (rad/s).
    """
    return _JC(plant, law, kp, order, omega_rad_s)(ki, cutoff_rad_s)


class _JC:
    """:func:`jc_cost` of one plant on one grid, the plant's response there computed once
    (the tuning evaluates it for hundreds of laws); :meth:`surface` a whole grid at once."""

    def __init__(self, plant, law, kp, order, omega_rad_s):
        self.plant, self.law, self.kp, self.order = plant, law, kp, order
        self.w = np.asarray(omega_rad_s, dtype=float)
        self.h = on_grid(plant, self.w).frequency_response(self.w)

    def _value(self, law_response, filter_response) -> np.ndarray:
        ol = _open_loop(law_response, filter_response, self.h)   # T-bar as loop_responses
        t = ol / (1.0 + ol)
        return np.sqrt(np.trapezoid((1.0 - np.abs(t)) ** 2, self.w, axis=-1))

    def __call__(self, ki, cutoff_rad_s) -> float:
        if not (ki > 0 and cutoff_rad_s > 0):
            return np.inf
        if not closed_loop_stable(self.plant, self.law, self.kp, ki, self.order, cutoff_rad_s):
            return np.inf
        wf = filter_tf(self.order, cutoff_rad_s).frequency_response(self.w)
        return float(self._value(law_tf(self.law, self.kp, ki).frequency_response(self.w), wf))

    def surface(self, kis, cutoffs) -> np.ndarray:
        """``J_C`` on the grid ``kis x cutoffs`` (rows: ``k_i``), as :meth:`__call__` gives
        it point by point; with a model, every law's poles in one batched call."""
        model = getattr(self.plant, "model", None)
        if model is None or not (np.all(np.asarray(kis) > 0) and np.all(np.asarray(cutoffs) > 0)):
            return np.array([[self(k, c) for c in cutoffs] for k in kis])
        stable = _stable_many(model, self.law, self.kp, kis, self.order, cutoffs)
        wf = np.array([filter_tf(self.order, c).frequency_response(self.w) for c in cutoffs])
        out = np.full(stable.shape, np.inf)
        for i, k in enumerate(kis):
            if stable[i].any():
                lr = law_tf(self.law, self.kp, k).frequency_response(self.w)
                out[i, stable[i]] = self._value(lr[None, :], wf[stable[i]])
        return out


@dataclass(frozen=True)
class LawTuning:
    """Result of the J_C tuning.

    Attributes
    ----------
    ki, omega_c_rad_s : float
        The refined optimum (Table 2).
    J_C : float
    grid_ki, grid_omega_c_rad_s : float
        Best point of the exhaustive grid (the baseline; Fig. 9).
    grid_J_C : float
    surface : ndarray
        ``J_C`` on the grid, shape ``(n_ki, n_omega_c)`` (``inf`` where unstable).
    ki_axis, omega_c_axis_rad_s : ndarray
    max_pole_real : float or None
        Largest real part of the closed-loop poles at the optimum (< 0); ``None`` for a
        measured plant (no poles without a model).
    rhp_count : float or None
        For a measured plant, :func:`rhp_count` at the optimum (the stand-in for the pole
        check on the measured points; the largest over the members of a family known only
        by its data; ``None`` with a model).
    """

    ki: float
    omega_c_rad_s: float
    J_C: float
    grid_ki: float
    grid_omega_c_rad_s: float
    grid_J_C: float
    surface: np.ndarray
    ki_axis: np.ndarray
    omega_c_axis_rad_s: np.ndarray
    max_pole_real: float | None
    rhp_count: float | None = None


def _worst(surfaces) -> np.ndarray:
    """The elementwise ``max`` of the plants' surfaces (Python's ``max``: the first largest)."""
    out = surfaces[0].copy()
    for x in surfaces[1:]:
        out = np.where(x > out, x, out)
    return out


def _l2_grid(plant, l2_max_hz, l2_points) -> np.ndarray:
    """The grid of eq. (20)'s L2 norm: uniform on ``(0, l2_max]`` with a model, else the
    measured points there (the trapezoid in ``d omega`` on their grid)."""
    if getattr(plant, "model", None) is not None:
        return np.linspace(0.0, 2 * np.pi * l2_max_hz, int(l2_points))[1:]  # omega = 0: 0
    w = in_band(plant.measurement, (0.0, l2_max_hz)).omega
    return w[w > 0]


def tune_law(plant, law, kp, order, *, ki_range, cutoff_range_hz, grid=(31, 31),
             l2_max_hz=10e3, l2_points=4000) -> LawTuning:
    """Minimise ``J_C(k_i, omega_c)`` (eq. 20): exhaustive grid, then Nelder-Mead.

    Parameters
    ----------
    plant : synth.plant.Plant or tuple of them
        Continuous.  With a model the stability constraint is on its closed-loop poles
        and the L2 norm on a uniform grid; a measured plant only (``model`` is ``None``):
        the stability constraint is :func:`rhp_count` on all its measured points and the
        L2 norm the trapezoid over its measured points up to ``l2_max_hz``.  A tuple (a
        model and the members of a family of measurements): the worst ``J_C`` over them,
        each one's stability constraint (``max_pole_real`` of the model).  A family known
        only by its data (:class:`~synth.measured.family.MeasuredFamily`) stands for its
        members: the worst ``J_C`` over them, each one's :func:`rhp_count` on all its
        measured points, and ``rhp_count`` the largest of theirs at the optimum.
    law : {"PI", "I"}
    kp : float
    order : int
        Filter order (2: eq. 17; 1: eq. 18).
    ki_range, cutoff_range_hz : (float, float)
        Grid box.
    grid : (int, int)
    l2_max_hz, l2_points : float, int
        The L2 norm is truncated to ``[0, 2 pi l2_max_hz]``, uniform grid (``l2_points``
        is not used on data).

    Returns
    -------
    LawTuning

    Notes
    -----
    Not convex.  The grid is the baseline (Fig. 9); Nelder-Mead on
    ``(k_i, omega_c)`` scaled by the grid optimum refines it.  The L2 norm is in
    the rad/s measure ``d omega``; its optimum is insensitive to the truncation
    above ~2 kHz (the integrand tends to 1 and its dependence on the parameters
    vanishes), see the task README section.
    """
    plants = tuple(plant) if isinstance(plant, tuple) else (plant,)
    # a family known only by its data: its members (each one's J_C and Nyquist count)
    plants = tuple(x for p in plants
                   for x in ((p,) if getattr(p, "model", None) is not None
                             else measurements_of(p) or (p,)))
    grids = [_l2_grid(p, l2_max_hz, l2_points) for p in plants]
    plant = plants[0]

    jcs = [_JC(p, law, kp, order, w) for p, w in zip(plants, grids, strict=True)]

    def cost(k, c):   # the worst J_C over the plants (one of them: its J_C)
        return max(jc(k, c) for jc in jcs)

    kis = np.linspace(*ki_range, int(grid[0]))
    wcs = 2 * np.pi * np.linspace(*cutoff_range_hz, int(grid[1]))
    surf = _worst([jc.surface(kis, wcs) for jc in jcs])
    i, j = np.unravel_index(int(np.argmin(surf)), surf.shape)
    k0, c0 = float(kis[i]), float(wcs[j])
    res = optimize.minimize(
        lambda x: cost(x[0] * k0, x[1] * c0), [1.0, 1.0],
        method="Nelder-Mead", options={"xatol": 1e-7, "fatol": 1e-12, "maxiter": 2000})
    ki, wc = float(res.x[0] * k0), float(res.x[1] * c0)
    jc = cost(ki, wc)
    if getattr(plant, "model", None) is not None:
        poles = closed_loop_poles(plant, law, kp, ki, order, wc)
        pole_real, count = float(np.max(poles.real)), None
    else:
        pole_real, count = None, max(rhp_count(p.measurement, law, kp, ki, order, wc)
                                     for p in plants)
    return LawTuning(ki=ki, omega_c_rad_s=wc, J_C=jc, grid_ki=k0, grid_omega_c_rad_s=c0,
                     grid_J_C=float(surf[i, j]), surface=surf, ki_axis=kis,
                     omega_c_axis_rad_s=wcs, max_pole_real=pole_real, rhp_count=count)
