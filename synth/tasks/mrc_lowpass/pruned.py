"""LPs of the MRC low-pass design on a subset of their constraints, exact by construction.

Both programs of :mod:`.lowpass` have one constraint per design-grid point (2048 for
problems/mrc_lowpass.toml), and Clarabel's time grows with their number.  Two exact
shortcuts (what their answers are follows from the subset alone):

* :class:`FamilyRowsLP` -- the per-``i`` LP ``min a`` is one-dimensional: its constraints
  are the intervals ``lower_j <= a <= upper_j`` of :func:`~.lowpass.family_limits`, so its
  feasible set ``[max(0, max lower), min upper]`` depends only on the largest lower and the
  smallest upper limit.  The LP over the :data:`FAMILY_ROWS` grid rows with the largest lower
  and the smallest upper limits (and the roll-off) has the same feasible set, hence the same
  optimum and status, as the LP over every row.
* :func:`fir_refuted` -- a subset of a feasibility LP's constraints that is infeasible proves
  the whole LP infeasible.  The FIR bisection's infeasible passband sizes are refuted on a
  coarse subgrid plus the grid points around the passband edge; a subset that is feasible
  proves nothing, and the full LP decides (the taps are always the full LP's).
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from ...errors import SynthesisError
from ...problem_cache import cached
from ...solve import solve

__all__ = ["FAMILY_ROWS", "FamilyRowsLP", "FIR_STRIDE", "FIR_WINDOW", "fir_refuted"]

#: Grid rows kept per side (largest lower, smallest upper limits) by :class:`FamilyRowsLP`
#: (one each would do; a few more cost nothing).
FAMILY_ROWS = 8


class FamilyRowsLP:
    """The per-``i`` LP ``min a`` of seed 001 eq. (21) over the binding rows only (DPP).

    Same optimum and status as :class:`~.lowpass.FamilyLP` (module docstring): its rows
    ``1 - 2 c a <= r`` / ``>= -r`` (``c = 1 - cos omega``, ``r = B^{1/i}``) are kept for the
    ``rows`` grid points of largest lower and smallest upper limit, with ``c`` and ``r``
    parameters, so one compiled problem serves every grid, ``i`` and plant.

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
        self.par = {name: cp.Parameter(self.rows, nonneg=True, name=name)
                    for name in ("c_lower", "r_lower", "c_upper", "r_upper")}
        self.rl = cp.Parameter(nonneg=True, name="r_rolloff")
        self.ch = cp.Parameter(nonneg=True, name="one_minus_cos_omega_h")
        p = self.par
        sh = 1.0 - 2.0 * self.ch * self.a
        cons = [1.0 - 2.0 * cp.multiply(p["c_lower"], self.a) <= p["r_lower"],
                1.0 - 2.0 * cp.multiply(p["c_upper"], self.a) >= -p["r_upper"],
                sh <= self.rl, sh >= -self.rl, self.a >= 0]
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
        ``(SolveResult, a or None)`` as :meth:`.lowpass.FamilyLP.solve`."""
        omega = np.asarray(omega, dtype=float)
        c = 1.0 - np.cos(omega)
        r = np.asarray(bound, dtype=float) ** (1.0 / i)
        lower, upper = (1.0 - r) / (2.0 * c), (1.0 + r) / (2.0 * c)  # as family_limits
        k = min(self.rows, omega.size)
        lo = np.argpartition(-lower, k - 1)[:k]  # the k largest lower limits
        up = np.argpartition(upper, k - 1)[:k]   # the k smallest upper limits
        lo, up = np.resize(lo, self.rows), np.resize(up, self.rows)  # pad: repeated rows
        for name, idx in (("lower", lo), ("upper", up)):
            self.par[f"c_{name}"].value = c[idx]
            self.par[f"r_{name}"].value = r[idx]
        self.rl.value = lam ** (1.0 / i)
        self.ch.value = float(1.0 - np.cos(omega_h))
        res = solve(self.problem, solver=solver, solver_options=solver_options,
                    context=f"mrc_lowpass family LP (binding rows), i = {i}")
        return res, (float(self.a.value) if res.success else None)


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
