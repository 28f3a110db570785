"""The LP FIR variable-fractional-delay filter ``F(z, d)`` (seed 000 eq. 1-16) and its designs.

``F(z, d) = sum_{n=N1}^{N2} sum_{k=0}^{K} g(n, k) d^k z^-n`` approximates
``H(omega, d) = A(omega) e^{-j omega d}`` on ``omega_i = i pi/S_omega``, ``d_j = j/S_d``.
With ``R, I, P, Q`` of eq. (9-12) and ``D = [d_j^k]`` the weighted least-squares error is
(eq. 13-14)

.. math::  E(G) = \\|R - P G D^T\\|_F^2 + \\|I - Q G D^T\\|_F^2 .

Three solutions of the same problem:

* :func:`g_paper` -- eq. (16) as printed, with the explicit inverses of ``P^T P + Q^T Q``
  and ``D^T D`` (``cond(D^T D) ~ 4.5e14`` for K = 10, S_d = 100: it lands above the optimum);
* :func:`g_closed_form` -- QR of ``D = Q_d R_d``: with ``H = G R_d^T`` the problem splits
  into ``min ||[P; Q] H - [R; I] Q_d||`` (lstsq), then ``G = H R_d^{-T}`` (triangular solve);
* :func:`g_cvxpy` -- the same reduced objective in CVXPY, plus what only the convex form
  gives: ``|F| <= b(omega)`` (``max_gain``, or the small-gain condition (21) as a bound)
  enforced on the verification grid by an exact active-set refinement, and the minimax
  (weighted Chebyshev) objective.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from scipy.linalg import solve_triangular

from ...harness.certify import refine_count
from ...problem_cache import cached
from ...solve import hold_inaccuracy, solve
from .spec import VFDFilterSpec

__all__ = ["design_grid", "verification_grids", "desired_magnitude", "wls_matrices",
           "wls_error", "minimax_error", "g_paper", "g_closed_form", "g_cvxpy", "vfd_taps",
           "vfd_response", "CvxResult", "D_FACTOR"]

#: Verification grid density in d (the omega factor is the harness's DENSITY = 8).
D_FACTOR = 4


def design_grid(spec: VFDFilterSpec) -> tuple[np.ndarray, np.ndarray]:
    """``omega_i = i pi / S_omega`` and ``d_j = j / S_d`` (seed 000 eq. 6)."""
    return (np.arange(spec.s_omega + 1) * np.pi / spec.s_omega,
            np.arange(spec.s_d + 1) / spec.s_d)


def verification_grids(spec: VFDFilterSpec) -> tuple[np.ndarray, np.ndarray]:
    """8x denser in omega and 4x in d than :func:`design_grid` (same end points)."""
    return (np.linspace(0.0, np.pi, refine_count(spec.s_omega + 1)),
            np.linspace(0.0, 1.0, refine_count(spec.s_d + 1, D_FACTOR)))


def desired_magnitude(spec: VFDFilterSpec, omega) -> tuple[np.ndarray, np.ndarray]:
    """``A(omega)`` and ``W(omega)`` per band (Sec. II-D).

    A band is ``[edge_{b-1}, edge_b)`` in fractions of ``pi`` (the last one closed).
    ``"q"`` is ``|q(e^{j omega})| = cos^2(omega/2)`` of ``q(z) = 0.25 z^-1 + 0.5 + 0.25 z``.

    Examples
    --------
    >>> from synth.tasks.vfd.spec import VFDFilterSpec
    >>> s = VFDFilterSpec(6, -1, 10, 100, 100, (0.32, 0.99), (1e4, 1.0, 2500.0),
    ...                ("unity", "q", "zero"))
    >>> a, w = desired_magnitude(s, np.pi * np.array([0.0, 0.5, 1.0]))
    >>> a.round(6).tolist(), w.tolist()
    ([1.0, 0.5, 0.0], [10000.0, 1.0, 2500.0])
    """
    omega = np.asarray(omega, dtype=float)
    band = np.searchsorted(np.asarray(spec.band_edges) - 1e-12, omega / np.pi, side="right")
    a = np.empty(omega.shape)
    for b, kind in enumerate(spec.desired):
        m = band == b
        if kind == "unity":
            a[m] = 1.0
        elif kind == "zero":
            a[m] = 0.0
        elif kind == "q":
            a[m] = np.cos(omega[m] / 2) ** 2
        else:
            a[m] = float(kind)
    return a, np.asarray(spec.weights, dtype=float)[band]


def wls_matrices(spec: VFDFilterSpec):
    """``R, I, P, Q, D`` of seed 000 eq. (9-12)."""
    om, d = design_grid(spec)
    a, w = desired_magnitude(spec, om)
    sw = np.sqrt(w)
    n = np.arange(spec.n1, spec.n2 + 1)
    R = (sw * a)[:, None] * np.cos(np.outer(om, d))
    I = (sw * a)[:, None] * np.sin(np.outer(om, d))  # noqa: E741 (the seed's name)
    P = sw[:, None] * np.cos(np.outer(om, n))
    Q = sw[:, None] * np.sin(np.outer(om, n))
    D = d[:, None] ** np.arange(spec.k + 1)
    return R, I, P, Q, D


def vfd_taps(G, d: float) -> np.ndarray:
    """``f_n(d) = sum_k g(n, k) d^k``, ``n = N1..N2`` (seed 000 eq. 3).

    Examples
    --------
    >>> vfd_taps(np.array([[0.0, 1.0], [1.0, -1.0]]), 0.25).tolist()   # 0.25 z + 0.75
    [0.25, 0.75]
    """
    G = np.asarray(G, dtype=float)
    return G @ (float(d) ** np.arange(G.shape[1]))


def vfd_response(G, n1: int, omega, d) -> np.ndarray:
    """``F(e^{j omega}, d)`` on a grid, shape ``(len(omega), len(d))`` (seed 000 eq. 4).

    Examples
    --------
    >>> G = np.array([[0.0, 1.0], [1.0, -1.0]])          # F = d z + (1 - d): linear interp.
    >>> bool(np.allclose(vfd_response(G, -1, [0.0], [0.3]), 1.0))
    True
    """
    G = np.asarray(G, dtype=float)
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    d = np.atleast_1d(np.asarray(d, dtype=float))
    n = np.arange(n1, n1 + G.shape[0])
    return np.exp(-1j * np.outer(omega, n)) @ G @ (d[None, :] ** np.arange(G.shape[1])[:, None])


def _errors(G, spec: VFDFilterSpec) -> np.ndarray:
    om, d = design_grid(spec)
    a, w = desired_magnitude(spec, om)
    h = a[:, None] * np.exp(-1j * np.outer(om, d))
    return np.sqrt(w)[:, None] * (vfd_response(G, spec.n1, om, d) - h)


def wls_error(G, spec: VFDFilterSpec) -> float:
    """``E(G)`` of seed 000 eq. (6), evaluated from ``F`` directly on the design grid."""
    return float(np.sum(np.abs(_errors(G, spec)) ** 2))


def minimax_error(G, spec: VFDFilterSpec) -> float:
    """``max_{i,j} W^{1/2}(omega_i) |F(e^{j omega_i}, d_j) - H(omega_i, d_j)|``."""
    return float(np.max(np.abs(_errors(G, spec))))


def g_paper(spec: VFDFilterSpec) -> np.ndarray:
    """Eq. (16) exactly as printed: ``(P^T P + Q^T Q)^-1 (P^T R + Q^T I) D (D^T D)^-1``."""
    R, I, P, Q, D = wls_matrices(spec)  # noqa: E741
    return np.linalg.inv(P.T @ P + Q.T @ Q) @ (P.T @ R + Q.T @ I) @ D @ np.linalg.inv(D.T @ D)


def _reduced(spec: VFDFilterSpec):
    """``[P; Q]``, ``[R; I] Q_d``, ``Q_d``, ``R_d`` and ``||[R; I](1 - Q_d Q_d^T)||^2``."""
    R, I, P, Q, D = wls_matrices(spec)  # noqa: E741
    qd, rd = np.linalg.qr(D)
    a = np.vstack([P, Q])
    rhs = np.vstack([R, I])
    b = rhs @ qd
    const = float(np.sum(rhs ** 2) - np.sum(b ** 2))
    return a, b, qd, rd, const


def g_closed_form(spec: VFDFilterSpec) -> np.ndarray:
    """The WLS optimum by QR of ``D`` and least squares (numerically sound form of eq. 16)."""
    a, b, _, rd, _ = _reduced(spec)
    h = np.linalg.lstsq(a, b, rcond=None)[0]
    return solve_triangular(rd, h.T, lower=False).T


@dataclass
class CvxResult:
    """Outcome of :func:`g_cvxpy`: ``G`` (None unless solved), status, objective, timing."""

    G: np.ndarray | None
    status: str
    objective: float | None
    seconds: float
    solver_seconds: float
    iterations: int
    constraint_points: int
    max_violation: float | None


def _rows(omega, n, q, iw, jd):
    c = np.cos(np.outer(omega[iw], n))
    s = np.sin(np.outer(omega[iw], n))
    qq = q[jd]
    return ((c[:, :, None] * qq[:, None, :]).reshape(iw.size, -1),
            -(s[:, :, None] * qq[:, None, :]).reshape(iw.size, -1))


def _wls_reused(spec, rm, c, e0, rd, solver, solver_options, t_all) -> CvxResult:
    """The unconstrained reduced WLS, its problem re-used per ``(R_m, E_0)``
    (:func:`synth.problem_cache.cached`; ``c`` the parameter)."""
    def build():
        h = cp.Variable(rm.shape[1])
        cpar = cp.Parameter(c.size)
        return cp.Problem(cp.Minimize(cp.sum_squares(rm @ h - cpar) / e0)), h, cpar

    prob, h, cpar = cached(("vfd.wls", rm.tobytes(), e0), build)
    cpar.value = c
    res = solve(prob, solver=solver, solver_options=solver_options,
                context="vfd F(z,d) design")
    if not res.success:
        return CvxResult(None, res.status, None, time.perf_counter() - t_all,
                         res.solver_seconds or 0.0, 1, 0, None)
    G = solve_triangular(rd, h.value.reshape(spec.length, spec.k + 1).T, lower=False).T
    return CvxResult(G, res.status, wls_error(G, spec), time.perf_counter() - t_all,
                     res.solver_seconds or 0.0, 1, 0, None)


def g_cvxpy(spec: VFDFilterSpec, *, solver: str = "CLARABEL", solver_options=None,
            objective: str = "wls", bound=None, extra_points=None, tol: float = 1e-7,
            max_iterations: int = 30) -> CvxResult:
    """WLS or minimax design of ``G`` in CVXPY, optionally with ``|F| <= bound(omega)``.

    Parameters
    ----------
    spec : VFDFilterSpec
    solver, solver_options
        Passed to :func:`synth.solve.solve`.
    objective : {"wls", "minimax"}
    bound : callable, optional
        ``omega -> b(omega)``; the constraint ``|F(e^{j omega}, d)| <= b(omega)`` is imposed
        at the verification-grid points where it is violated (local maxima in omega for each
        d), re-solved until the worst violation is ``<= tol`` (an exact active-set refinement
        on the grid the certificate uses).
    extra_points : tuple (omega, b), optional
        More constraint points besides the verification grid: ``|F(e^{j omega_i}, d)| <= b_i``
        for every ``d`` of the verification grid (measured frequencies, where the bound
        comes from the loop closed on data), refined in the same way.
    tol : float
    max_iterations : int

    Returns
    -------
    CvxResult

    Notes
    -----
    With ``D = Q_d R_d`` and ``H = G R_d^T``, ``F(e^{j omega}, d) = e(omega)^T H q(d)`` with
    ``q(d) = R_d^{-T} [d^k]`` (the rows of ``Q_d`` on the design grid), and eq. (13-14)
    become ``||P H - R Q_d||^2 + ||Q H - I Q_d||^2 + const`` (docs/design-notes.md): 66 unknowns,
    solved to ``optimal`` by Clarabel where the literal ``sum_squares(R - P @ G @ D.T)`` fails.
    """
    t_all = time.perf_counter()
    a, b, qd, rd, const = _reduced(spec)
    L, k1 = spec.length, spec.k + 1
    n = np.arange(spec.n1, spec.n2 + 1)
    # least-squares rows in vec(H) (C order: H[n, k])
    # QR of kron(A, I) is kron(Q_a, I) kron(R_a, I): reduce ||A H - B|| to 66 rows directly
    qa, ra = np.linalg.qr(a)
    rm = np.kron(ra, np.eye(k1))
    c = (qa.T @ b).reshape(-1)
    const_ls = const + float(np.sum(b ** 2) - np.sum(c ** 2))
    e0 = max(const_ls, 1e-300)
    if objective == "wls" and bound is None and extra_points is None:
        return _wls_reused(spec, rm, c, e0, rd, solver, solver_options, t_all)
    h_ls = solve_triangular(rm, c)  # the start of the active-set refinement
    h = cp.Variable(L * k1)
    cons = []
    if objective == "wls":
        obj = cp.sum_squares(rm @ h - c) / e0
    elif objective == "minimax":
        # weighted Chebyshev error on the design grid, by exchange: the SOC epigraph is
        # imposed where the error has local maxima above t, re-solved until none is
        om, d = design_grid(spec)
        a_des, w = desired_magnitude(spec, om)
        sw = np.sqrt(w)
        mr = sw[:, None] * np.cos(np.outer(om, n))      # (n_omega, L)
        mi = -sw[:, None] * np.sin(np.outer(om, n))
        tgt = (sw * a_des)[:, None] * np.exp(-1j * np.outer(om, d))
        t = cp.Variable()
        obj = t
        mm_active = np.zeros((om.size, d.size), bool)
        mm_active[::5, ::5] = True
    else:
        raise ValueError(f"objective: expected 'wls' or 'minimax', got {objective!r}")
    omv, dv = verification_grids(spec)
    qv = solve_triangular(rd, (dv[:, None] ** np.arange(k1)).T, trans="T", lower=False).T

    def local_max(v):
        lm = np.zeros(v.shape, bool)
        lm[1:-1] = (v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:])
        lm[0], lm[-1] = v[0] >= v[1], v[-1] >= v[-2]
        return lm

    # constraint grids: (omega, bound per omega, cos, sin, active set), the verification
    # grid first, then the extra points
    grids = []
    if bound is not None:
        grids.append((omv, np.asarray(bound(omv), dtype=float)))
    if extra_points is not None:
        we, be = (np.asarray(x, dtype=float) for x in extra_points)
        if bound is not None:
            # a point of the verification grid with a bound at least as tight implies the
            # extra one (repeating it leaves the conic problem degenerate)
            i = np.clip(np.searchsorted(omv, we), 0, omv.size - 1)
            same = np.isclose(omv[i], we, rtol=0.0, atol=1e-12) & (
                be >= grids[0][1][i] * (1 - 1e-9))
            we, be = we[~same], be[~same]
        grids.append((we, be))
    grids = [(w, b[:, None], np.cos(np.outer(w, n)), np.sin(np.outer(w, n)),
              np.zeros((w.size, dv.size), bool)) for w, b in grids]

    def fabs(hv, c, s):
        hm = hv.reshape(L, k1)
        return np.hypot(c @ hm @ qv.T, s @ hm @ qv.T)

    hv = h_ls
    it, solver_s, viol_max, res = 0, 0.0, None, None
    while True:
        extra, grew = [], res is None
        if grids:
            viol = [fabs(hv, c, s) - b for _, b, c, s, _ in grids]
            viol_max = max(float(v.max()) for v in viol)
        for g, ((w, b, _, _, active), v) in enumerate(zip(grids, viol if grids else [],
                                                          strict=True)):
            lm = local_max(v)
            if g == len(grids) - 1 and extra_points is not None:
                # measured bounds are noisy in omega: local maxima in d as well
                lm &= local_max(v.T).T
            new = lm & (v > 0) & (res is None or viol_max > tol)
            grew |= bool(np.any(new & ~active))
            active |= new
            iw, jd = np.nonzero(active)
            if iw.size:
                br, bi = _rows(w, n, qv, iw, jd)
                extra.append(cp.SOC(b[iw, 0], cp.vstack([br @ h, bi @ h]), axis=0))
        if objective == "minimax":
            hm = hv.reshape(L, k1)
            err = np.abs(mr @ hm @ qd.T + 1j * (mi @ hm @ qd.T) - tgt)
            if res is not None:
                new = local_max(err) & (err > float(t.value) * (1 + 1e-7) + 1e-12)
                grew |= bool(np.any(new & ~mm_active))
                mm_active |= new
            iw, jd = np.nonzero(mm_active)
            ar, ai = _rows(om, n, qd, iw, jd)
            extra.append(cp.SOC(t * np.ones(iw.size), cp.vstack(
                [sw[iw, None] * ar @ h - tgt[iw, jd].real,
                 sw[iw, None] * ai @ h - tgt[iw, jd].imag]), axis=0))
        if not grew or it > max_iterations:
            break
        with hold_inaccuracy() as inaccurate:   # emitted for the last solve only, below
            res = solve(cp.Problem(cp.Minimize(obj), cons + extra), solver=solver,
                        solver_options=solver_options,
                        context=f"vfd F(z,d) design, active-set solve {it + 1}")
        solver_s += res.solver_seconds or 0.0
        it += 1
        if not res.success:
            return CvxResult(None, res.status, None, time.perf_counter() - t_all, solver_s, it,
                             sum(int(g[4].sum()) for g in grids), viol_max)
        hv = h.value
    inaccurate.emit()   # the solve whose point is returned: one warning per design
    G = solve_triangular(rd, hv.reshape(L, k1).T, lower=False).T
    value = wls_error(G, spec) if objective == "wls" else minimax_error(G, spec)
    return CvxResult(G, res.status, value, time.perf_counter() - t_all, solver_s, it,
                     sum(int(g[4].sum()) for g in grids), viol_max)
