"""An upper bound on a probe's largest slack from a subset of its rows.

The probe of :func:`~.fir_search.design_fir` is the largest-slack LP of :mod:`.slack`, one row
pair per distinct grid frequency (2048 for problems/mrc_lowpass.toml), and Clarabel's time
grows with their number.  The LP over a subset of the rows has fewer constraints, so its
optimum ``t_S*`` is at least the full LP's ``t*``: a subset with ``t_S* <= SLACK_TOL`` decides
the probe infeasible (:func:`~.slack.decided_feasible` of ``t*`` is then false too).
:func:`subset_slack` solves the bisection's passband sizes on a coarse subgrid plus the grid
points around the passband edge first.  A subset with a larger slack proves nothing, and the
full LP decides; the taps are always the full LP's.  (The family LPs' pruning is exact for
another reason: :class:`~.family.FamilyRowsLP`.)
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from ...solve import solve
from ...solve.cache import cached
from .slack import set_bounds, slack_program

__all__ = ["FIR_STRIDE", "FIR_WINDOW", "subset_rows", "subset_slack"]

#: :func:`subset_slack` keeps every ``FIR_STRIDE``-th grid point ...
FIR_STRIDE = 16
#: ... and the ``FIR_WINDOW`` grid points either side of the passband edge.
FIR_WINDOW = 16


def subset_rows(n: int, k: int) -> np.ndarray:
    """Indices of the subset: every :data:`FIR_STRIDE`-th of ``n`` rows and the
    :data:`FIR_WINDOW` either side of the passband edge ``k`` (clipped; repeats kept, so the
    subset has one size for every ``k``).

    Parameters
    ----------
    n : int
        Rows of the full LP.
    k : int
        Passband size (grid points).

    Examples
    --------
    >>> subset_rows(40, 40).size == subset_rows(40, 3).size
    True
    """
    coarse = np.arange(0, n, FIR_STRIDE)
    edge = np.arange(k - FIR_WINDOW, k + FIR_WINDOW)
    return np.r_[coarse, np.clip(edge, 0, n - 1)]


def subset_slack(lp, upper, lower, k: int, lam: float, *, solver: str, solver_options=None,
                 context: str = ""):
    """``(SolveResult, t_S*)``: the largest slack of the probe of :func:`~.fir_search.design_fir`
    on the rows :func:`subset_rows` (``t_S*`` ``None`` unless the solve succeeded).

    Parameters
    ----------
    lp : synth.tasks.mrc_lowpass.slack.SlackLP
        The full probe's LP (its normalised rows are taken).
    upper, lower : array_like
        ``lower <= q <= upper`` on every row of ``lp`` (passband gain, ``-lim``, floor in
        ``lower``).
    k : int
        Passband size (where the edge rows are taken).
    lam : float
        Roll-off bound.

    Raises
    ------
    SynthesisError
        The solver failed (:func:`synth.solve.solve`).

    Examples
    --------
    ``q(0) = 1`` and ``|q| <= 0.5`` at the last grid point of a length-3 FIR: the subset,
    which holds the last point, bounds the slack below 0 (infeasible); without that bound it
    does not:

    >>> from synth.tasks.mrc_lowpass.slack import SlackLP
    >>> w = np.linspace(0.1, 0.2, 40)
    >>> lp = SlackLP(w, 1, np.pi)
    >>> lim = np.r_[np.ones(39), 0.5]
    >>> _, t1 = subset_slack(lp, lim, -lim, 40, 1.0, solver="CLARABEL")
    >>> _, t2 = subset_slack(lp, np.ones(40), -lim, 40, 1.0, solver="CLARABEL")
    >>> bool(t1 < 0), bool(t2 > 0)
    (True, True)
    """
    n, width = lp.rows.shape
    idx = subset_rows(n, k)

    def build():
        rows = cp.Parameter((idx.size, width), name="rows")
        rolloff_row = cp.Parameter(width, name="rolloff_row")
        problem, z, t, par = slack_program(rows, rolloff_row, idx.size, width)
        return problem, t, {**par, "rows": rows, "rolloff_row": rolloff_row}

    prob, t, par = cached(("mrc_lowpass.subset_slack", idx.size, width), build)
    par["rows"].value = lp.rows[idx]
    par["rolloff_row"].value = lp.rolloff_row
    set_bounds(par, lp.norms[idx], lp.rolloff_norm, np.asarray(upper, dtype=float)[idx],
               np.asarray(lower, dtype=float)[idx], lam)
    res = solve(prob, solver=solver, solver_options=solver_options,
                context=f"mrc_lowpass FIR slack on a subset{context}")
    return res, (float(t.value) if res.success else None)
