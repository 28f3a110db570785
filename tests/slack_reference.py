"""An independent reference for the largest-slack probe of the mrc_lowpass FIR search.

The same LP as synth/tasks/mrc_lowpass/slack.py (docstring), written another way and solved
by another solver: in the full taps ``h = [h_0 .. h_M]`` with the equality ``q(0) = 1`` kept
as a constraint and the rows ``q(omega_j) = a_j h`` from the cosines
(:func:`~synth.filters.lowpass.fir_response`), each normalised by the norm of its
coefficients in ``z = (h_1 .. h_M)`` once ``h_0 = 1 - 2 sum z`` is substituted
(``a_jk - 2 a_j0``: the distance in ``z``, the same ``t``), solved by HiGHS
(``scipy.optimize.linprog``, a simplex: a vertex, to ~1e-9) instead of Clarabel.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from synth.filters.lowpass import fir_response


def reference_slack(omega, upper, lower, m_half: int, *, omega_h: float, lam: float):
    """``(t*, half taps)`` of ``max t`` s.t. every row of ``lower <= q <= upper`` and
    ``|q(omega_h)| <= lam`` holds with slack ``t`` (normalised), ``q(0) = 1``, ``t <= 1``."""
    basis = np.eye(m_half + 1)
    eq = np.r_[1.0, 2.0 * np.ones(m_half)]                     # q(0) = eq h
    rows = np.vstack([fir_response(basis, omega), fir_response(basis, [omega_h])])
    up = np.r_[np.asarray(upper, dtype=float), lam]
    lo = np.r_[np.asarray(lower, dtype=float), -lam]
    n = np.linalg.norm(rows[:, 1:] - 2.0 * rows[:, :1], axis=1)  # q's coefficients of z
    a_ub = np.vstack([np.c_[rows, n], np.c_[-rows, n]])
    b_ub = np.r_[up, -lo]
    c = np.r_[np.zeros(m_half + 1), -1.0]
    res = linprog(c, A_ub=a_ub, b_ub=b_ub, A_eq=np.r_[eq, 0.0][None], b_eq=[1.0],
                  bounds=[(None, None)] * (m_half + 1) + [(None, 1.0)], method="highs")
    assert res.status == 0, res.message
    return -res.fun, res.x[:-1]
