"""Infeasibility of the FIR feasibility LP proven on a subset of its constraints.

The feasibility LP of :func:`~.lowpass.design_fir` has three rows per design-grid point
(2048 points for problems/mrc_lowpass.toml), and Clarabel's time grows with their number.
A subset of a feasibility LP's constraints that is infeasible proves the whole LP
infeasible: :func:`fir_refuted` tries the bisection's passband sizes on a coarse subgrid plus
the grid points around the passband edge first.  A subset that is feasible proves nothing,
and the full LP decides; the taps are always the full LP's.  (The family LPs' pruning is
exact for another reason: :class:`~.lowpass.FamilyRowsLP`.)
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from ...errors import SynthesisError
from ...problem_cache import cached
from ...solve import solve

__all__ = ["FIR_STRIDE", "FIR_WINDOW", "fir_refuted"]

#: :func:`fir_refuted` keeps every ``FIR_STRIDE``-th grid point ...
FIR_STRIDE = 16
#: ... and the ``FIR_WINDOW`` grid points either side of the passband edge.
FIR_WINDOW = 16


def fir_refuted(matrix, lim, lower, k: int, eq_row, qh_row, lam: float, *, solver: str,
                solver_options=None, context: str = "") -> bool:
    """Whether the FIR feasibility LP of :func:`~.lowpass.design_fir` with ``k`` passband
    points is proven infeasible by a subset of its rows.

    The subset: ``lower <= matrix h <= lim`` on every :data:`FIR_STRIDE`-th grid point and
    the :data:`FIR_WINDOW` points either side of index ``k`` (the passband edge), with the
    equality ``eq_row h = 1`` and the roll-off ``|qh_row h| <= lam``; ``lower`` is the
    largest lower bound of each point (passband gain, ``-lim``, floor).  ``True`` only when
    the solver finds the subset infeasible (then so is the full LP); ``False`` when it is
    feasible or the solver fails (nothing proven: the full LP decides).

    Examples
    --------
    ``q(0) = 1`` and ``|q| <= 0.5`` at the last grid point of a length-1 FIR (``q = h0``):

    >>> w = np.linspace(0.1, 3.0, 40)
    >>> A = np.ones((40, 1))
    >>> lim = np.r_[np.ones(39), 0.5]
    >>> kw = dict(eq_row=np.ones(1), qh_row=np.ones(1), lam=1.0, solver="CLARABEL")
    >>> fir_refuted(A, lim, -lim, 40, **kw), fir_refuted(A, np.ones(40), -lim, 40, **kw)
    (True, False)
    """
    matrix = np.asarray(matrix, dtype=float)
    n, width = matrix.shape
    coarse = np.arange(0, n, FIR_STRIDE)
    edge = np.arange(k - FIR_WINDOW, k + FIR_WINDOW)
    idx = np.r_[coarse, np.clip(edge, 0, n - 1)]

    def build():
        h = cp.Variable(width, name="h")
        par = {"rows": cp.Parameter((idx.size, width), name="rows"),
               "upper": cp.Parameter(idx.size, name="upper"),
               "lower": cp.Parameter(idx.size, name="lower"),
               "eq_row": cp.Parameter(width, name="eq_row"),
               "qh_row": cp.Parameter(width, name="qh_row"),
               "lam": cp.Parameter(nonneg=True, name="lam")}
        q, qh = par["rows"] @ h, par["qh_row"] @ h
        cons = [par["eq_row"] @ h == 1.0, q <= par["upper"], q >= par["lower"],
                qh <= par["lam"], qh >= -par["lam"]]
        return cp.Problem(cp.Minimize(0), cons), par

    prob, par = cached(("mrc_lowpass.fir_refuted", idx.size, width), build)
    par["rows"].value = matrix[idx]
    par["upper"].value = np.asarray(lim, dtype=float)[idx]
    par["lower"].value = np.asarray(lower, dtype=float)[idx]
    par["eq_row"].value = np.asarray(eq_row, dtype=float)
    par["qh_row"].value = np.asarray(qh_row, dtype=float)
    par["lam"].value = float(lam)
    try:
        res = solve(prob, solver=solver, solver_options=solver_options,
                    context=f"mrc_lowpass FIR infeasibility on a subset{context}")
    except SynthesisError:
        return False
    return res.status == "infeasible"
