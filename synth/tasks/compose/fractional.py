"""F(z,d) of Li et al. [1]_ (eq. 2-4) inside a combined loop: an adapter over the ``vfd`` task.

The specification, response, taps and designs of ``F(z, d) = sum_n sum_k g(n, k) d^k z^-n``
are the ``vfd`` task's (:class:`~synth.tasks.vfd.spec.VFDFilterSpec`,
:mod:`synth.tasks.vfd.wls`); this module adds what the combined loop needs:

* the *combined-loop* constraint: the design of Li et al. [1]_ eq. (6) toward
  ``A(omega) e^{-j omega d}`` subject to

  .. math::  |F(e^{j\\omega}, d)| \\, g(\\omega) \\le \\gamma \\quad \\forall\\, \\omega, d,

  where ``g(omega)`` is the F-independent part of the small-gain function of the loop the
  filter is plugged into (for Li et al. [1]_'s loop ``g = |1 - k_c z^m L T|``, eq. 21; with
  the FIR inverse of Omidbeike et al. [4]_ as ``L`` it is ``~0.02`` instead of up to ``~0.9`` --
  :mod:`.certify`).  That is :func:`synth.tasks.vfd.wls.g_cvxpy` with the bound
  ``b(omega) = min(gamma / g(omega), max_gain)``, enforced on the verification grid (8x in
  omega, 4x in d) by its active set;
* ``weight_exponent = p``, which multiplies the band weights by ``(omega_1 / max(omega,
  omega_1))^p`` (``omega_1 = pi/S_omega``), passed to the ``vfd`` task as one band per
  design-grid point (the weights are only ever evaluated on that grid, so this is exact).

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
.. [4] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ...filters.farrow import (
    D_FACTOR,
    VFDFilterSpec,
    g_closed_form,
    verification_grids,
    vfd_response,
    vfd_taps,
)
from ...filters.farrow_cvxpy import g_cvxpy

__all__ = ["CombinedDelaySpec", "weighted_filter_spec", "design_combined", "design_wls",
           "d_grid", "vfd_response", "vfd_taps"]


@dataclass(frozen=True)
class CombinedDelaySpec:
    """F(z,d) of a compose scheme: the ``vfd`` task's filter and compose's extras.

    Attributes
    ----------
    filter : VFDFilterSpec
        Read by :func:`synth.tasks.vfd.spec.parse_filter` (``length, n1, K, s_omega, s_d,
        band_edges, weights, desired, objective, max_gain``).
    design : {"wls", "combined"}
        ``"wls"``: Li et al. [1]_ eq. (6)-(16) by QR (the ``vfd`` task's closed form);
        ``"combined"``: the same objective with the combined loop's small-gain condition
        ``|F| g <= small_gain_bound`` as a constraint (a CVXPY problem).
    small_gain_bound : float
        ``gamma`` of the combined-loop constraint.
    weight_exponent : float
        ``p`` of the weight ``(omega_1 / max(omega, omega_1))^p``: ``p = 4`` weights the
        fractional-delay error like the squared harmonic amplitudes of a triangle
        (``a_k ~ 1/k^2``), i.e. like its share of ``e_rms``.

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
       nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
       delay filter", IEEE/ASME Transactions on Mechatronics.
    """

    filter: VFDFilterSpec
    design: str = "wls"
    small_gain_bound: float = 0.95
    weight_exponent: float = 0.0


def weighted_filter_spec(v: CombinedDelaySpec) -> VFDFilterSpec:
    """The ``vfd`` filter specification with ``weight_exponent`` applied (``v.filter`` if 0).

    Parameters
    ----------
    v : CombinedDelaySpec

    Examples
    --------
    >>> fs = VFDFilterSpec(6, -1, 4, 8, 4, (0.5,), (1.0, 2.0), ("unity", "zero"))
    >>> w = weighted_filter_spec(CombinedDelaySpec(fs, "combined", 0.95, 4.0))
    >>> len(w.band_edges), w.weights[0], round(w.weights[3], 6), w.desired[:2]
    (8, 1.0, 0.012346, ('unity', 'unity'))
    """
    f, p = v.filter, v.weight_exponent
    if not p:
        return f
    om = np.arange(f.s_omega + 1) * np.pi / f.s_omega
    band = np.searchsorted(np.asarray(f.band_edges) - 1e-12, om / np.pi, side="right")
    w1 = np.pi / f.s_omega
    w = np.asarray(f.weights, float)[band] * (w1 / np.maximum(om, w1)) ** p
    # one band per grid point: edges half-way between the points
    edges = tuple(((np.arange(f.s_omega) + 0.5) / f.s_omega).tolist())
    return replace(f, band_edges=edges, weights=tuple(w.tolist()),
                   desired=tuple(f.desired[b] for b in band))


def d_grid(s_d: int, factor: int = D_FACTOR) -> np.ndarray:
    """``d`` of the verification grid, ``factor`` x denser than ``d_j = j/S_d``.

    Parameters
    ----------
    s_d : int
        ``S_d``.
    factor : int
        Density relative to ``d_j = j/S_d``.
    """
    return np.linspace(0.0, 1.0, factor * s_d + 1)


def design_wls(v: CombinedDelaySpec) -> np.ndarray:
    """``G`` of Li et al. [1]_ eq. (6)-(16) (the ``vfd`` task's QR closed form).

    Parameters
    ----------
    v : CombinedDelaySpec

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
       nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
       delay filter", IEEE/ASME Transactions on Mechatronics.
    """
    return g_closed_form(weighted_filter_spec(v))


def design_combined(v: CombinedDelaySpec, factor, *, solver: str = "CLARABEL",
                    solver_options=None) -> dict:
    """F(z,d) under the combined-loop small-gain constraint ``|F| g <= bound``.

    Parameters
    ----------
    v : CombinedDelaySpec
        The filter (its ``objective`` and ``max_gain`` are honoured) and
        ``small_gain_bound``.
    factor : callable
        ``omega -> g(omega) >= 0``, the F-independent part of the small-gain function.
    solver, solver_options
        Passed to :func:`synth.solve.solve` (through the ``vfd`` task).

    Returns
    -------
    dict
        ``G`` (``L x (K+1)``, None unless solved), ``status``, ``objective`` (eq. 6 value,
        or the minimax error), ``rounds``, ``converged`` (violation <= 1e-7 on the
        verification grid), ``constrained_points``, ``worst`` (max of ``|F| g`` there),
        ``seconds``.

    Examples
    --------
    >>> fs = VFDFilterSpec(4, -1, 3, 16, 8, (0.5,), (1.0, 0.01), ("unity", "zero"))
    >>> out = design_combined(CombinedDelaySpec(fs, "combined", 0.95), lambda w: np.ones_like(w))
    >>> out["status"], bool(out["worst"] <= 0.95 + 1e-6)
    ('optimal', True)
    """
    fs = weighted_filter_spec(v)
    gamma, cap = v.small_gain_bound, v.filter.max_gain

    def bound(w):
        b = gamma / np.maximum(np.asarray(factor(w), float), 1e-12)
        return b if cap is None else np.minimum(b, cap)

    res = g_cvxpy(fs, solver=solver, solver_options=solver_options,
                  objective=v.filter.objective, bound=bound)
    out = {"status": res.status, "rounds": res.iterations, "objective": res.objective,
           "constrained_points": res.constraint_points, "seconds": res.seconds,
           "converged": res.max_violation is not None and res.max_violation <= 1e-7,
           "G": res.G, "worst": None}
    if res.G is not None:
        omv, dv = verification_grids(fs)
        f = np.abs(vfd_response(res.G, v.filter.n1, omv, dv))
        out["worst"] = float(np.max(f * np.asarray(factor(omv), float)[:, None]))
    return out
