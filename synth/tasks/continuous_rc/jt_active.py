"""The inner ``k_T`` problem of eq. (22) on its near-active points: a small SOCP, verified.

For one ``omega_T`` the inner problem is ``min_k max_i c_i(k)``, ``c_i(k) = |q_i - k a_i| +
k b_i`` over every grid point ``i`` (:func:`.rcfit.jt_terms`).  Only the few points whose
``c_i`` reaches the maximum near the minimiser matter; the epigraph SOCP restricted to a
subset ``S`` of points has the optimum ``J_S* <= J*`` (fewer constraints), so a solution
``k_S`` of it with ``max_i c_i(k_S) = max_(i in S) c_i(k_S)`` (the worst of *all* points is
in ``S``) satisfies ``J(k_S) = J_S(k_S) = J_S* <= J*``: it solves the full problem, to the
solver's tolerance.  :func:`solve_on_active_points` picks ``S`` (the points closest to the
maximum over a ``k`` grid), solves, and makes that check; when it fails, the points above
the chosen ones' worst join them and it solves again (:data:`ROUNDS` solves in all).  A
solve that misses the tight gap (:data:`TIGHT_GAP`; at a degenerate optimum ``k -> 0``,
``J -> max |q|``) is repeated at the caller's tolerances, those of the solve on every
point.  When no round passes (or a solve is not ``optimal``) it returns ``None`` and the
caller solves on every point (on the seed's design grid that is now rare: none in 20
perturbed plants, against 2.3 a design with 3 rounds and the tight gap only).

The restricted problem has a fixed number of points with everything as parameters (DPP),
so one compiled problem serves every ``omega_T`` of every design of the process
(:func:`synth.solve.cache.cached`); the solve goes through :func:`synth.solve.solve`.
"""

from __future__ import annotations

import warnings

import cvxpy as cp
import numpy as np

from ...solve import SolverInaccurateWarning, solve
from ...solve.cache import cached

__all__ = ["ACTIVE_POINTS", "K_PROBE", "ROUNDS", "active_points", "afresh", "restricted_problem",
           "solve_on_active_points"]

#: Points of the restricted SOCP.
ACTIVE_POINTS = 48
#: ``k`` probes per level of the search for the minimiser (:func:`active_points`).
K_PROBE = 33
#: Restricted solves before giving up (each after the first adds the points found above).
ROUNDS = 6
#: Clarabel's gap tolerances on the restricted problem (unless ``solver_options`` set them).
TIGHT_GAP = 1e-10
#: Relative slack of the check that the worst point is among the chosen ones.
_CHECK_RTOL = 1e-9


def _values(q, a, b, k) -> np.ndarray:
    """``c_i(k)`` for every ``k`` (rows) and point (columns)."""
    return np.abs(q[None, :] - k[:, None] * a[None, :]) + k[:, None] * b[None, :]


def active_points(q, a, b, k_range, size: int = ACTIVE_POINTS,
                  probes: int = K_PROBE) -> np.ndarray:
    """Indices (ascending) of the ``size`` points that can be largest near the minimiser.

    ``J(k) = max_i c_i(k)`` is convex: a uniform probe grid over ``k_range`` and two finer
    grids in the bracket of the best probe locate the minimiser; on every probe of that
    bracket each point's distance to the maximum ``J(k) - c_i(k)`` is taken, and the points
    with the smallest distance at some probe are chosen (those that form the upper
    envelope near the minimiser).  Only a guess: the caller checks it
    (:func:`solve_on_active_points`).

    Parameters
    ----------
    q : ndarray
        ``q_i`` of ``c_i(k) = |q_i - k a_i| + k b_i`` (complex), one per point.
    a : ndarray
        ``a_i`` (complex).
    b : ndarray
        ``b_i >= 0``.
    k_range : (float, float)
        Bounds of ``k``.
    size : int
        Points to choose.
    probes : int
        ``k`` probes per level.

    Examples
    --------
    Three points, the third never near the maximum:

    >>> q, a, b = np.array([1.0, 1.0, 0.1]), np.array([1.0, 0.5, 0.1]), np.zeros(3)
    >>> active_points(q, a, b, (0.0, 2.0), size=2).tolist()
    [0, 1]
    """
    lo, hi = float(k_range[0]), float(k_range[1])
    gaps = []   # per probe set: each point's smallest distance to the maximum over its probes
    for level in range(3):
        k = np.linspace(lo, hi, int(probes))
        c = _values(q, a, b, k)
        j = np.max(c, axis=1)
        i = int(np.argmin(j))
        lo, hi = k[max(i - 1, 0)], k[min(i + 1, k.size - 1)]
        rows = slice(max(i - 1, 0), i + 2) if level == 0 else slice(None)
        gaps.append(np.min(j[rows, None] - c[rows], axis=0))
    # and geometrically closer to the best probe (an optimum at a bound of the range, k_T
    # -> 0, where the points nearly tie and the solver stops a tiny step inside)
    near = (k[-1] - k[0]) * np.geomspace(1e-9, 1e-1, 17)
    k = np.concatenate([k[i] - near, k[i] + near])
    k = k[(k >= float(k_range[0])) & (k <= float(k_range[1]))]
    if k.size:
        c = _values(q, a, b, k)
        gaps.append(np.min(np.max(c, axis=1)[:, None] - c, axis=0))
    return _smallest(np.min(gaps, axis=0), size)


def _smallest(score, size: int) -> np.ndarray:
    if size >= score.size:
        return np.arange(score.size)
    return np.sort(np.argpartition(score, size - 1)[:size])


def afresh(options) -> dict:
    """``options`` with ``warm_start = False`` (unless given): a solve of a re-used problem
    (:mod:`synth.solve.cache`) that does not depend on the solves before it.

    With ``warm_start`` (cvxpy's default) cvxpy keeps the solver of the problem's last
    solve and only updates its data; Clarabel then keeps the equilibration of the data it
    was built with, so the result moves with whatever was solved before (by up to the
    solver's tolerance: a batch's designs depended on its order and worker count).

    Parameters
    ----------
    options : dict or None
        Solver options.

    Examples
    --------
    >>> afresh({"tol_gap_abs": 1e-9})
    {'tol_gap_abs': 1e-09, 'warm_start': False}
    """
    opts = dict(options or {})
    opts.setdefault("warm_start", False)
    return opts


def _tight(solver: str, options):
    """``options`` with Clarabel's gap tolerances at :data:`TIGHT_GAP` unless given: the
    restricted problem is small, and so solved at least as accurately as the full one; and
    solved :func:`afresh`."""
    opts = afresh(options)
    if str(solver).upper() == "CLARABEL":
        for key in ("tol_gap_abs", "tol_gap_rel"):
            opts.setdefault(key, TIGHT_GAP)
    return opts


def restricted_problem(size: int, k_lo: float, k_hi: float):
    """``min t s.t. |q_i - k a_i| + k b_i <= t, k_lo <= k <= k_hi`` on ``size`` points
    (DPP: ``q``, ``a``, ``b`` are parameters).

    Parameters
    ----------
    size : int
        Points.
    k_lo : float
        Lower bound of ``k``.
    k_hi : float
        Upper bound of ``k``.
    """
    par = {name: cp.Parameter(size) for name in ("q_re", "q_im", "a_re", "a_im")}
    par["b"] = cp.Parameter(size, nonneg=True)
    k, t = cp.Variable(), cp.Variable()
    res = cp.vstack([par["q_re"] - cp.multiply(par["a_re"], k),
                     par["q_im"] - cp.multiply(par["a_im"], k)])
    cons = [cp.norm(res, 2, axis=0) + cp.multiply(par["b"], k) <= t, k >= k_lo, k <= k_hi]
    problem = cp.Problem(cp.Minimize(t), cons)
    if not problem.is_dpp():  # pragma: no cover - a developer error
        raise RuntimeError("restricted J_T problem is not DPP")
    return problem, par, k


def solve_on_active_points(q, a, b, k_range, *, solver, solver_options, context: str = "",
                           size: int = ACTIVE_POINTS):
    """``(SolveResult, k)`` of the restricted inner problem when its solution is proven to
    solve the full one (module docstring), else ``None`` (fewer than ``2 size`` points, a
    status other than ``optimal`` at the tight gap and at the caller's tolerances, or a point
    outside the chosen ones is the worst after :data:`ROUNDS` solves).

    Parameters
    ----------
    q : ndarray
        ``q_i`` of ``c_i(k) = |q_i - k a_i| + k b_i`` on every point (complex).
    a : ndarray
        ``a_i`` (complex).
    b : ndarray
        ``b_i >= 0``.
    k_range : (float, float)
        Bounds of ``k``.
    solver : str
    solver_options : dict or None
        The caller's, for the solve on every point.
    context : str
        Names the solve in messages.
    size : int
        Points of the restricted problem.

    Examples
    --------
    ``c_1 = |1 - k|`` and ``c_2 = k/2`` (with many copies of a point that never matters):
    the optimum is ``k = 2/3``.

    >>> n = 200
    >>> q = np.r_[1.0, 0.0, np.full(n, 0.1)]
    >>> a = np.r_[1.0, 0.0, np.zeros(n)]
    >>> b = np.r_[0.0, 0.5, np.zeros(n)]
    >>> res, k = solve_on_active_points(q, a, b, (0.0, 1.5), solver="CLARABEL",
    ...                                 solver_options=None)
    >>> res.status, round(k, 6)
    ('optimal', 0.666667)
    """
    if q.size < 2 * size:
        return None
    idx = active_points(q, a, b, k_range, size)
    problem, par, k = cached(("continuous_rc.jt_active", int(size), float(k_range[0]),
                              float(k_range[1])), lambda: restricted_problem(size, *k_range))
    tight = _tight(solver, solver_options)
    for _ in range(ROUNDS):
        par["q_re"].value, par["q_im"].value = q.real[idx], q.imag[idx]
        par["a_re"].value, par["a_im"].value = a.real[idx], a.imag[idx]
        par["b"].value = b[idx]
        with warnings.catch_warnings():   # an inaccurate restricted solve is not used
            warnings.simplefilter("ignore", SolverInaccurateWarning)
            res = solve(problem, solver=solver, solver_options=tight,
                        context=f"on {size} near-active points: {context}")
            if res.status == "optimal_inaccurate" and tight != afresh(solver_options):
                # the tight gap out of reach (a degenerate optimum, k -> 0 and J -> max|q|):
                # the caller's tolerances, those of the solve on every point
                res = solve(problem, solver=solver, solver_options=afresh(solver_options),
                            context=f"on {size} near-active points: {context}")
        if res.status != "optimal":
            return None
        kv = float(k.value)
        c = np.abs(q - kv * a) + kv * b
        inside = float(np.max(c[idx]))
        if float(np.max(c)) <= inside * (1 + _CHECK_RTOL):
            return res, kv
        # the points above the chosen ones' worst replace the chosen ones lowest at k_S
        out = np.setdiff1d(np.flatnonzero(c > inside), idx)[:size // 2]
        keep = idx[np.argsort(-c[idx])[:size - out.size]]
        idx = np.sort(np.r_[keep, out])
    return None
