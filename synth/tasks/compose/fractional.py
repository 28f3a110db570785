"""The LP FIR variable-fractional-delay filter F(z,d) (seed 000 eq. 2-4) inside a combined loop.

``F(z, d) = sum_{n=N1}^{N2} sum_{k=0}^{K} g(n, k) d^k z^-n``.  This module holds what the
``compose`` task needs beyond the ``vfd`` task's seed design: the response on an
``(omega, d)`` grid, the taps at one ``d``, and the *combined-loop* redesign
(:func:`design_combined`): the weighted least squares of seed 000 eq. (6)
toward ``A(omega) e^{-j omega d}`` with the small-gain condition of the loop the filter
is plugged into,

.. math::  |F(e^{j\\omega}, d)| \\, g(\\omega) \\le \\gamma \\quad \\forall\\, \\omega, d,

as a second-order-cone constraint, where ``g(omega) = |h - N_f Gamma| / |F|`` is the part of
the small-gain function that does not depend on ``F`` (for seed 000's loop
``g = |1 - k_c z^m L T|``, eq. 21; see :mod:`.certify`).  With ``D = Q_d R_d`` (QR) and
``G = H R_d^{-T}`` the objective is a small least squares in ``H`` (DESIGN.md: the literal
transcription with ``cond(D^T D) ~ 4.5e14`` fails in Clarabel).  The first solve is the
unconstrained WLS; then, round by round, the constraint is added at the worst ``d`` of every
frequency of the verification grid (8x in omega, 4x in d) where it is violated, until none
is (an active set: the final filter satisfies the constraint on the whole verification
grid, which is what the certificate checks).
"""

from __future__ import annotations

import time

import cvxpy as cp
import numpy as np
from scipy.linalg import solve_triangular

from ...harness.certify import refine_count
from ...solve import solve

__all__ = ["vfd_response", "vfd_taps", "desired", "design_combined", "d_grid"]


def vfd_taps(G, d: float) -> np.ndarray:
    """``f_n(d) = sum_k g(n, k) d^k`` for ``n = N1..N2`` (seed 000 eq. 3).

    Examples
    --------
    >>> vfd_taps(np.array([[0.0, 1.0], [1.0, -1.0]]), 0.25).tolist()   # 0.25 z + 0.75
    [0.25, 0.75]
    """
    G = np.asarray(G, dtype=float)
    return G @ (float(d) ** np.arange(G.shape[1]))


def vfd_response(G, n1: int, omega, d) -> np.ndarray:
    """``F(e^{j omega}, d)`` on a grid, shape ``(len(omega), len(d))`` (seed 000 eq. 4)."""
    G = np.asarray(G, dtype=float)
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    d = np.atleast_1d(np.asarray(d, dtype=float))
    n = np.arange(n1, n1 + G.shape[0])
    return np.exp(-1j * np.outer(omega, n)) @ G @ (d[None, :] ** np.arange(G.shape[1])[:, None])


def d_grid(s_d: int, factor: int = 1) -> np.ndarray:
    """``d_j = j / (factor S_d)``, ``j = 0..factor S_d`` (seed 000 Sec. II-A)."""
    return np.linspace(0.0, 1.0, refine_count(s_d + 1, factor))


def desired(omega, vfd) -> tuple[np.ndarray, np.ndarray]:
    """``(A(omega), W(omega))`` of the bands of ``vfd`` (edges as fractions of pi).

    ``"one"`` = 1, ``"zero"`` = 0, ``"cos2"`` = ``cos^2(omega/2)`` (the magnitude of seed
    000's ``q(z) = 0.25 z^-1 + 0.5 + 0.25 z``), or a constant; ``W`` carries the
    spectral factor of ``weight_exponent`` (see :class:`.spec.VFDSpec`).
    """
    omega = np.asarray(omega, dtype=float)
    band = np.searchsorted(np.asarray(vfd.band_edges) * np.pi, omega, side="right")
    a = np.zeros(omega.shape)
    for b, kind in enumerate(vfd.desired):
        sel = band == b
        if kind == "one":
            a[sel] = 1.0
        elif kind == "cos2":
            a[sel] = np.cos(omega[sel] / 2) ** 2
        elif kind == "zero":
            a[sel] = 0.0
        else:
            a[sel] = float(kind)
    w = np.asarray(vfd.weights, dtype=float)[band]
    p = getattr(vfd, "weight_exponent", 0.0)
    if p:
        w1 = np.pi / vfd.s_omega
        w = w * (w1 / np.maximum(omega, w1)) ** p
    return a, w


def _rows(e, qd, flat):
    """Complex rows ``kron(e_i, q_j)`` mapping vec(H) (C order) to ``F(omega_i, d_j)``."""
    i, j = np.divmod(flat, qd.shape[0])
    return (e[i][:, :, None] * qd[j][:, None, :]).reshape(flat.size, -1)


def design_combined(vfd, factor, *, solver: str = "CLARABEL", solver_options=None,
                    max_rounds: int = 12) -> dict:
    """WLS F(z,d) under the combined-loop small-gain constraint ``|F| factor <= bound``.

    Parameters
    ----------
    vfd : VFDSpec
        Length, ``N1``, ``K``, ``S_omega``, ``S_d``, bands and ``small_gain_bound``.
    factor : callable
        ``omega -> g(omega) >= 0``, the F-independent part of the small-gain function.
    solver, solver_options
        Passed to :func:`synth.solve.solve`.
    max_rounds : int
        Active-set rounds on the verification grid.

    Returns
    -------
    dict
        ``G`` (L x (K+1)), ``status``, ``objective`` (eq. 6 value), ``rounds``,
        ``converged`` (no violated point left), ``constrained_points``, ``worst`` (max of
        ``|F| g`` on the verification grid), ``seconds``.

    Examples
    --------
    >>> from synth.tasks.compose.spec import VFDSpec
    >>> v = VFDSpec("combined", 4, -1, 3, 16, 8, (0.5,), (1.0, 0.01), ("one", "zero"), 0.95)
    >>> out = design_combined(v, lambda w: np.ones_like(w))
    >>> out["status"], bool(out["worst"] <= 0.95 + 1e-6)
    ('optimal', True)
    """
    t0 = time.perf_counter()
    n = np.arange(vfd.n1, vfd.n1 + vfd.length)
    om = np.arange(vfd.s_omega + 1) * np.pi / vfd.s_omega
    d = d_grid(vfd.s_d)
    D = d[:, None] ** np.arange(vfd.k + 1)
    qd, rd = np.linalg.qr(D)
    a, w = desired(om, vfd)
    sw = np.sqrt(w)
    # objective: || sqrt(W) (E H - T Q_d) ||_F^2 + const, T_ij = A_i e^{-j w_i d_j}
    e = sw[:, None] * np.exp(-1j * np.outer(om, n))
    t = (sw * a)[:, None] * np.exp(-1j * np.outer(om, d))
    tq = t @ qd
    const = float(np.sum(np.abs(t) ** 2) - np.sum(np.abs(tq) ** 2))
    P = np.vstack([e.real, e.imag])
    rhs = np.vstack([tq.real, tq.imag])
    h = cp.Variable((vfd.length, vfd.k + 1))
    objective = cp.Minimize(cp.sum_squares(P @ h - rhs))
    # verification grid (8x omega, 4x d)
    omv = np.linspace(0.0, np.pi, refine_count(om.size))
    dv = d_grid(vfd.s_d, 4)
    qv = solve_triangular(rd, (dv[:, None] ** np.arange(vfd.k + 1)).T, trans="T").T
    ev = np.exp(-1j * np.outer(omv, n))

    def fabs(hm):
        return np.abs(ev @ hm @ qv.T).ravel()

    bound_v = np.repeat(vfd.small_gain_bound / np.maximum(np.asarray(factor(omv), float),
                                                          1e-12), dv.size)
    # round 0: the unconstrained optimum (the seed's WLS problem); then the violated points
    # of the verification grid, the worst d of each omega row per round (an active set)
    active = np.zeros(omv.size * dv.size, dtype=bool)
    rounds, status, res, hv, converged = 0, "optimal", None, None, False
    while True:
        cons = []
        if active.any():
            rows = _rows(ev, qv, np.flatnonzero(active))
            hv_ = cp.vec(h, order="C")
            cons = [cp.SOC(bound_v[active] * (1 - 1e-6),
                           cp.vstack([rows.real @ hv_, rows.imag @ hv_]), axis=0)]
        res = solve(cp.Problem(objective, cons), solver=solver, solver_options=solver_options,
                    context="compose F(z,d) under the combined small-gain constraint")
        status = res.status
        if not res.success:
            break
        hv = np.asarray(h.value)
        ratio = (fabs(hv) / bound_v).reshape(omv.size, dv.size)
        rounds += 1
        worst_d = np.argmax(ratio, axis=1)
        rows_bad = np.flatnonzero(ratio[np.arange(omv.size), worst_d] > 1 + 1e-9)
        converged = rows_bad.size == 0
        if converged or rounds >= max_rounds:
            break
        active[rows_bad * dv.size + worst_d[rows_bad]] = True
    out = {"status": status, "rounds": rounds, "converged": converged,
           "constrained_points": int(active.sum()),
           "seconds": time.perf_counter() - t0, "G": None, "objective": None, "worst": None}
    if res is not None and res.success:
        G = solve_triangular(rd, hv.T, lower=False).T
        fac = np.repeat(np.asarray(factor(omv), float), dv.size)
        out.update(G=G, objective=float(res.objective + const),
                   worst=float(np.max(fabs(hv) * fac)))
    return out
