"""The probe of the FIR cutoff search as a program with a strict interior: the largest slack.

For a passband of ``k`` grid points :func:`~.fir_search.design_fir` asks whether a zero-phase
FIR ``[h_M .. h_0 .. h_M]`` meets ``q(0) = 1``, ``lower_j <= q(omega_j) <= upper_j`` and
``|q(omega_h)| <= lam``.  Asked as a feasibility LP, the question has no strict interior at
the edge of feasibility (the largest feasible ``k`` and the next one), and an interior-point
solver stalls there: Clarabel's ``user_limit`` on problems/mrc_lowpass_frd_family.toml at
``omega_c = 1.947787``, a set empty by 1.3e-5.  Each probe is instead the LP

.. math::

    \\max_{z, t} \\; t \\quad \\text{s.t.} \\quad
    \\frac{d_j z - (u_j - 1)}{\\|d_j\\|} \\le -t, \\quad
    \\frac{(l_j - 1) - d_j z}{\\|d_j\\|} \\le -t, \\quad (\\text{roll-off rows alike}), \\quad
    t \\le 1

in ``z = (h_1 .. h_M)``, ``h_0 = 1 - 2 sum z`` (so ``q(0) = 1`` holds by construction):
``q(omega) = 1 + d(omega) z`` with ``d_k(omega) = -4 sin^2(k omega / 2)``.  Each row is
divided by its norm, so ``t`` is the distance (in ``z``) of the taps from every constraint's
hyperplane: ``t*`` is the radius of the largest ball in the feasible set (its Chebyshev
centre).  Any ``z`` with a small enough ``t`` is strictly feasible and ``t <= 1`` bounds the
objective: the LP has a strict interior and an optimum for every ``k``, and the probe is
feasible iff ``t* >= 0``.  Eliminating ``q(0) = 1`` matters near DC: there the rows
``q(omega_j) <= 1`` are nearly parallel to ``q(0) = 1`` in ``h``; in ``z`` they are rows of
size ``omega_j^2``, normalised to ``O(1)`` (the curvature at DC) and computed from
``sin^2`` without cancellation.

Decision (:func:`decided_feasible`): feasible iff ``t* > SLACK_TOL``.  A probe with
``|t*| <= SLACK_TOL`` lies within 100 times Clarabel's tolerances (``1e-8``) of the edge,
where machines may round either way; it is taken as infeasible, on every machine alike.
The cutoff found is then that of the constraints tightened by ``SLACK_TOL`` (in ``z``):
conservative by at most one grid point, and only when some ``t*`` falls in
``(0, SLACK_TOL]``.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from ...solve import solve
from ...solve.cache import cached

__all__ = ["SLACK_TOL", "SlackLP", "decided_feasible", "half_taps", "merge_frequencies",
           "reduced_rows", "set_bounds", "slack_program"]

#: ``t*`` above which a probe is feasible (in the taps ``z``; 100 x Clarabel's ``1e-8``).
SLACK_TOL = 1e-6


def decided_feasible(t) -> bool:
    """Whether a probe whose largest slack is ``t`` counts as feasible: ``t > SLACK_TOL``.

    Parameters
    ----------
    t : float or None
        ``t*`` (``None``: not solved, infeasible).

    Examples
    --------
    >>> decided_feasible(1e-3), decided_feasible(5e-7), decided_feasible(-1e-3)
    (True, False, False)
    """
    return t is not None and bool(t > SLACK_TOL)


def reduced_rows(omega, m_half: int) -> np.ndarray:
    """``d(omega)``: ``q(omega) = 1 + d(omega) z`` for the taps ``z = (h_1 .. h_M)``.

    ``q = h_0 + 2 sum_k h_k cos(k omega)`` with ``h_0 = 1 - 2 sum_k h_k`` is
    ``1 - 4 sum_k h_k sin^2(k omega / 2)``.

    Parameters
    ----------
    omega : array_like
        Frequencies (rad/sample).
    m_half : int
        ``M``.

    Examples
    --------
    >>> reduced_rows([np.pi], 2).round(12).tolist()
    [[-4.0, -0.0]]
    """
    k = np.arange(1, int(m_half) + 1)
    return -4.0 * np.sin(0.5 * np.outer(np.atleast_1d(np.asarray(omega, dtype=float)), k)) ** 2


def half_taps(z) -> np.ndarray:
    """``[h_0, h_1 .. h_M]`` of the reduced taps ``z`` (``q(0) = 1``).

    Parameters
    ----------
    z : array_like
        ``(h_1 .. h_M)``.

    Examples
    --------
    >>> half_taps([0.25]).tolist()
    [0.5, 0.25]
    """
    z = np.asarray(z, dtype=float)
    return np.r_[1.0 - 2.0 * z.sum(), z]


def merge_frequencies(omega, upper, lower):
    """One row per frequency: the grid's distinct ``omega``, the smallest ``upper`` and the
    largest ``lower`` of each (a family of measurements repeats every frequency once per
    member; equal rows with other bounds are implied by the tightest, so the LP is the same).

    Parameters
    ----------
    omega : array_like
        Frequencies (rad/sample), repeats allowed.
    upper, lower : array_like
        Bounds on ``q`` at ``omega``.

    Examples
    --------
    >>> w, u, l = merge_frequencies([1.0, 2.0, 1.0], [0.9, 1.0, 0.8], [-0.9, 0.1, -0.5])
    >>> w.tolist(), u.tolist(), l.tolist()
    ([1.0, 2.0], [0.8, 1.0], [-0.5, 0.1])
    """
    omega, inverse = np.unique(np.asarray(omega, dtype=float), return_inverse=True)
    up = np.full(omega.size, np.inf)
    lo = np.full(omega.size, -np.inf)
    np.minimum.at(up, inverse, np.asarray(upper, dtype=float))
    np.maximum.at(lo, inverse, np.asarray(lower, dtype=float))
    return omega, up, lo


def _norms(rows) -> np.ndarray:
    n = np.linalg.norm(rows, axis=-1)
    if np.any(n == 0.0):
        raise ValueError("omega: expected frequencies in (0, 2 pi) (q(0) = 1 is fixed), "
                         "got a multiple of 2 pi")
    return n


def slack_program(rows, rolloff_row, size: int, m_half: int):
    """``(problem, z, t, parameters)``: the largest-slack LP of the module docstring.

    ``rows`` (``size x M``) and ``rolloff_row`` (``M``) are the normalised ``d_j / ||d_j||``,
    constants or :class:`cvxpy.Parameter` s; the parameters ``upper``, ``lower`` (``size``)
    and ``rolloff_upper``, ``rolloff_lower`` are the normalised right-hand sides
    ``(u_j - 1)/||d_j||``, ``(l_j - 1)/||d_j||``.

    Parameters
    ----------
    rows : ndarray or cvxpy.Parameter, shape (size, m_half)
    rolloff_row : ndarray or cvxpy.Parameter, shape (m_half,)
    size : int
        Number of rows.
    m_half : int
        ``M``, the unknowns ``z``.
    """
    z = cp.Variable(m_half, name="z")
    t = cp.Variable(name="t")
    par = {"upper": cp.Parameter(size, name="upper"), "lower": cp.Parameter(size, name="lower"),
           "rolloff_upper": cp.Parameter(name="rolloff_upper"),
           "rolloff_lower": cp.Parameter(name="rolloff_lower")}
    q, qh = rows @ z, rolloff_row @ z
    cons = [q + t <= par["upper"], q - t >= par["lower"],
            qh + t <= par["rolloff_upper"], qh - t >= par["rolloff_lower"], t <= 1.0]
    problem = cp.Problem(cp.Maximize(t), cons)
    if not problem.is_dpp():  # a developer error
        raise RuntimeError("slack_program: the problem is not DPP")
    return problem, z, t, par


def set_bounds(par: dict, norms, rolloff_norm: float, upper, lower, lam: float) -> None:
    """Set the normalised right-hand sides of :func:`slack_program` from the bounds on ``q``
    (``lower <= q <= upper`` on the rows, ``|q(omega_h)| <= lam``).

    Parameters
    ----------
    par : dict
        The parameters of :func:`slack_program`.
    norms : ndarray
        ``||d_j||`` of the rows.
    rolloff_norm : float
        ``||d(omega_h)||``.
    upper, lower : array_like
        Bounds on ``q`` on the rows.
    lam : float
        Roll-off bound.
    """
    par["upper"].value = (np.asarray(upper, dtype=float) - 1.0) / norms
    par["lower"].value = (np.asarray(lower, dtype=float) - 1.0) / norms
    par["rolloff_upper"].value = (lam - 1.0) / rolloff_norm
    par["rolloff_lower"].value = (-lam - 1.0) / rolloff_norm


class SlackLP:
    """The largest-slack LP of every row of a grid (rows constant, bounds parameters; DPP).

    Parameters
    ----------
    omega : array_like
        Distinct frequencies (rad/sample, in ``(0, pi]``; :func:`merge_frequencies`).
    m_half : int
    omega_h : float
        Roll-off frequency.

    Examples
    --------
    ``q(0) = 1`` and ``|q| <= 1`` on the grid, ``|q(pi)| <= 0``, ``M = 1``: ``q = cos^2``
    (``h = [1/2, 1/4]``) is the only point, so the largest slack is 0:

    >>> w = np.linspace(0.1, np.pi, 40)
    >>> lp = SlackLP(w, 1, np.pi)
    >>> res, t, h = lp.solve(np.ones(40), -np.ones(40), 0.0, solver="CLARABEL", context="")
    >>> res.status, round(t, 6) + 0.0, np.round(h, 6).tolist()
    ('optimal', 0.0, [0.5, 0.25])
    """

    def __init__(self, omega, m_half: int, omega_h: float):
        self.omega = np.asarray(omega, dtype=float)
        d = reduced_rows(self.omega, m_half)
        dh = reduced_rows([omega_h], m_half)[0]
        self.norms, self.rolloff_norm = _norms(d), float(_norms(dh))
        self.rows, self.rolloff_row = d / self.norms[:, None], dh / self.rolloff_norm
        self.problem, self.z, self.t, self.par = slack_program(
            self.rows, self.rolloff_row, self.omega.size, int(m_half))

    @classmethod
    def reused(cls, omega, m_half: int, omega_h: float) -> SlackLP:
        """The process's problem for this grid (:func:`synth.solve.cache.cached`).

        Parameters
        ----------
        omega : array_like
            Distinct frequencies (rad/sample).
        m_half : int
            ``M``.
        omega_h : float
            Roll-off frequency (rad/sample).
        """
        omega = np.asarray(omega, dtype=float)
        key = ("mrc_lowpass.SlackLP", omega.tobytes(), int(m_half), float(omega_h))
        return cached(key, lambda: cls(omega, m_half, omega_h))

    def solve(self, upper, lower, lam: float, *, solver: str, solver_options=None,
              context: str):
        """``(SolveResult, t*, half taps)`` for ``lower <= q <= upper``, ``|q(omega_h)| <=
        lam`` (``t*`` and the taps ``None`` unless the solve succeeded).

        Parameters
        ----------
        upper, lower : array_like
            Bounds on ``q`` on the grid.
        lam : float
            Roll-off bound.
        solver : str
            CVXPY solver.
        solver_options : dict, optional
            Passed to :func:`synth.solve.solve`.
        context : str
            Names the solve in errors.

        Raises
        ------
        SynthesisError
            The solver failed (:func:`synth.solve.solve`).
        """
        set_bounds(self.par, self.norms, self.rolloff_norm, upper, lower, lam)
        res = solve(self.problem, solver=solver, solver_options=solver_options,
                    context=context)
        if not res.success:
            return res, None, None
        return res, float(self.t.value), half_taps(self.z.value)
