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
from ...solve import ALTERNATIVES, hold_inaccuracy, solve
from .pruned import subset_slack
from .slack import SlackLP, decided_feasible, merge_frequencies

__all__ = ["family_response", "family_cutoff", "family_limits", "family_closed_form", "FamilyLP",
           "FamilyRowsLP", "FAMILY_ROWS",
           "fir_response", "fir_cutoff", "design_fir", "taps_margin", "TOP_PROBE"]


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


class _Undecided(Exception):
    """A probe whose LP the solver did not solve: ``solve`` names it, ``reason`` says why."""

    def __init__(self, solve: str, reason: str):
        super().__init__(reason)
        self.solve, self.reason = solve, reason


def _note(solve: str, status: str, action: str) -> dict:
    """An entry of ``solver_notes``: which solve, what it returned, what was done instead."""
    return {"solve": solve, "status": status, "action": action}


def taps_margin(half_taps, omega, upper, lower, *, omega_h: float, lam: float) -> float:
    """Smallest slack of the inequalities of :func:`design_fir` at ``half_taps``:
    ``min(upper - q, q - lower, lam - |q(omega_h)|)`` on the grid (negative: one is violated
    by that much).  ``q(0) = 1`` holds by construction (:func:`~.slack.half_taps`).

    Examples
    --------
    >>> w = np.array([np.pi / 2, np.pi])
    >>> round(taps_margin([0.5, 0.25], w, [1.0, 1.0], [0.4, -1.0], omega_h=np.pi, lam=0.1), 12)
    0.1
    """
    q = fir_response(half_taps, omega)
    qh = fir_response(half_taps, [omega_h])[0]
    return float(min(np.min(np.asarray(upper) - q), np.min(q - np.asarray(lower)),
                     lam - abs(qh)))


def design_fir(bound, omega, m_half: int, *, lam: float, omega_h: float, gain: float,
               max_gain: float, start: float, tol: float, solver: str, solver_options=None,
               floor=None):
    """Largest-cutoff zero-phase FIR of length ``2M + 1`` by bisection on ``omega_c``.

    For fixed ``omega_c`` the conditions ``q(0) = 1``, ``|q| <= min(bound, max_gain)``,
    ``|q(omega_h)| <= lam`` and ``q >= gain`` on ``[0, omega_c]`` are linear in the taps,
    and the set of taps meeting them shrinks as ``omega_c`` grows, so the cutoff
    maximisation is quasiconvex and bisection finds it to ``tol``.  The bracket is
    ``[start, first grid frequency where min(bound, max_gain) < gain]``.

    Each probe is the largest-slack LP of :mod:`.slack` (never a feasibility LP, which has
    no strict interior at the edge of feasibility, where an interior-point solver stalls):
    feasible when its optimum ``t* > SLACK_TOL`` (:func:`~.slack.decided_feasible`;
    ``|t*| <= SLACK_TOL`` counts as infeasible on every machine).  The returned taps are
    those of the cutoff's LP, the centre of the largest ball in its feasible set, checked
    against the constraints (:func:`taps_margin`, ``margin`` > 0).  The grid is first
    reduced to one row per frequency (:func:`~.slack.merge_frequencies`: a family of
    measurements repeats each).

    ``omega_c`` enters the LP only through the number ``k`` of grid frequencies in the
    passband, so the LPs are solved per ``k`` (once each), and a decision implied by those
    solved (a smaller ``k`` feasible, a larger one infeasible) needs none.  The cutoff
    usually lies a few grid points below the bracket's top (the ``lim < gain`` frequency):
    ``k_top -`` :data:`TOP_PROBE` is solved first and, when feasible, the ``k`` one above
    it, so that most (when that one is infeasible, all) steps of the bisection are implied.
    Same ``omega_c`` and taps as a bisection solving an LP per step, from fewer LPs; the
    final cutoff's LP confirms the implied decisions (a solver whose answers are not
    monotone in ``k`` makes the bisection solve every step instead).  Each ``k`` is first
    tried on a subset of the rows (:func:`~.pruned.subset_slack`): a subset whose largest
    slack is at most ``SLACK_TOL`` decides it (the full LP's is no larger) at a fraction of
    the cost; otherwise the full LP decides and gives the taps.  The first full LP of a call
    gets a fresh solver, the next ones update it (as a problem built afresh would), so a
    re-used problem returns the taps of a fresh one.

    What the solver does not solve is recorded in ``notes``: a subset LP (the full LP then
    decides), the first probe (skipped: the bisection decides without it), a probe the
    bisection needs (the search stops: ``status = "solver_error"``, no taps, ``message``
    names the LP and the solver's status).

    Parameters
    ----------
    bound, omega : array_like
        ``B(omega)`` on the design grid (rad/sample, excluding 0; repeats allowed).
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
        ``status`` (``optimal``, ``optimal_inaccurate`` -- the cutoff's LP --,
        ``infeasible`` or ``solver_error``), ``message`` (why, when not ``optimal``),
        ``slack`` (``t*`` of the cutoff's LP), ``margin`` (:func:`taps_margin` of the taps),
        ``solves`` (passband sizes ``k`` decided, by the full LP or a subset), ``seconds``
        (of the full LPs), ``notes`` (``[{"solve", "status", "action"}]``).
    """
    lim = np.minimum(np.asarray(bound, dtype=float), max_gain)
    base = -lim if floor is None else np.maximum(-lim, np.asarray(floor, dtype=float))
    omega, lim, base = merge_frequencies(omega, lim, base)  # q >= base outside the passband
    lp = SlackLP.reused(omega, m_half, omega_h)
    seconds, full, notes = 0.0, 0, []
    tried: dict = {}  # k -> (feasible, half taps, t*, SolveResult, held warnings)

    def lower_of(k):  # q >= gain on the passband (the first k grid points)
        return np.where(np.arange(omega.size) < k, np.maximum(gain, base), base)

    def at(k):
        return f", omega_c = {float(omega[k - 1]) if k else 0.0:.6f}"

    def refuted(k, lower):  # the subset's largest slack bounds the full LP's from above
        what = f"mrc_lowpass FIR slack on a subset{at(k)}"
        try:
            with hold_inaccuracy():
                res, t = subset_slack(lp, lim, lower, k, lam, solver=solver,
                                      solver_options=solver_options, context=at(k))
        except SynthesisError as exc:
            notes.append(_note(what, str(exc), "nothing proven on the subset: the full LP "
                                               "decided"))
            return False
        if res.status != "optimal":
            notes.append(_note(what, res.status, "not used: the full LP decided"))
            return False
        return not decided_feasible(t)

    def probe(k):
        nonlocal seconds, full
        if k in tried:
            return tried[k][0]
        lower = lower_of(k)
        if refuted(k, lower):
            tried[k] = (False, None, None, None, None)
            return False
        # the first LP of a design with a fresh solver (warm_start = False), the next ones
        # updating it, as on a problem built afresh: a re-used solver keeps no other choice
        opts = {"warm_start": full > 0, **(solver_options or {})}
        what = f"mrc_lowpass FIR slack LP{at(k)}"
        try:
            with hold_inaccuracy() as held:  # warned for the cutoff's LP only
                res, t, h = lp.solve(lim, lower, lam, solver=solver, solver_options=opts,
                                     context=what)
        except SynthesisError as exc:
            raise _Undecided(what, str(exc)) from None
        seconds += res.seconds
        full += 1
        if t is None:  # an LP that always has an optimum, reported otherwise
            raise _Undecided(what, f"solver {res.solver} returned status {res.status!r} "
                                   f"({what}, a program with an optimum for every k)")
        if res.status != "optimal":
            notes.append(_note(what, res.status, f"decided from its t* = {t:.3g}"))
        tried[k] = (decided_feasible(t), h, t, res, held)
        return tried[k][0]

    def cell(wc):  # grid points in the passband [0, wc]
        return int(np.searchsorted(omega, wc, side="right"))

    def result(status, message="", wc=float("nan"), k=None):
        _, h, t, _, _ = tried.get(k, (False, None, None, None, None))
        return {"half_taps": h, "omega_c": wc, "status": status, "message": message,
                "slack": t, "margin": None, "solves": len(tried), "seconds": seconds,
                "notes": notes}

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
            if probe(k_probe):
                probe(k_probe + 1)
        except _Undecided as exc:  # a probe the bisection may never make failed: leave it
            notes.append(_note(exc.solve, exc.reason, "a first probe: skipped, the bisection "
                                                      "decided without it"))

    def implied(k):  # by the LPs solved so far, feasibility being monotone in k
        if any(ok and j >= k for j, (ok, *_) in tried.items()):
            return True
        if any(not ok and j <= k for j, (ok, *_) in tried.items()):
            return False
        return probe(k)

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

    try:
        # the LP of the final cutoff confirms the implied decisions (solved already, as a
        # rule); else (a solver not monotone in k) every decision is an LP of its own
        wc = bisect(implied)
        if wc is not None and not probe(cell(wc)):
            wc = bisect(probe)
    except _Undecided as exc:
        notes.append(_note(exc.solve, exc.reason, "the search stopped: no FIR"))
        return result("solver_error", f"the FIR cutoff search stopped: {exc.reason}")
    if wc is None:
        return result("infeasible", "no FIR of this length meets the bounds with q >= "
                                    "cutoff_gain at any grid frequency")
    k = cell(wc)
    out = result("optimal", wc=wc, k=k)
    _, h, t, res, held = tried[k]
    held.emit()  # the solve whose taps are returned: its warnings, once
    out["margin"] = taps_margin(h, omega, lim, lower_of(k), omega_h=omega_h, lam=lam)
    if out["margin"] <= 0.0:  # never expected: t* > SLACK_TOL leaves room in every row
        out.update(status="solver_error", half_taps=None,
                   message=f"the taps of the mrc_lowpass FIR slack LP{at(k)} violate its "
                           f"constraints by {-out['margin']:.3g} (t* = {t:.3g})")
    elif res.status == "optimal_inaccurate":
        out.update(status="optimal_inaccurate",
                   message=f"the mrc_lowpass FIR slack LP{at(k)} (the cutoff's) returned "
                           f"optimal_inaccurate; try solver='{ALTERNATIVES.get(res.solver)}' "
                           "or tighter tolerances in solver_options")
    return out
