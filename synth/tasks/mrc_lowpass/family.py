"""The design LP of the ``(a z^-1 + b + a z)^i`` family: the largest cutoff under a
frequency-wise bound ``|q| < B``, one LP in ``a`` per exponent ``i``.

For the family (Li et al. [1]_ eq. 10, 2a + b = 1) ``q(e^{j omega}) = s^i`` with
``s = 1 - 2a (1 - cos omega)`` affine in ``a``; ``|s^i| <= B`` is
``-B^{1/i} <= s <= B^{1/i}`` (the same interval for even and odd ``i``), so every
constraint of eq. (21) is linear in ``a`` for fixed ``i``.  The cutoff solves
``s(omega_c) = g^{1/i}`` (``g = 0.707``): ``cos omega_c = 1 - (1 - g^{1/i})/(2a)``,
decreasing in ``a`` -- maximising ``omega_c`` is minimising ``a``: one LP per ``i``,
whose solution is also the closed-form interval end
``a = max_omega (1 - B^{1/i}) / (2 (1 - cos omega))``.  The filter itself (taps, response,
cutoff) is :mod:`synth.filters.lowpass`.

References
----------
.. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE T-ASE, 2015.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from ...solve import solve
from ...solve.cache import cached

__all__ = ["family_limits", "family_closed_form", "FamilyLP", "FamilyRowsLP", "FAMILY_ROWS"]


def family_limits(bound, omega, i: int, lam: float, omega_h: float):
    """``(lower, upper)``: the interval of ``a`` each bound allows, grid points then roll-off.

    ``|q| <= B`` at ``omega`` is ``(1 - B^{1/i}) / (2 (1 - cos omega)) <= a <=
    (1 + B^{1/i}) / (2 (1 - cos omega))``; the last entry is ``|q(omega_h)| <= lam``.

    Parameters
    ----------
    bound : array_like
        ``B(omega) > 0`` on ``omega``.
    omega : array_like
        Grid (rad/sample, excluding 0).
    i : int
        Exponent of the family.
    lam : float
        Roll-off bound.
    omega_h : float
        Roll-off frequency (rad/sample).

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
        Roll-off: ``|q(omega_h)| <= lam`` (C.-X. Li et al. (2015) [1]_ eq. 21).

    Returns
    -------
    dict
        ``a`` (the interval's lower end), ``a_max`` (its upper end), ``feasible``,
        ``binding`` (``"rolloff"`` or the index of the binding grid point).

    References
    ----------
    .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a
       nanopositioning stage using modified repetitive control", IEEE Transactions on
       Automation Science and Engineering, 2015.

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
        """The process's problem for this grid (:func:`synth.solve.cache.cached`), with
        ``omega_h`` set.

        Parameters
        ----------
        omega : array_like
            Design grid (rad/sample, excluding 0).
        omega_h : float
            Roll-off frequency (rad/sample).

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
        """Solve for exponent ``i``; returns ``(SolveResult, a or None)``.

        Parameters
        ----------
        bound : array_like
            ``B(omega) > 0`` on the grid.
        i : int
            Exponent of the family.
        lam : float
            Roll-off bound.
        solver : str
            CVXPY solver.
        solver_options : dict, optional
            Passed to :func:`synth.solve.solve`.
        """
        self.r.value = np.asarray(bound, dtype=float) ** (1.0 / i)
        self.rl.value = lam ** (1.0 / i)
        res = solve(self.problem, solver=solver, solver_options=solver_options,
                    context=f"mrc_lowpass family LP, i = {i}")
        return res, (float(self.a.value) if res.success else None)


#: Grid rows kept per side (largest lower, smallest upper limits) by :class:`FamilyRowsLP`
#: (one each would do; a few more cost nothing).
FAMILY_ROWS = 8


class FamilyRowsLP:
    """The per-``i`` LP ``min a`` of C.-X. Li et al. (2015) [1]_ eq. (21) over the binding rows
    only (DPP).

    Same optimum and status as :class:`FamilyLP`: of its rows
    ``|1 - 2 c a| <= r`` (``c = 1 - cos omega``, ``r = B^{1/i}``), i.e. ``lower_j <= a <=
    upper_j`` (:func:`family_limits`), the ``rows`` largest lower and smallest upper
    limits are kept with the roll-off's two, written as bounds on ``a`` whose values are
    parameters: one compiled problem, with a constant matrix, serves every grid, ``i`` and
    plant (a re-used solver gets new bounds only, as :class:`FamilyLP`).

    Why the rows suffice: the LP is one-dimensional, its feasible set is ``[max(0, max
    lower), min upper]``, fixed by the largest lower and the smallest upper limit alone, so
    the LP over a subset containing both has the same feasible set, optimum and status as
    the LP over every row (2 x 2048 + 2 for problems/mrc_lowpass.toml).

    References
    ----------
    .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a
       nanopositioning stage using modified repetitive control", IEEE Transactions on
       Automation Science and Engineering, 2015.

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
        """The process's problem with ``rows`` slots (:func:`synth.solve.cache.cached`).

        Parameters
        ----------
        rows : int, default FAMILY_ROWS
            Grid rows kept per side.
        """
        return cached(("mrc_lowpass.FamilyRowsLP", int(rows)), lambda: cls(rows))

    def solve(self, bound, omega, i: int, lam: float, omega_h: float, *, solver: str,
              solver_options=None):
        """Solve for exponent ``i`` on the grid ``omega`` (rad/sample, excluding 0); returns
        ``(SolveResult, a or None)`` as :meth:`FamilyLP.solve`.

        Parameters
        ----------
        bound : array_like
            ``B(omega) > 0`` on ``omega``.
        omega : array_like
            Grid (rad/sample, excluding 0).
        i : int
            Exponent of the family.
        lam : float
            Roll-off bound.
        omega_h : float
            Roll-off frequency (rad/sample).
        solver : str
            CVXPY solver.
        solver_options : dict, optional
            Passed to :func:`synth.solve.solve`.
        """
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

