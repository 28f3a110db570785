"""The general zero-phase FIR of length ``2M + 1`` with the largest cutoff under a
frequency-wise bound ``|q| < B``: a bisection on the cutoff whose probes are largest-slack LPs
(:mod:`.slack`, :mod:`.pruned`), beyond the family of Li et al. [1]_ eq. (10)
(:func:`design_fir`).

The search: ``omega_c`` enters the LP only through the number ``k`` of grid frequencies in the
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

References
----------
.. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE T-ASE, 2015.
"""

from __future__ import annotations

import numpy as np

from ...errors import SynthesisError
from ...filters.lowpass import fir_response
from ...solve import ALTERNATIVES, hold_inaccuracy
from .pruned import subset_slack
from .slack import SlackLP, decided_feasible, merge_frequencies

__all__ = ["design_fir", "taps_margin", "TOP_PROBE"]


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

    Parameters
    ----------
    half_taps : array_like
        ``[h_0, h_1 .. h_M]``.
    omega : array_like
        Grid (rad/sample).
    upper, lower : array_like
        Bounds on ``q`` at ``omega``.
    omega_h : float
        Roll-off frequency (rad/sample).
    lam : float
        Roll-off bound.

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


class _CutoffSearch:
    """The state of one FIR cutoff search (:func:`design_fir`): the LPs solved per passband
    size ``k``, their solve time and the ``solver_notes``.

    ``omega``, ``lim`` and ``base`` are merged (one row per frequency); the passband
    ``[0, omega_c]`` holds the first ``k`` grid points.
    """

    def __init__(self, omega, lim, base, m_half: int, *, lam: float, omega_h: float,
                 gain: float, solver: str, solver_options=None):
        self.omega, self.lim, self.base = omega, lim, base
        self.lam, self.gain = lam, gain
        self.solver, self.solver_options = solver, solver_options
        self.lp = SlackLP.reused(omega, m_half, omega_h)
        self.seconds, self.full, self.notes = 0.0, 0, []
        self.tried: dict = {}  # k -> (feasible, half taps, t*, SolveResult, held warnings)

    def lower_of(self, k):
        """The lower bound of ``q``: ``q >= gain`` on the passband (the first k grid points)."""
        omega, base = self.omega, self.base
        return np.where(np.arange(omega.size) < k, np.maximum(self.gain, base), base)

    def at(self, k) -> str:
        return f", omega_c = {float(self.omega[k - 1]) if k else 0.0:.6f}"

    def cell(self, wc) -> int:
        """Grid points in the passband ``[0, wc]``."""
        return int(np.searchsorted(self.omega, wc, side="right"))

    def refuted(self, k, lower) -> bool:
        """Whether a subset of the rows proves ``k`` infeasible (its largest slack bounds the
        full LP's from above)."""
        what = f"mrc_lowpass FIR slack on a subset{self.at(k)}"
        try:
            with hold_inaccuracy():
                res, t = subset_slack(self.lp, self.lim, lower, k, self.lam, solver=self.solver,
                                      solver_options=self.solver_options, context=self.at(k))
        except SynthesisError as exc:
            self.notes.append(_note(what, str(exc), "nothing proven on the subset: the full "
                                                    "LP decided"))
            return False
        if res.status != "optimal":
            self.notes.append(_note(what, res.status, "not used: the full LP decided"))
            return False
        return not decided_feasible(t)

    def probe(self, k) -> bool:
        """Whether passband size ``k`` is feasible (solved once; :class:`_Undecided` when the
        solver does not say)."""
        if k in self.tried:
            return self.tried[k][0]
        lower = self.lower_of(k)
        if self.refuted(k, lower):
            self.tried[k] = (False, None, None, None, None)
            return False
        # the first LP of a design with a fresh solver (warm_start = False), the next ones
        # updating it, as on a problem built afresh: a re-used solver keeps no other choice
        opts = {"warm_start": self.full > 0, **(self.solver_options or {})}
        what = f"mrc_lowpass FIR slack LP{self.at(k)}"
        try:
            with hold_inaccuracy() as held:  # warned for the cutoff's LP only
                res, t, h = self.lp.solve(self.lim, lower, self.lam, solver=self.solver,
                                          solver_options=opts, context=what)
        except SynthesisError as exc:
            raise _Undecided(what, str(exc)) from None
        self.seconds += res.seconds
        self.full += 1
        if t is None:  # an LP that always has an optimum, reported otherwise
            raise _Undecided(what, f"solver {res.solver} returned status {res.status!r} "
                                   f"({what}, a program with an optimum for every k)")
        if res.status != "optimal":
            self.notes.append(_note(what, res.status, f"decided from its t* = {t:.3g}"))
        self.tried[k] = (decided_feasible(t), h, t, res, held)
        return self.tried[k][0]

    def implied(self, k) -> bool:
        """Feasibility of ``k`` implied by the LPs solved so far (monotone in ``k``), else
        its probe."""
        if any(ok and j >= k for j, (ok, *_) in self.tried.items()):
            return True
        if any(not ok and j <= k for j, (ok, *_) in self.tried.items()):
            return False
        return self.probe(k)

    def result(self, status, message="", wc=float("nan"), k=None) -> dict:
        _, h, t, _, _ = self.tried.get(k, (False, None, None, None, None))
        return {"half_taps": h, "omega_c": wc, "status": status, "message": message,
                "slack": t, "margin": None, "solves": len(self.tried), "seconds": self.seconds,
                "notes": self.notes}

    def bracket(self, start: float) -> tuple[float, float]:
        """``[lo, hi]`` of the bisection on ``omega_c``: ``q >= gain`` on ``[0, omega_c]``
        and ``|q| <= lim`` force ``lim >= gain`` there."""
        short = np.flatnonzero(self.lim < self.gain)
        lo, hi = float(start), float(self.omega[short[0]]) if short.size else float(np.pi)
        if lo > hi:  # only possible through rounding of the start value
            lo = 0.0
        return lo, hi

    def first_probe(self, lo: float, hi: float) -> None:
        """Probe :data:`TOP_PROBE` points below the top (and one above when feasible).

        Every ``omega_c`` of the bisection lies in ``[0, hi)``: at most ``k_top`` passband
        points; the cutoff is usually a few grid points below the top.
        """
        k_probe = int(np.searchsorted(self.omega, hi, side="left")) - TOP_PROBE
        if k_probe > self.cell(lo):
            try:  # feasible there and not one point above: every step of the bisection implied
                if self.probe(k_probe):
                    self.probe(k_probe + 1)
            except _Undecided as exc:  # a probe the bisection may never make failed: leave it
                self.notes.append(_note(exc.solve, exc.reason, "a first probe: skipped, the "
                                                               "bisection decided without it"))

    def bisect(self, ok, lo: float, hi: float, tol: float):
        """The bisection on ``omega_c`` deciding each step by ``ok(k)``; ``None``: none."""
        a, b = lo, hi
        if not ok(self.cell(a)):
            a = 0.0
            if not ok(self.cell(a)):
                return None
        while b - a > tol:
            mid = 0.5 * (a + b)
            a, b = (mid, b) if ok(self.cell(mid)) else (a, mid)
        return a

    def final(self, wc: float, omega_h: float) -> dict:
        """The result at cutoff ``wc``: the taps of its LP, checked (:func:`taps_margin`)."""
        k = self.cell(wc)
        out = self.result("optimal", wc=wc, k=k)
        _, h, t, res, held = self.tried[k]
        held.emit()  # the solve whose taps are returned: its warnings, once
        out["margin"] = taps_margin(h, self.omega, self.lim, self.lower_of(k), omega_h=omega_h,
                                    lam=self.lam)
        if out["margin"] <= 0.0:  # never expected: t* > SLACK_TOL leaves room in every row
            out.update(status="solver_error", half_taps=None,
                       message=f"the taps of the mrc_lowpass FIR slack LP{self.at(k)} violate "
                               f"its constraints by {-out['margin']:.3g} (t* = {t:.3g})")
        elif res.status == "optimal_inaccurate":
            out.update(status="optimal_inaccurate",
                       message=f"the mrc_lowpass FIR slack LP{self.at(k)} (the cutoff's) "
                               "returned optimal_inaccurate; try "
                               f"solver='{ALTERNATIVES.get(res.solver)}' "
                               "or tighter tolerances in solver_options")
        return out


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

    How the probes are chosen and decided is the module docstring's.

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
    search = _CutoffSearch(omega, lim, base, m_half, lam=lam, omega_h=omega_h, gain=gain,
                           solver=solver, solver_options=solver_options)
    lo, hi = search.bracket(start)
    search.first_probe(lo, hi)
    try:
        # the LP of the final cutoff confirms the implied decisions (solved already, as a
        # rule); else (a solver not monotone in k) every decision is an LP of its own
        wc = search.bisect(search.implied, lo, hi, tol)
        if wc is not None and not search.probe(search.cell(wc)):
            wc = search.bisect(search.probe, lo, hi, tol)
    except _Undecided as exc:
        search.notes.append(_note(exc.solve, exc.reason, "the search stopped: no FIR"))
        return search.result("solver_error", f"the FIR cutoff search stopped: {exc.reason}")
    if wc is None:
        return search.result("infeasible", "no FIR of this length meets the bounds with q >= "
                                           "cutoff_gain at any grid frequency")
    return search.final(wc, omega_h)
