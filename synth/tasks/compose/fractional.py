"""F(z,d) of seed 000 (eq. 2-4) inside a combined loop: an adapter over the ``vfd`` task.

The response, taps and designs of ``F(z, d) = sum_n sum_k g(n, k) d^k z^-n`` are the
``vfd`` task's (:mod:`synth.tasks.vfd.wls`); this module only maps the ``compose`` problem
file's parameters onto them and adds the *combined-loop* constraint: the WLS of seed 000
eq. (6) toward ``A(omega) e^{-j omega d}`` subject to

.. math::  |F(e^{j\\omega}, d)| \\, g(\\omega) \\le \\gamma \\quad \\forall\\, \\omega, d,

where ``g(omega)`` is the F-independent part of the small-gain function of the loop the
filter is plugged into (for seed 000's loop ``g = |1 - k_c z^m L T|``, eq. 21; with the FIR
inverse of seed 004 as ``L`` it is ``~0.02`` instead of up to ``~0.9`` -- :mod:`.certify`).
That is :func:`synth.tasks.vfd.wls.g_cvxpy` with the bound ``b(omega) = gamma / g(omega)``,
enforced on the verification grid (8x in omega, 4x in d) by its active set.

``weight_exponent = p`` multiplies the band weights by ``(omega_1 / max(omega, omega_1))^p``
(``omega_1 = pi/S_omega``), passed to the ``vfd`` task as one band per design-grid point
(the weights are only ever evaluated on that grid, so this is exact).
"""

from __future__ import annotations

import numpy as np

from ..vfd.spec import VFDFilterSpec
from ..vfd.wls import D_FACTOR, g_closed_form, g_cvxpy, verification_grids, vfd_response, vfd_taps

__all__ = ["filter_spec", "design_combined", "design_wls", "d_grid", "vfd_response",
           "vfd_taps"]

_DESIRED = {"one": "unity", "cos2": "q", "zero": "zero"}


def filter_spec(v) -> VFDFilterSpec:
    """The ``vfd`` task's :class:`~synth.tasks.vfd.spec.VFDFilterSpec` of a compose ``CombinedDelaySpec``.

    Examples
    --------
    >>> from synth.tasks.compose.spec import CombinedDelaySpec
    >>> v = CombinedDelaySpec("combined", 6, -1, 4, 8, 4, (0.5,), (1.0, 0.0), ("one", "zero"), 0.95, 4.0)
    >>> fs = filter_spec(v)
    >>> len(fs.band_edges), fs.weights[0], round(fs.weights[3], 6), fs.desired[:2]
    (8, 1.0, 0.012346, ('unity', 'unity'))
    """
    desired = tuple(_DESIRED.get(x, x) if isinstance(x, str) else float(x) for x in v.desired)
    edges, weights = tuple(v.band_edges), tuple(float(w) for w in v.weights)
    p = getattr(v, "weight_exponent", 0.0)
    if p:
        om = np.arange(v.s_omega + 1) * np.pi / v.s_omega
        band = np.searchsorted(np.asarray(edges) - 1e-12, om / np.pi, side="right")
        w1 = np.pi / v.s_omega
        w = np.asarray(weights)[band] * (w1 / np.maximum(om, w1)) ** p
        # one band per grid point: edges half-way between the points
        edges = tuple(((np.arange(v.s_omega) + 0.5) / v.s_omega).tolist())
        desired = tuple(desired[b] for b in band)
        weights = tuple(w.tolist())
    return VFDFilterSpec(length=v.length, n1=v.n1, k=v.k, s_omega=v.s_omega, s_d=v.s_d,
                      band_edges=edges, weights=weights, desired=desired)


def d_grid(s_d: int, factor: int = D_FACTOR) -> np.ndarray:
    """``d`` of the verification grid, ``factor`` x denser than ``d_j = j/S_d``."""
    return np.linspace(0.0, 1.0, factor * s_d + 1)


def design_wls(v) -> np.ndarray:
    """``G`` of seed 000 eq. (6)-(16) (the ``vfd`` task's QR closed form)."""
    return g_closed_form(filter_spec(v))


def design_combined(v, factor, *, solver: str = "CLARABEL", solver_options=None) -> dict:
    """WLS F(z,d) under the combined-loop small-gain constraint ``|F| g <= bound``.

    Parameters
    ----------
    v : CombinedDelaySpec
        Length, ``N1``, ``K``, ``S_omega``, ``S_d``, bands and ``small_gain_bound``.
    factor : callable
        ``omega -> g(omega) >= 0``, the F-independent part of the small-gain function.
    solver, solver_options
        Passed to :func:`synth.solve.solve` (through the ``vfd`` task).

    Returns
    -------
    dict
        ``G`` (``L x (K+1)``, None unless solved), ``status``, ``objective`` (eq. 6 value),
        ``rounds``, ``converged`` (violation <= 1e-7 on the verification grid),
        ``constrained_points``, ``worst`` (max of ``|F| g`` there), ``seconds``.

    Examples
    --------
    >>> from synth.tasks.compose.spec import CombinedDelaySpec
    >>> v = CombinedDelaySpec("combined", 4, -1, 3, 16, 8, (0.5,), (1.0, 0.01), ("one", "zero"), 0.95)
    >>> out = design_combined(v, lambda w: np.ones_like(w))
    >>> out["status"], bool(out["worst"] <= 0.95 + 1e-6)
    ('optimal', True)
    """
    fs = filter_spec(v)
    gamma = v.small_gain_bound
    res = g_cvxpy(fs, solver=solver, solver_options=solver_options,
                  bound=lambda w: gamma / np.maximum(np.asarray(factor(w), float), 1e-12))
    out = {"status": res.status, "rounds": res.iterations, "objective": res.objective,
           "constrained_points": res.constraint_points, "seconds": res.seconds,
           "converged": res.max_violation is not None and res.max_violation <= 1e-7,
           "G": res.G, "worst": None}
    if res.G is not None:
        omv, dv = verification_grids(fs)
        f = np.abs(vfd_response(res.G, v.n1, omv, dv))
        out["worst"] = float(np.max(f * np.asarray(factor(omv), float)[:, None]))
    return out
