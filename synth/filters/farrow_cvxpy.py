"""The Farrow filter ``F(z, d)`` designed in CVXPY: WLS or minimax, optionally bounded.

:func:`g_cvxpy` solves the WLS problem of :mod:`synth.filters.farrow` (Li et al. [1]_ eq.
6-16) in its QR-reduced form, plus what only the convex form gives: ``|F| <= b(omega)``
(a gain bound, or a small-gain condition such as [1]_ eq. (21) as a bound) enforced on the
verification grid by an exact active-set refinement, and the minimax (weighted Chebyshev)
objective by exchange.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from scipy.linalg import solve_triangular

from ..solve import hold_inaccuracy, solve
from ..solve.cache import cached
from .farrow import (
    VFDFilterSpec,
    design_grid,
    desired_magnitude,
    minimax_error,
    reduced_wls,
    verification_grids,
    wls_error,
)

__all__ = ["g_cvxpy", "CvxResult"]

#: Floor of the WLS objective's scale ``E_0`` (an exact fit would divide by zero).
_E0_FLOOR = 1e-300
#: An extra point closer than this (rad/sample) to a verification-grid point is that point.
_SAME_OMEGA = 1e-12
#: Relative slack by which the verification grid's bound must be as tight as an extra one.
_TIGHTER = 1e-9
#: A minimax error point joins the exchange when above ``t (1 + _MM_REL) + _MM_ABS``.
_MM_REL, _MM_ABS = 1e-7, 1e-12
#: The minimax exchange starts from every 5th design-grid point in omega and in d.
_MM_START = 5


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


@dataclass
class _Grid:
    """Points where ``|F(e^{j omega_i}, d_j)| <= bound_i`` may be imposed (``active``)."""

    omega: np.ndarray
    bound: np.ndarray       # shape (n, 1)
    cos: np.ndarray         # cos(omega n), shape (n, L)
    sin: np.ndarray
    active: np.ndarray      # (n, len(d)) bool: the points imposed so far


@dataclass
class _Minimax:
    """The weighted Chebyshev error on the design grid and its exchange's active set."""

    omega: np.ndarray
    sw: np.ndarray          # W^{1/2}(omega)
    mr: np.ndarray          # W^{1/2} cos(omega n), shape (n_omega, L)
    mi: np.ndarray          # -W^{1/2} sin(omega n)
    target: np.ndarray      # W^{1/2} A(omega) e^{-j omega d}
    t: cp.Variable          # the epigraph variable, the objective
    active: np.ndarray


def _rows(omega, n, q, iw, jd):
    c = np.cos(np.outer(omega[iw], n))
    s = np.sin(np.outer(omega[iw], n))
    qq = q[jd]
    return ((c[:, :, None] * qq[:, None, :]).reshape(iw.size, -1),
            -(s[:, :, None] * qq[:, None, :]).reshape(iw.size, -1))


def _local_max(v):
    """Where ``v`` has a local maximum along its first axis (end points included)."""
    lm = np.zeros(v.shape, bool)
    lm[1:-1] = (v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:])
    lm[0], lm[-1] = v[0] >= v[1], v[-1] >= v[-2]
    return lm


def _least_squares(spec: VFDFilterSpec):
    """``R_m``, ``c``, ``E_0``, ``Q_d``, ``R_d``: the WLS as ``||R_m vec(H) - c||^2 / E_0``.

    Least-squares rows in ``vec(H)`` (C order: ``H[n, k]``): the QR of ``kron(A, I)`` is
    ``kron(Q_a, I) kron(R_a, I)``, which reduces ``||A H - B||`` to ``L (K + 1)`` rows.
    """
    a, b, qd, rd, const = reduced_wls(spec)
    qa, ra = np.linalg.qr(a)
    rm = np.kron(ra, np.eye(spec.k + 1))
    c = (qa.T @ b).reshape(-1)
    const_ls = const + float(np.sum(b ** 2) - np.sum(c ** 2))
    return rm, c, max(const_ls, _E0_FLOOR), qd, rd


def _wls_reused(spec, rm, c, e0, rd, solver, solver_options, t_all) -> CvxResult:
    """The unconstrained reduced WLS, its problem re-used per ``(R_m, E_0)``
    (:func:`synth.solve.cache.cached`; ``c`` the parameter)."""
    def build():
        h = cp.Variable(rm.shape[1])
        cpar = cp.Parameter(c.size)
        return cp.Problem(cp.Minimize(cp.sum_squares(rm @ h - cpar) / e0)), h, cpar

    prob, h, cpar = cached(("farrow.wls", rm.tobytes(), e0), build)
    cpar.value = c
    res = solve(prob, solver=solver, solver_options=solver_options,
                context="vfd F(z,d) design")
    if not res.success:
        return CvxResult(None, res.status, None, time.perf_counter() - t_all,
                         res.solver_seconds or 0.0, 1, 0, None)
    G = solve_triangular(rd, h.value.reshape(spec.length, spec.k + 1).T, lower=False).T
    return CvxResult(G, res.status, wls_error(G, spec), time.perf_counter() - t_all,
                     res.solver_seconds or 0.0, 1, 0, None)


def _minimax(spec: VFDFilterSpec, n) -> _Minimax:
    """The exchange's data: the SOC epigraph is imposed where the error has local maxima
    above ``t``, re-solved until none is."""
    om, d = design_grid(spec)
    a_des, w = desired_magnitude(spec, om)
    sw = np.sqrt(w)
    mr = sw[:, None] * np.cos(np.outer(om, n))      # (n_omega, L)
    mi = -sw[:, None] * np.sin(np.outer(om, n))
    tgt = (sw * a_des)[:, None] * np.exp(-1j * np.outer(om, d))
    active = np.zeros((om.size, d.size), bool)
    active[::_MM_START, ::_MM_START] = True
    return _Minimax(om, sw, mr, mi, tgt, cp.Variable(), active)


def _minimax_constraint(mm: _Minimax, h, hv, n, qd, *, first: bool):
    """The epigraph ``W^{1/2} |F - H| <= t`` on the active set, after adding the local
    maxima of the error of ``hv`` above the last ``t``; ``(constraint, grew)``."""
    L, k1 = mm.mr.shape[1], qd.shape[1]
    hm = hv.reshape(L, k1)
    grew = False
    err = np.abs(mm.mr @ hm @ qd.T + 1j * (mm.mi @ hm @ qd.T) - mm.target)
    if not first:
        new = _local_max(err) & (err > float(mm.t.value) * (1 + _MM_REL) + _MM_ABS)
        grew = bool(np.any(new & ~mm.active))
        mm.active |= new
    iw, jd = np.nonzero(mm.active)
    ar, ai = _rows(mm.omega, n, qd, iw, jd)
    tgt = mm.target
    return cp.SOC(mm.t * np.ones(iw.size), cp.vstack(
        [mm.sw[iw, None] * ar @ h - tgt[iw, jd].real,
         mm.sw[iw, None] * ai @ h - tgt[iw, jd].imag]), axis=0), grew


def _constraint_grids(omv, n, n_d: int, bound, extra_points) -> list[_Grid]:
    """The verification grid (with ``bound``) first, then the extra points."""
    grids = []
    if bound is not None:
        grids.append((omv, np.asarray(bound(omv), dtype=float)))
    if extra_points is not None:
        we, be = (np.asarray(x, dtype=float) for x in extra_points)
        if bound is not None:
            # a point of the verification grid with a bound at least as tight implies the
            # extra one (repeating it leaves the conic problem degenerate)
            i = np.clip(np.searchsorted(omv, we), 0, omv.size - 1)
            same = np.isclose(omv[i], we, rtol=0.0, atol=_SAME_OMEGA) & (
                be >= grids[0][1][i] * (1 - _TIGHTER))
            we, be = we[~same], be[~same]
        grids.append((we, be))
    return [_Grid(w, b[:, None], np.cos(np.outer(w, n)), np.sin(np.outer(w, n)),
                  np.zeros((w.size, n_d), bool)) for w, b in grids]


def _bound_constraints(grids: list[_Grid], h, hv, n, qv, *, first: bool, tol: float,
                       measured_last: bool):
    """The SOCs ``|F| <= b`` on every grid's active set, after adding the violated local
    maxima of ``hv`` (while the worst violation exceeds ``tol``); ``(socs, grew, worst)``."""
    L, k1 = grids[0].cos.shape[1], qv.shape[1]
    hm = hv.reshape(L, k1)
    viol = [np.hypot(g.cos @ hm @ qv.T, g.sin @ hm @ qv.T) - g.bound for g in grids]
    viol_max = max(float(v.max()) for v in viol)
    socs, grew = [], False
    for k, (g, v) in enumerate(zip(grids, viol, strict=True)):
        lm = _local_max(v)
        if k == len(grids) - 1 and measured_last:
            # measured bounds are noisy in omega: local maxima in d as well
            lm &= _local_max(v.T).T
        new = lm & (v > 0) & (first or viol_max > tol)
        grew |= bool(np.any(new & ~g.active))
        g.active |= new
        iw, jd = np.nonzero(g.active)
        if iw.size:
            br, bi = _rows(g.omega, n, qv, iw, jd)
            socs.append(cp.SOC(g.bound[iw, 0], cp.vstack([br @ h, bi @ h]), axis=0))
    return socs, grew, viol_max


def _active_set(spec: VFDFilterSpec, h, obj, mm: _Minimax | None, hv, qd, rd, grids, *,
                measured_last: bool, solver, solver_options, tol, max_iterations, t_all
                ) -> CvxResult:
    """Solve, add the violated points, re-solve, until none is added (or too many rounds)."""
    n = np.arange(spec.n1, spec.n2 + 1)
    dv = verification_grids(spec)[1]
    qv = solve_triangular(rd, (dv[:, None] ** np.arange(spec.k + 1)).T, trans="T",
                          lower=False).T
    it, solver_s, viol_max, res = 0, 0.0, None, None
    while True:
        extra, grew = [], res is None
        if grids:
            extra, g_grew, viol_max = _bound_constraints(
                grids, h, hv, n, qv, first=res is None, tol=tol, measured_last=measured_last)
            grew |= g_grew
        if mm is not None:
            soc, m_grew = _minimax_constraint(mm, h, hv, n, qd, first=res is None)
            extra.append(soc)
            grew |= m_grew
        if not grew or it > max_iterations:
            break
        with hold_inaccuracy() as inaccurate:   # emitted for the last solve only, below
            res = solve(cp.Problem(cp.Minimize(obj), extra), solver=solver,
                        solver_options=solver_options,
                        context=f"vfd F(z,d) design, active-set solve {it + 1}")
        solver_s += res.solver_seconds or 0.0
        it += 1
        points = sum(int(g.active.sum()) for g in grids)
        if not res.success:
            return CvxResult(None, res.status, None, time.perf_counter() - t_all, solver_s, it,
                             points, viol_max)
        hv = h.value
    inaccurate.emit()   # the solve whose point is returned: one warning per design
    G = solve_triangular(rd, hv.reshape(spec.length, spec.k + 1).T, lower=False).T
    value = wls_error(G, spec) if mm is None else minimax_error(G, spec)
    return CvxResult(G, res.status, value, time.perf_counter() - t_all, solver_s, it,
                     sum(int(g.active.sum()) for g in grids), viol_max)


def g_cvxpy(spec: VFDFilterSpec, *, solver: str = "CLARABEL", solver_options=None,
            objective: str = "wls", bound=None, extra_points=None, tol: float = 1e-7,
            max_iterations: int = 30) -> CvxResult:
    """WLS or minimax design of ``G`` in CVXPY, optionally with ``|F| <= bound(omega)``.

    Parameters
    ----------
    spec : synth.filters.farrow.VFDFilterSpec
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
        The worst violation on the constraint points at which the refinement stops.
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

    Examples
    --------
    >>> from synth.filters.farrow import g_closed_form
    >>> fs = VFDFilterSpec(4, -1, 2, 16, 4, (0.5,), (1.0, 0.01), ("unity", "zero"))
    >>> res = g_cvxpy(fs)
    >>> res.status, bool(abs(res.objective / wls_error(g_closed_form(fs), fs) - 1) < 1e-6)
    ('optimal', True)
    """
    t_all = time.perf_counter()
    rm, c, e0, qd, rd = _least_squares(spec)
    if objective == "wls" and bound is None and extra_points is None:
        return _wls_reused(spec, rm, c, e0, rd, solver, solver_options, t_all)
    h_ls = solve_triangular(rm, c)  # the start of the active-set refinement
    h = cp.Variable(spec.length * (spec.k + 1))
    n = np.arange(spec.n1, spec.n2 + 1)
    if objective == "wls":
        obj, mm = cp.sum_squares(rm @ h - c) / e0, None
    elif objective == "minimax":
        mm = _minimax(spec, n)
        obj = mm.t
    else:
        raise ValueError(f"objective: expected 'wls' or 'minimax', got {objective!r}")
    omv, dv = verification_grids(spec)
    grids = _constraint_grids(omv, n, dv.size, bound, extra_points)
    return _active_set(spec, h, obj, mm, h_ls, qd, rd, grids,
                       measured_last=extra_points is not None, solver=solver,
                       solver_options=solver_options, tol=tol, max_iterations=max_iterations,
                       t_all=t_all)
