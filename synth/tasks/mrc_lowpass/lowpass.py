"""The zero-phase low-pass ``q(z, z^-1)`` of seed 001: the (a z^-1 + b + a z)^i family and a
general symmetric FIR, both with the largest cutoff under a frequency-wise bound ``|q| < B``.

For the family (eq. 10, 2a + b = 1) ``q(e^{j omega}) = s^i`` with
``s = 1 - 2a (1 - cos omega)`` affine in ``a``; ``|s^i| <= B`` is
``-B^{1/i} <= s <= B^{1/i}`` (the same interval for even and odd ``i``), so every
constraint of eq. (21) is linear in ``a`` for fixed ``i``.  The cutoff solves
``s(omega_c) = g^{1/i}`` (``g = 0.707``): ``cos omega_c = 1 - (1 - g^{1/i})/(2a)``,
decreasing in ``a`` -- maximising ``omega_c`` is minimising ``a``: one LP per ``i``,
whose solution is also the closed-form interval end
``a = max_omega (1 - B^{1/i}) / (2 (1 - cos omega))``.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from ... import lti
from ...errors import SynthesisError
from ...problem_cache import cached
from ...solve import solve
from .pruned import fir_refuted

__all__ = ["family_response", "family_cutoff", "family_limits", "family_closed_form", "FamilyLP",
           "FamilyRowsLP", "FAMILY_ROWS",
           "fir_response", "fir_cutoff", "design_fir"]


def family_response(a: float, i: int, omega) -> np.ndarray:
    """``q(e^{j omega}) = (b + 2a cos omega)^i`` with ``b = 1 - 2a`` (seed 001 eq. 10), real.

    Examples
    --------
    >>> float(family_response(0.25, 1, np.array([np.pi]))[0])
    0.0
    """
    return (1.0 - 2.0 * a * (1.0 - np.cos(np.asarray(omega, dtype=float)))) ** i


def family_cutoff(a: float, i: int, gain: float = 0.707) -> float:
    """Cutoff ``omega_c`` (rad/sample) where ``|q| = gain``; ``nan`` when ``|q|`` never falls there.

    Examples
    --------
    ``q = (z^-1 + 2 + z)/4 = cos^2(omega/2)``: the cutoff of seed 001 Sec. III-C is 9.1 kHz.

    >>> round(family_cutoff(0.25, 1) * 50e3 / (2 * np.pi), 1)
    9103.3
    """
    if a <= 0:
        return float("nan")
    c = 1.0 - (1.0 - gain ** (1.0 / i)) / (2.0 * a)
    return float(np.arccos(c)) if -1.0 <= c <= 1.0 else float("nan")


def family_limits(bound, omega, i: int, lam: float, omega_h: float):
    """``(lower, upper)``: the interval of ``a`` each bound allows, grid points then roll-off.

    ``|q| <= B`` at ``omega`` is ``(1 - B^{1/i}) / (2 (1 - cos omega)) <= a <=
    (1 + B^{1/i}) / (2 (1 - cos omega))``; the last entry is ``|q(omega_h)| <= lam``.

    Examples
    --------
    >>> lo, hi = family_limits([1.0], [np.pi], 1, 0.0, np.pi)
    >>> lo.tolist(), hi.tolist()
    ([0.0, 0.25], [0.5, 0.25])
    """
    omega = np.asarray(omega, dtype=float)
    c = 1.0 - np.cos(omega)
    r = np.asarray(bound, dtype=float) ** (1.0 / i)
    ch = 1.0 - np.cos(omega_h)
    rl = lam ** (1.0 / i)
    lower = np.concatenate([(1.0 - r) / (2.0 * c), [(1.0 - rl) / (2.0 * ch)]])
    upper = np.concatenate([(1.0 + r) / (2.0 * c), [(1.0 + rl) / (2.0 * ch)]])
    return lower, upper


def family_closed_form(bound, omega, i: int, lam: float, omega_h: float) -> dict:
    """Smallest ``a`` with ``|q| <= bound`` on the grid and ``|q(omega_h)| <= lam``.

    Parameters
    ----------
    bound : array_like
        ``B(omega) > 0`` on ``omega`` (rad/sample, excluding 0).
    omega : array_like
    i : int
    lam, omega_h : float
        Roll-off: ``|q(omega_h)| <= lam`` (seed 001 eq. 21).

    Returns
    -------
    dict
        ``a`` (the interval's lower end), ``a_max`` (its upper end), ``feasible``,
        ``binding`` (``"rolloff"`` or the index of the binding grid point).

    Examples
    --------
    Only the roll-off: ``|1 - 4a| <= 0`` at Nyquist gives ``a = 1/4``:

    >>> w = np.linspace(0.1, np.pi, 50)
    >>> family_closed_form(np.full(50, 10.0), w, 1, 0.0, np.pi)["a"]
    0.25
    """
    omega = np.asarray(omega, dtype=float)
    lower, upper = family_limits(bound, omega, i, lam, omega_h)
    k = int(np.argmax(lower))
    a, a_max = float(max(lower[k], 0.0)), float(np.min(upper))
    binding = "rolloff" if k == omega.size else int(k)
    return {"a": a, "a_max": a_max, "feasible": bool(a <= a_max), "binding": binding}


class FamilyLP:
    """The per-``i`` linear program ``min a`` s.t. eq. (21)'s bounds, built once (DPP).

    ``r = B^{1/i}``, the roll-off limit and ``1 - cos(omega_h)`` are
    :class:`cvxpy.Parameter` s, so the problem is compiled once and re-solved for each ``i``
    (and, through :meth:`reused`, for every plant of a batch on the same grid).

    Parameters
    ----------
    omega : array_like
        Design grid (rad/sample, excluding 0).
    omega_h : float
        Roll-off frequency.
    """

    def __init__(self, omega, omega_h: float):
        c = 1.0 - np.cos(np.asarray(omega, dtype=float))
        self.a = cp.Variable(name="a")
        self.r = cp.Parameter(c.size, nonneg=True, name="r")
        self.rl = cp.Parameter(nonneg=True, name="r_rolloff")
        self.ch = cp.Parameter(nonneg=True, name="one_minus_cos_omega_h")
        self.ch.value = float(1.0 - np.cos(omega_h))
        s = 1.0 - 2.0 * c * self.a
        sh = 1.0 - 2.0 * self.ch * self.a
        cons = [s <= self.r, s >= -self.r, sh <= self.rl, sh >= -self.rl, self.a >= 0]
        self.problem = cp.Problem(cp.Minimize(self.a), cons)
        if not self.problem.is_dpp():  # a developer error
            raise RuntimeError("FamilyLP: the problem is not DPP")

    @classmethod
    def reused(cls, omega, omega_h: float) -> FamilyLP:
        """The process's problem for this grid (:func:`synth.problem_cache.cached`), with
        ``omega_h`` set.

        Examples
        --------
        >>> w = np.linspace(0.1, 3.0, 5)
        >>> FamilyLP.reused(w, 1.0) is FamilyLP.reused(w, 2.0)
        True
        """
        omega = np.asarray(omega, dtype=float)
        lp = cached(("mrc_lowpass.FamilyLP", omega.tobytes()), lambda: cls(omega, omega_h))
        lp.ch.value = float(1.0 - np.cos(omega_h))
        return lp

    def solve(self, bound, i: int, lam: float, *, solver: str, solver_options=None):
        """Solve for exponent ``i``; returns ``(SolveResult, a or None)``."""
        self.r.value = np.asarray(bound, dtype=float) ** (1.0 / i)
        self.rl.value = lam ** (1.0 / i)
        res = solve(self.problem, solver=solver, solver_options=solver_options,
                    context=f"mrc_lowpass family LP, i = {i}")
        return res, (float(self.a.value) if res.success else None)


#: Grid rows kept per side (largest lower, smallest upper limits) by :class:`FamilyRowsLP`
#: (one each would do; a few more cost nothing).
FAMILY_ROWS = 8


class FamilyRowsLP:
    """The per-``i`` LP ``min a`` of seed 001 eq. (21) over the binding rows only (DPP).

    Same optimum and status as :class:`FamilyLP`: of its rows
    ``|1 - 2 c a| <= r`` (``c = 1 - cos omega``, ``r = B^{1/i}``), i.e. ``lower_j <= a <=
    upper_j`` (:func:`~.lowpass.family_limits`), the ``rows`` largest lower and smallest upper
    limits are kept with the roll-off's two, written as bounds on ``a`` whose values are
    parameters: one compiled problem, with a constant matrix, serves every grid, ``i`` and
    plant (a re-used solver gets new bounds only, as :class:`FamilyLP`).

    Why the rows suffice: the LP is one-dimensional, its feasible set is ``[max(0, max
    lower), min upper]``, fixed by the largest lower and the smallest upper limit alone, so
    the LP over a subset containing both has the same feasible set, optimum and status as
    the LP over every row (2 x 2048 + 2 for problems/mrc_lowpass.toml).

    Examples
    --------
    The roll-off ``|1 - 4a| <= 0`` at Nyquist gives ``a = 1/4`` (as the closed form):

    >>> w = np.linspace(0.1, np.pi, 50)
    >>> res, a = FamilyRowsLP.reused().solve(np.full(50, 10.0), w, 1, 0.0, np.pi,
    ...                                      solver="CLARABEL")
    >>> res.status, round(a, 7)
    ('optimal', 0.25)
    """

    def __init__(self, rows: int = FAMILY_ROWS):
        self.rows = int(rows)
        self.a = cp.Variable(name="a")
        self.lower = cp.Parameter(self.rows + 1, name="lower")  # the rows', then the roll-off's
        self.upper = cp.Parameter(self.rows + 1, name="upper")
        ones = np.ones(self.rows + 1)
        cons = [ones * self.a >= self.lower, ones * self.a <= self.upper, self.a >= 0]
        self.problem = cp.Problem(cp.Minimize(self.a), cons)
        if not self.problem.is_dpp():  # a developer error
            raise RuntimeError("FamilyRowsLP: the problem is not DPP")

    @classmethod
    def reused(cls, rows: int = FAMILY_ROWS) -> FamilyRowsLP:
        """The process's problem with ``rows`` slots (:func:`synth.problem_cache.cached`)."""
        return cached(("mrc_lowpass.FamilyRowsLP", int(rows)), lambda: cls(rows))

    def solve(self, bound, omega, i: int, lam: float, omega_h: float, *, solver: str,
              solver_options=None):
        """Solve for exponent ``i`` on the grid ``omega`` (rad/sample, excluding 0); returns
        ``(SolveResult, a or None)`` as :meth:`FamilyLP.solve`."""
        lower, upper = family_limits(bound, omega, i, lam, omega_h)  # grid, then roll-off
        k = min(self.rows, lower.size - 1)
        lo = np.argpartition(-lower[:-1], k - 1)[:k]  # the k largest lower limits
        up = np.argpartition(upper[:-1], k - 1)[:k]   # the k smallest upper limits
        # pad with repeated rows
        self.lower.value = np.r_[lower[np.resize(lo, self.rows)], lower[-1]]
        self.upper.value = np.r_[upper[np.resize(up, self.rows)], upper[-1]]
        res = solve(self.problem, solver=solver, solver_options=solver_options,
                    context=f"mrc_lowpass family LP (binding rows), i = {i}")
        return res, (float(self.a.value) if res.success else None)


# --------------------------------------------------------------------------------------------
# general zero-phase FIR
# --------------------------------------------------------------------------------------------


def fir_response(half_taps, omega) -> np.ndarray:
    """``q(e^{j omega}) = h0 + 2 sum_k h_k cos(k omega)`` for ``half_taps = [h0, h1, ..., hM]``.

    The zero-phase FIR ``[h_M .. h_1, h_0, h_1 .. h_M]`` centred on ``n = 0`` through
    :func:`synth.lti.fir_response` (``first_index = -M``); its response is real, so the
    real part is returned.  A 2-D ``half_taps`` (one filter per row) gives one column per
    filter: the identity gives the matrix of the LP in :func:`design_fir`.

    Examples
    --------
    ``q = (z^-1 + 2 + z)/4 = cos^2(omega/2)`` (seed 001 Sec. III-C):

    >>> np.round(fir_response([0.5, 0.25], [0.0, np.pi / 2, np.pi]), 12) + 0.0
    array([1. , 0.5, 0. ])
    >>> fir_response(np.eye(3), [0.0, np.pi]).round(12).tolist()  # columns 1, 2cos w, 2cos 2w
    [[1.0, 2.0, 2.0], [1.0, -2.0, 2.0]]
    """
    h = np.asarray(half_taps, dtype=float)
    return lti.fir_response(lti.zero_phase_taps(h), omega, first_index=-(h.shape[-1] - 1)).real


def fir_cutoff(half_taps, omega, gain: float = 0.707) -> float:
    """First ``omega`` (rad/sample, interpolated on the grid) where ``|q|`` falls to ``gain``."""
    omega = np.asarray(omega, dtype=float)
    mag = np.abs(fir_response(half_taps, omega))
    below = np.flatnonzero(mag < gain)
    if below.size == 0:
        return float("nan")
    k = int(below[0])
    if k == 0:
        return 0.0
    t = (mag[k - 1] - gain) / (mag[k - 1] - mag[k])
    return float(omega[k - 1] + t * (omega[k] - omega[k - 1]))


#: Grid points below the top of the FIR bracket probed first (:func:`design_fir`): where the
#: cutoff of problems/mrc_lowpass.toml and its perturbed plants lies (the transition band of
#: the 17-tap FIR on the 2049-point grid).  A probe that is feasible there implies every
#: step of the bisection below it (with the next grid point infeasible, every step); one
#: that is not costs one LP.
TOP_PROBE = 7


def design_fir(bound, omega, m_half: int, *, lam: float, omega_h: float, gain: float,
               max_gain: float, start: float, tol: float, solver: str, solver_options=None,
               floor=None):
    """Largest-cutoff zero-phase FIR of length ``2M + 1`` by bisection on ``omega_c``.

    For fixed ``omega_c`` the conditions ``q(0) = 1``, ``|q| <= min(bound, max_gain)``,
    ``|q(omega_h)| <= lam`` and ``q >= gain`` on ``[0, omega_c]`` are linear in the taps:
    a feasibility LP whose feasible set shrinks as ``omega_c`` grows, so the cutoff
    maximisation is quasiconvex and bisection finds it to ``tol``.  The bracket is
    ``[start, first grid frequency where min(bound, max_gain) < gain]``.

    ``omega_c`` enters the LP only through the number ``k`` of grid points in the passband,
    so the LPs are solved per ``k`` (once each), and a decision implied by those solved (a
    smaller ``k`` feasible, a larger one infeasible) needs none.  The cutoff usually lies a
    few grid points below the bracket's top (the ``lim < gain`` frequency): ``k_top -``
    :data:`TOP_PROBE` is solved first and, when feasible, the ``k`` one above it, so that
    most (when that one is infeasible, all) steps of the bisection are implied.
    Same ``omega_c`` and taps as a bisection solving an LP per step, from fewer LPs; the
    final cutoff's LP confirms the implied decisions (a solver whose answers are not
    monotone in ``k`` makes the bisection solve every step instead; a probe the solver
    fails on is skipped).  Each ``k`` is first tried on a subset of the rows
    (:func:`~.pruned.fir_refuted`): a subset found infeasible decides it (the full LP is
    infeasible too) at a fraction of the cost; otherwise the full LP decides and gives the
    taps.  The first full LP of a call gets a fresh solver, the next ones update it (as a
    problem built afresh would), so a re-used problem returns the taps of a fresh one.

    Parameters
    ----------
    bound, omega : array_like
        ``B(omega)`` on the design grid (rad/sample, excluding 0).
    m_half : int
        ``M``.
    lam, omega_h, gain, max_gain : float
    start : float
        A cutoff known to be feasible (the family's optimum), or 0.
    floor : array_like, optional
        ``q(omega) >= floor(omega)`` on the grid (e.g. the family optimum below its cutoff,
        so the FIR tracks every harmonic there at least as well; ``-inf`` where unused).
    tol : float
        Bisection tolerance in rad/sample.
    solver, solver_options
        Passed to :func:`synth.solve.solve`.

    Returns
    -------
    dict
        ``half_taps`` (``[h0 .. hM]`` or ``None``), ``omega_c`` (bisection bound),
        ``status``, ``solves`` (passband sizes ``k`` decided, by the full LP or a subset),
        ``seconds`` (of the full LPs).
    """
    omega = np.asarray(omega, dtype=float)
    basis = np.eye(m_half + 1)
    eq_row = np.r_[1.0, 2.0 * np.ones(m_half)]  # q(0) = eq_row h
    lim = np.minimum(np.asarray(bound, dtype=float), max_gain)
    sel = np.zeros(omega.size, bool)
    if floor is not None:
        fl = np.asarray(floor, dtype=float)
        sel = np.isfinite(fl)

    def build():  # what differs between plants (bounds, roll-off, floor) is a parameter
        matrix = fir_response(basis, omega)  # q = fir_response(h) is linear in h: its matrix
        h = cp.Variable(m_half + 1, name="h")
        par = {"lim": cp.Parameter(omega.size, nonneg=True, name="lim"),
               "lower": cp.Parameter(omega.size, name="lower"),
               "qh_row": cp.Parameter(m_half + 1, name="qh_row"),
               "lam": cp.Parameter(nonneg=True, name="lam"),
               "floor": cp.Parameter(int(sel.sum()), name="floor")}
        q = matrix @ h
        qh = par["qh_row"] @ h
        cons = [cp.sum(cp.multiply(eq_row, h)) == 1.0,
                q <= par["lim"], q >= -par["lim"], qh <= par["lam"], qh >= -par["lam"],
                q >= par["lower"]]
        if np.any(sel):
            cons.append(q[np.flatnonzero(sel)] >= par["floor"])
        return cp.Problem(cp.Minimize(0), cons), h, par, matrix

    prob, h, par, matrix = cached(("mrc_lowpass.fir", omega.tobytes(), m_half, sel.tobytes()),
                                  build)
    par["lim"].value = lim
    par["qh_row"].value = fir_response(basis, [omega_h])[0]
    par["lam"].value = lam
    if np.any(sel):
        par["floor"].value = fl[sel]
    seconds = 0.0
    tried: dict = {}  # k -> (feasible, h); omega_c enters the LP only through k, the number
    #                   of grid points in the passband [0, omega_c]

    full = 0  # full LPs solved

    def feasible(k):
        nonlocal seconds, full
        if k not in tried:
            # q >= gain on the passband (the first k grid points), q >= -lim elsewhere
            lower = np.where(np.arange(omega.size) < k, gain, -lim)
            wc = float(omega[k - 1]) if k else 0.0
            at = f", omega_c = {wc:.6f}"
            if fir_refuted(matrix, lim, lower if floor is None else np.maximum(lower, fl), k,
                           eq_row, par["qh_row"].value, lam, solver=solver,
                           solver_options=solver_options, context=at):
                tried[k] = (False, None)  # a subset of its rows is infeasible: so is the LP
                return False
            par["lower"].value = lower
            # the first LP of a design with a fresh solver (warm_start = False), the next
            # ones updating it, as on a problem built afresh: a feasibility LP's point is the
            # solver's choice, and a solver updated from another plant's LP picks another one
            opts = {"warm_start": full > 0, **(solver_options or {})}
            res = solve(prob, solver=solver, solver_options=opts,
                        context=f"mrc_lowpass FIR feasibility{at}")
            seconds += res.seconds
            full += 1
            ok = res.status in ("optimal", "optimal_inaccurate")
            tried[k] = (ok, np.array(h.value) if ok else None)
        return tried[k][0]

    def cell(wc):  # grid points in the passband [0, wc]
        return int(np.searchsorted(omega, wc, side="right"))

    # upper bound: q >= gain on [0, omega_c] and |q| <= lim force lim >= gain there
    short = np.flatnonzero(lim < gain)
    lo, hi = float(start), float(omega[short[0]]) if short.size else float(np.pi)
    if lo > hi:  # only possible through rounding of the start value
        lo = 0.0
    # every omega_c of the bisection lies in [0, hi): at most k_top passband points; the
    # cutoff is usually a few grid points below the top: probe there first
    k_probe = int(np.searchsorted(omega, hi, side="left")) - TOP_PROBE
    if k_probe > cell(lo):
        try:  # feasible there and not one point above: every step of the bisection implied
            if feasible(k_probe):
                feasible(k_probe + 1)
        except SynthesisError:  # a probe the bisection may never make failed: leave it
            pass

    def implied(k):  # by the LPs solved so far, feasibility being monotone in k
        if any(ok and j >= k for j, (ok, _) in tried.items()):
            return True
        if any(not ok and j <= k for j, (ok, _) in tried.items()):
            return False
        return feasible(k)

    def bisect(ok):  # on omega_c
        a, b = lo, hi
        if not ok(cell(a)):
            a = 0.0
            if not ok(cell(a)):
                return None
        while b - a > tol:
            mid = 0.5 * (a + b)
            a, b = (mid, b) if ok(cell(mid)) else (a, mid)
        return a

    # the LP of the final cutoff confirms the implied decisions (solved already, as a rule);
    # else (a solver not monotone in k) every decision is an LP of its own
    wc = bisect(implied)
    if wc is not None and not feasible(cell(wc)):
        wc = bisect(feasible)
    if wc is None:
        return {"half_taps": None, "omega_c": float("nan"), "status": "infeasible",
                "solves": len(tried), "seconds": seconds}
    return {"half_taps": tried[cell(wc)][1], "omega_c": wc, "status": "optimal",
            "solves": len(tried), "seconds": seconds}
