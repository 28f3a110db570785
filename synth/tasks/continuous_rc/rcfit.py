"""The RC filters of Eielsen et al. [1]_ (Sec. 3.1, 4.2.1): ``Q``, ``W_T``, ``R = W_T^-1 Q``
and J_T.

``Q(s)`` is a unity-gain Butterworth of order ``n_r`` at ``omega_Q``; ``W_T(s)`` a
Butterworth of order ``n_r`` with DC gain ``1/k_T`` and cutoff ``omega_T``, so

    R(s) = W_T^-1(s) Q(s) = k_T * Q(s) D_T(s) / omega_T^n_r        (eq. 11)

with ``D_T`` the monic Butterworth denominator at ``omega_T``: ``R`` is linear in
``k_T``.  The tuning minimises (eq. 22)

    J_T(k_T, omega_T) = sup_omega |Q - T R| + |T w_T R| ,   w_T = |S-bar w_G|  (eq. 16)

For a fixed ``omega_T`` this is convex in ``k_T``: an SOCP epigraph over the grid
(:func:`inner_socp`).  The richer ``R`` (:func:`rich_r_socp`) frees the
numerator over the fixed poles of ``Q``: still one SOCP.

References
----------
.. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning" (docs/references.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cvxpy as cp
import numpy as np
from scipy import optimize, signal

from ...lti import ContinuousTF, butterworth
from ...solve import hold_inaccuracy, solve
from ...solve.cache import cached
from .jt_active import afresh, restricted_problem, solve_on_active_points

__all__ = ["RCGrid", "WTFit", "butter_monic_den", "dense_scalar_kT", "fit_wt",
           "inner_socp", "jt_curve", "jt_terms", "jt_values", "r_tf", "rich_r_socp",
           "shaping_points"]


def butter_monic_den(order: int, cutoff_rad_s: float) -> np.ndarray:
    """Monic denominator ``D(s)`` of the Butterworth of ``order`` at ``cutoff_rad_s``.

    Computed once per ``(order, cutoff)`` and process (the outer searches ask for the same
    cutoffs again and again); a fresh copy each call.

    Parameters
    ----------
    order : int
    cutoff_rad_s : float

    Examples
    --------
    >>> np.round(butter_monic_den(2, 1.0), 6).tolist()
    [1.0, 1.414214, 1.0]
    """
    return _butter_monic_den(int(order), float(cutoff_rad_s)).copy()


@lru_cache(maxsize=1024)
def _butter_monic_den(order: int, cutoff_rad_s: float) -> np.ndarray:
    _, a = signal.butter(order, cutoff_rad_s, analog=True)
    return np.asarray(a, dtype=float) / a[0]


def r_tf(k_T: float, omega_T_rad_s: float, order: int, omega_Q_rad_s: float) -> ContinuousTF:
    """``R(s) = k_T (omega_Q/omega_T)^n D_T(s) / D_Q(s)`` (eq. 11), biproper.

    Parameters
    ----------
    k_T : float
    omega_T_rad_s : float
    order : int
    omega_Q_rad_s : float

    Examples
    --------
    >>> r = r_tf(0.5, 2 * np.pi * 500, 6, 2 * np.pi * 2000)
    >>> round(r.dcgain(), 12)                  # R(0) = k_T
    0.5
    """
    n = int(order)
    num = k_T * (omega_Q_rad_s / omega_T_rad_s) ** n * butter_monic_den(n, omega_T_rad_s)
    return ContinuousTF(num, butter_monic_den(n, omega_Q_rad_s))


@dataclass(frozen=True)
class RCGrid:
    """Frequency responses of eq. (22) on one grid (rad/s)."""

    omega_rad_s: np.ndarray
    T: np.ndarray
    S: np.ndarray
    w_G: np.ndarray
    w_T: np.ndarray
    Q: np.ndarray
    order: int
    omega_Q_rad_s: float

    @classmethod
    def build(cls, omega_rad_s, T, S, w_G, order, omega_Q_rad_s) -> RCGrid:
        w = np.asarray(omega_rad_s, dtype=float)
        q = butterworth(order, omega_Q_rad_s).frequency_response(w)
        return cls(w, T, S, w_G, np.abs(S * w_G), q, int(order), float(omega_Q_rad_s))

    @classmethod
    def stack(cls, grids) -> RCGrid:
        """The points of several grids as one (same ``Q`` order and cutoff): a fit on it has
        a constraint for every point of every grid (a family's members).

        Parameters
        ----------
        grids : sequence of RCGrid
        """
        g0 = grids[0]
        return cls(*(np.concatenate([getattr(g, k) for g in grids])
                     for k in ("omega_rad_s", "T", "S", "w_G", "w_T", "Q")),
                   g0.order, g0.omega_Q_rad_s)

    def r_hat(self, omega_T_rad_s: float) -> np.ndarray:
        """``R / k_T`` on the grid."""
        d = butter_monic_den(self.order, omega_T_rad_s)
        return self.Q * np.polyval(d, 1j * self.omega_rad_s) / omega_T_rad_s ** self.order

    def terms(self, R) -> tuple[np.ndarray, np.ndarray]:
        """``(|Q - T R|, |T w_T R|)``: eq. (10) and the robustness term of eq. (14).

        Parameters
        ----------
        R : ndarray
        """
        return np.abs(self.Q - self.T * R), np.abs(self.T * self.w_T * R)


def jt_terms(grid: RCGrid, omega_T_rad_s: float) -> tuple[np.ndarray, np.ndarray]:
    """``(a, b)`` with ``J_T(k) = max_i |Q_i - k a_i| + k b_i`` at one ``omega_T``:
    ``a = T R/k_T`` and ``b = |T w_T R|/k_T`` (eq. 22).

    Parameters
    ----------
    grid : RCGrid
    omega_T_rad_s : float
    """
    rh = grid.r_hat(omega_T_rad_s)
    return grid.T * rh, np.abs(grid.T * grid.w_T * rh)


def jt_values(q, a, b, k_T) -> np.ndarray:
    """``max_i |q_i - k a_i| + k b_i`` for an array of ``k`` (:func:`jt_terms`)."""
    k = np.atleast_1d(np.asarray(k_T, dtype=float))
    return np.max(np.abs(q[None, :] - k[:, None] * a[None, :]) + k[:, None] * b[None, :],
                  axis=1)


def jt_curve(grid: RCGrid, k_T, omega_T_rad_s) -> np.ndarray:
    """``J_T`` (eq. 22) for an array of ``k_T`` at one ``omega_T``.

    Parameters
    ----------
    grid : RCGrid
    k_T : array_like
    omega_T_rad_s : float
    """
    return jt_values(grid.Q, *jt_terms(grid, omega_T_rad_s), k_T)


def dense_scalar_kT(grid: RCGrid, omega_T_rad_s: float, k_range, *, points: int = 401):
    """Dense-search baseline for the inner problem: a ``k_T`` grid, then Brent in its bracket.

    ``J_T(., omega_T)`` is convex in ``k_T`` (a max of convex functions), so the
    bracket around the best grid point holds the minimiser.

    Parameters
    ----------
    grid : RCGrid
    omega_T_rad_s : float
    k_range : (float, float)
    points : int

    Returns
    -------
    (k_T, J_T) : (float, float)
    """
    ks = np.linspace(k_range[0], k_range[1], int(points))
    a, b = jt_terms(grid, omega_T_rad_s)   # once for the grid and every Brent step
    vals = jt_values(grid.Q, a, b, ks)
    i = int(np.argmin(vals))
    lo, hi = ks[max(i - 1, 0)], ks[min(i + 1, ks.size - 1)]
    if hi <= lo:
        return float(ks[i]), float(vals[i])
    res = optimize.minimize_scalar(lambda k: float(jt_values(grid.Q, a, b, k)[0]),
                                   bounds=(lo, hi), method="bounded",
                                   options={"xatol": 1e-12 * max(1.0, hi)})
    if res.fun <= vals[i]:
        return float(res.x), float(res.fun)
    return float(ks[i]), float(vals[i])


class _InnerSOCP:
    """min_{k, t} t  s.t.  |Q_i - k a_i| + k b_i <= t,  k_lo <= k <= k_hi  (DPP, built once)."""

    #: grid points whose constraint cannot exceed this (|Q| + k_max (|a| + b)) are dropped
    PRUNE = 1e-6

    def __init__(self, grid: RCGrid, k_range, omega_T_min_rad_s: float):
        # |R_hat| = |Q| sqrt(1 + (omega/omega_T)^2n) (Butterworth modulus), largest at the
        # smallest omega_T searched; a point whose constraint value is below PRUNE for every
        # k_T <= k_max and omega_T >= omega_T_min can never be active (J_T* is of order 1).
        r_max = np.abs(grid.Q) * np.sqrt(1 + (grid.omega_rad_s / omega_T_min_rad_s)
                                         ** (2 * grid.order))
        bound = np.abs(grid.Q) + k_range[1] * np.abs(grid.T) * (1 + grid.w_T) * r_max
        keep = bound >= self.PRUNE
        grid = RCGrid(grid.omega_rad_s[keep], grid.T[keep], grid.S[keep], grid.w_G[keep],
                      grid.w_T[keep], grid.Q[keep], grid.order, grid.omega_Q_rad_s)
        n = grid.omega_rad_s.size
        self.full_grid_points = keep.size
        self.k_range = (float(k_range[0]), float(k_range[1]))
        self.n_restricted = 0   # solves on the near-active points that were kept
        self.grid = grid
        # one compiled problem per (points, k_range) and process (:mod:`synth.solve.cache`),
        # the restricted problem's form on every point: Q is a parameter too, so the next
        # design of a batch re-uses the canonicalisation (the solver gets the same data)
        self.problem, self.par, self.k = cached(
            ("continuous_rc.jt_active", int(n)) + self.k_range,
            lambda: restricted_problem(n, *self.k_range))

    def __call__(self, omega_T_rad_s, *, solver, solver_options):
        a, b = jt_terms(self.grid, omega_T_rad_s)
        context = f"inner J_T at omega_T = 2 pi {omega_T_rad_s / 2 / np.pi:.2f}"
        # first on the near-active points only (a small SOCP, compiled once per process),
        # kept when the worst of all points is among them (:mod:`.jt_active`)
        reduced = solve_on_active_points(self.grid.Q, a, b, self.k_range, solver=solver,
                                         solver_options=solver_options, context=context)
        if reduced is not None:
            res, k = reduced
            self.n_restricted += 1
        else:
            self.par["q_re"].value, self.par["q_im"].value = self.grid.Q.real, self.grid.Q.imag
            self.par["a_re"].value, self.par["a_im"].value = a.real, a.imag
            self.par["b"].value = b
            res = solve(self.problem, solver=solver, solver_options=afresh(solver_options),
                        context=context)
            if not res.success:
                return res, None, None
            k = float(self.k.value)
        # report J_T at the solver's k_T, evaluated exactly (not the epigraph variable)
        j = float(jt_curve(self.grid, k, omega_T_rad_s)[0])
        if j < 1e3 * self.PRUNE:  # pragma: no cover - pruning assumption violated
            raise RuntimeError("J_T* below the pruning threshold; lower _InnerSOCP.PRUNE")
        return res, k, j


def inner_socp(grid: RCGrid, omega_T_rad_s: float, k_range, *, solver="CLARABEL",
               solver_options=None):
    """The convex inner problem for one ``omega_T``: ``(k_T, J_T, SolveResult)``.

    Parameters
    ----------
    grid : RCGrid
    omega_T_rad_s : float
    k_range : (float, float)
    solver : str
    solver_options : dict or None
    """
    sol = _InnerSOCP(grid, k_range, omega_T_rad_s)
    res, k, j = sol(omega_T_rad_s, solver=solver, solver_options=solver_options)
    return k, j, res


@dataclass(frozen=True)
class WTFit:
    """Result of the ``(k_T, omega_T)`` tuning of eq. (22).

    Attributes
    ----------
    k_T, omega_T_rad_s, J_T : float
    status : str
    solve_seconds : float
        Solver time summed over all inner solves (0 for the dense search).
    n_solves : int
    n_inaccurate : int
        Inner solves of the outer scan that returned ``optimal_inaccurate`` (their
        warnings are collected here; they occur where ``k_T -> 0`` and ``J_T -> 1``, a
        degenerate optimum far from the minimiser).  The inner solve at the chosen
        ``omega_T`` sets ``status``, its warnings emitted (not collected).
    omega_T_axis_rad_s, J_T_profile : ndarray
        Coarse outer grid and the inner optimum ``min_k J_T`` along it.
    k_T_profile : ndarray
    inaccurate_near_optimum_rad_s : tuple of float
        The ``omega_T`` whose inner solve was ``optimal_inaccurate`` among those that shaped
        the result (:func:`shaping_points`): the chosen one and
        its neighbours; empty when none was (or for the dense search).
    """

    k_T: float | None
    omega_T_rad_s: float | None
    J_T: float | None
    status: str
    solve_seconds: float
    n_solves: int
    n_inaccurate: int
    omega_T_axis_rad_s: np.ndarray
    J_T_profile: np.ndarray
    k_T_profile: np.ndarray
    inaccurate_near_optimum_rad_s: tuple = ()


def shaping_points(coarse, i: int, evaluated, chosen: float) -> list[float]:
    """The ``omega_T`` whose inner solves shaped the chosen one: the coarse scan's best point
    ``coarse[i]`` and its two neighbours (the bracket Brent searched), the chosen
    ``omega_T`` and its nearest evaluated neighbours on either side (``evaluated``: every
    ``omega_T`` solved, coarse and Brent).

    Examples
    --------
    >>> shaping_points([1.0, 2.0, 3.0, 4.0], 1, [1.0, 2.0, 2.5, 2.7, 3.0, 4.0], 2.5)
    [1.0, 2.0, 2.5, 2.7, 3.0]
    """
    pts = {float(coarse[j]) for j in (i - 1, i, i + 1) if 0 <= j < len(coarse)}
    ev = sorted(float(x) for x in evaluated)
    pts.add(float(chosen))
    below = [x for x in ev if x < chosen]
    above = [x for x in ev if x > chosen]
    pts.update(([below[-1]] if below else []) + ([above[0]] if above else []))
    return sorted(pts)


def fit_wt(grid: RCGrid, *, omega_T_range_hz, k_T_range, omega_T_points=15, method="cvxpy",
           k_T_points=401, solver="CLARABEL", solver_options=None) -> WTFit:
    """Minimise ``J_T(k_T, omega_T)``: inner problem per ``omega_T``, outer 1-D search.

    Parameters
    ----------
    grid : RCGrid
    omega_T_range_hz, k_T_range : (float, float)
    omega_T_points : int
        Coarse outer grid; Brent then refines in the bracket of its best point.
    method : {"cvxpy", "closed_form"}
        Inner problem by the SOCP (through :func:`synth.solve.solve`) or by the
        dense scalar search (the exhaustive grid of Fig. 11 plus Brent).
    k_T_points : int
        ``k_T`` grid of the dense search.
    """
    wts = 2 * np.pi * np.linspace(*omega_T_range_hz, int(omega_T_points))
    solver_time = 0.0
    n_solves = n_inaccurate = 0
    status = "optimal"
    statuses: dict[float, str] = {}   # omega_T -> status of its (last) inner solve
    solved: dict[float, tuple] = {}   # omega_T -> (SolveResult, k, J, its solver warnings)
    if method == "cvxpy":
        sol = _InnerSOCP(grid, k_T_range, 2 * np.pi * omega_T_range_hz[0])

        def inner(wt):
            nonlocal solver_time, n_solves, n_inaccurate
            with hold_inaccuracy() as held:   # emitted for the chosen omega_T only
                res, k, j = sol(wt, solver=solver, solver_options=solver_options)
            solver_time += res.seconds
            n_solves += 1
            if res.status == "optimal_inaccurate":
                n_inaccurate += 1
            statuses[float(wt)] = res.status
            solved[float(wt)] = (res, k, j, held)
            if not res.success:
                return np.nan, np.inf
            return k, j
    elif method == "closed_form":
        def inner(wt):
            return dense_scalar_kT(grid, wt, k_T_range, points=k_T_points)
    else:
        raise ValueError(f"method: expected 'cvxpy' or 'closed_form', got {method!r}")
    prof = [inner(wt) for wt in wts]
    ks = np.array([p[0] for p in prof])
    js = np.array([p[1] for p in prof])
    if not np.any(np.isfinite(js)):
        return WTFit(None, None, None, "infeasible", solver_time, n_solves, n_inaccurate,
                     wts, js, ks)
    i = int(np.nanargmin(js))
    lo, hi = wts[max(i - 1, 0)], wts[min(i + 1, wts.size - 1)]
    cache = {}

    def outer(wt):
        if wt not in cache:
            cache[wt] = inner(wt)
        return cache[wt][1]

    res = optimize.minimize_scalar(outer, bounds=(lo, hi), method="bounded",
                                   options={"xatol": 1e-4 * wts[i]})
    wt_best, (k_best, j_best) = float(wts[i]), (float(ks[i]), float(js[i]))
    if res.fun < j_best:
        wt_best = float(res.x)
        k_best, j_best = (float(v) for v in cache[res.x])
    if method == "cvxpy":  # the reported solve, with the solver policy's warnings on
        # every solve is made afresh (:func:`.jt_active.afresh`), so solving again at the
        # chosen omega_T would repeat the scan's solve there bit for bit: its result is
        # reported, and its warnings are emitted now
        final, k_f, j_f, held = solved[wt_best]
        held.emit()
        status = final.status
        if final.success:
            k_best, j_best = k_f, j_f
    shaped = shaping_points(wts, i, statuses, wt_best)
    bad = tuple(x for x in shaped if statuses.get(x) == "optimal_inaccurate"
                or (x == wt_best and status == "optimal_inaccurate"))
    return WTFit(k_best, wt_best, j_best, status, solver_time, n_solves, n_inaccurate,
                 wts, js, ks, bad)


def rich_r_socp(grid: RCGrid, *, solver="CLARABEL", solver_options=None):
    """Richer ``R(s) = N(s)/D_Q(s)``: free numerator (degree ``n_r``) over the poles of ``Q``.

    Minimises ``J_T = max_i |Q_i - T_i R_i| + |T_i w_T,i R_i|`` jointly over the
    ``n_r + 1`` real numerator coefficients: one SOCP.  The Butterworth ``W_T``
    family is the special case ``N = k_T (omega_Q/omega_T)^n D_T``, so its
    optimum is an upper bound on this one.

    Parameters
    ----------
    grid : RCGrid
    solver : str
    solver_options : dict or None

    Returns
    -------
    (R, J_T, SolveResult) : (ContinuousTF or None, float or None, SolveResult)
    """
    n = grid.order
    wq = grid.omega_Q_rad_s
    s = 1j * grid.omega_rad_s
    dq = butter_monic_den(n, wq)
    x = s / wq  # scaled basis x^i / D_Q(s)/wq^n for conditioning
    dq_scaled = np.polyval(dq, s) / wq ** n
    basis = np.stack([x ** i for i in range(n + 1)], axis=1) / dq_scaled[:, None]
    bt = grid.T[:, None] * basis
    bw = (grid.T * grid.w_T)[:, None] * basis
    c = cp.Variable(n + 1)
    t = cp.Variable()
    e1 = cp.vstack([grid.Q.real - bt.real @ c, grid.Q.imag - bt.imag @ c])
    e2 = cp.vstack([bw.real @ c, bw.imag @ c])
    prob = cp.Problem(cp.Minimize(t), [cp.norm(e1, 2, axis=0) + cp.norm(e2, 2, axis=0) <= t])
    res = solve(prob, solver=solver, solver_options=solver_options, context="rich R(s)")
    if not res.success:
        return None, None, res
    coef = np.asarray(c.value, dtype=float)
    # N(s) = sum_i c_i (s/wq)^i * wq^n  -> descending powers of s
    num = np.array([coef[i] * wq ** (n - i) for i in range(n, -1, -1)])
    R = ContinuousTF(num, dq)
    a, b = grid.terms(R.frequency_response(grid.omega_rad_s))
    return R, float(np.max(a + b)), res
