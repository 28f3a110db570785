"""The certificate's functions of Eielsen et al. [1]_ as rational functions of ``s``, for the
proofs over the continuum (:func:`synth.certify.continuum_s.imaginary_axis_check`).

With ``L = C W_r G W_a = L_n/L_d`` (eq. 6, 8) and ``P = L_d + L_n``, ``T-bar = L_n/P`` and
``S-bar = L_d/P``; ``w_G = W_n/W_d`` (eq. 4), ``Q = Q_n/Q_d``, ``R = R_n/R_d``.  Then

* eq. (21): ``|w_G T-bar| = |W_n/W_d| |L_n/P|``;
* eq. (10): ``|Q - T-bar R| = |(Q_n P R_d - L_n R_n Q_d)/(Q_d P R_d)|`` (``R_d = Q_d``, as for
  every ``R`` of this task, gives ``|(Q_n P - L_n R_n)/(Q_d P)|``);
* eq. (14): that plus ``|T-bar w_T R| = |L_n/P| |L_d/P| |W_n/W_d| |R_n/R_d|`` (``w_T = |S-bar
  w_G|``, eq. 16).

The delay ``e^{-tau s}`` of eq. (5) has unit modulus on the imaginary axis and does not
appear.  Each function is a list of terms, each a list of ``(num, den)`` factors
(descending powers of ``s``).

References
----------
.. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning" (docs/references.md).
"""

from __future__ import annotations

import numpy as np

from ...filters.analog import filter_tf
from ...lti import ContinuousTF
from ...plant import require_model
from .damping import law_tf

__all__ = ["eq10_term", "eq14_terms", "eq21_terms", "loop_polynomials"]


def loop_polynomials(spec, ki: float, omega_c_rad_s: float) -> tuple[np.ndarray, np.ndarray]:
    """``(L_n, L_d)`` of ``L = C W_r G W_a`` for ``spec``'s model and law.

    Parameters
    ----------
    spec : CRCSpec
    ki : float
        The law's integral gain.
    omega_c_rad_s : float
        The filters' cutoff (rad/s).

    Examples
    --------
    >>> from synth.problem import load_problem
    >>> from pathlib import Path
    >>> import synth
    >>> root = Path(synth.__file__).resolve().parents[1]
    >>> s = load_problem(root / "problems" / "continuous_rc.toml").spec
    >>> ln, ld = loop_polynomials(s, 8380.0, 2 * np.pi * 744.0)
    >>> len(ln) - 1, len(ld) - 1          # PI (1/1), two 2nd-order filters, G (0/2)
    (1, 7)
    """
    model = require_model(spec.plant, needed_for="the certificate over the continuum (the "
                                                 "loop's polynomials)")
    w = filter_tf(spec.filter_order, omega_c_rad_s)
    ol = law_tf(spec.law, spec.kp, ki) * w * model * w
    return np.asarray(ol.num, dtype=float), np.asarray(ol.den, dtype=float)


def eq21_terms(loop, w_g: ContinuousTF) -> list:
    """``|w_G T-bar|`` (Eielsen et al. [1]_ eq. 21) as one term.

    Parameters
    ----------
    loop : (ndarray, ndarray)
        ``(L_n, L_d)`` of :func:`loop_polynomials`.
    w_g : ContinuousTF
        ``w_G(s)``.
    """
    ln, ld = loop
    return [[(w_g.num, w_g.den), (ln, np.polyadd(ld, ln))]]


def eq10_term(loop, q: ContinuousTF, r: ContinuousTF) -> list:
    """``|Q - T-bar R|`` (Eielsen et al. [1]_ eq. 10) as a list of factors (one term).

    Parameters
    ----------
    loop : (ndarray, ndarray)
        ``(L_n, L_d)`` of :func:`loop_polynomials`.
    q : ContinuousTF
        ``Q(s)``.
    r : ContinuousTF
        ``R(s)``.
    """
    ln, ld = loop
    p = np.polyadd(ld, ln)
    qn, qd, rn, rd = (np.asarray(x, dtype=float) for x in (q.num, q.den, r.num, r.den))
    if qd.shape == rd.shape and np.allclose(qd, rd, rtol=1e-14, atol=0.0):
        return [(np.polysub(np.polymul(qn, p), np.polymul(ln, rn)), [1.0]), ([1.0], qd),
                ([1.0], p)]
    num = np.polysub(np.polymul(qn, np.polymul(p, rd)), np.polymul(ln, np.polymul(rn, qd)))
    return [(num, [1.0]), ([1.0], qd), ([1.0], p), ([1.0], rd)]


def eq14_terms(loop, q: ContinuousTF, r: ContinuousTF, w_g: ContinuousTF) -> list:
    """``|Q - T-bar R| + |T-bar w_T R|``, ``w_T = |S-bar w_G|`` (Eielsen et al. [1]_ eq. 14, 16).

    Parameters
    ----------
    loop : (ndarray, ndarray)
        ``(L_n, L_d)`` of :func:`loop_polynomials`.
    q : ContinuousTF
        ``Q(s)``.
    r : ContinuousTF
        ``R(s)``.
    w_g : ContinuousTF
        ``w_G(s)``.
    """
    ln, ld = loop
    p = np.polyadd(ld, ln)
    return [eq10_term(loop, q, r), [(ln, p), (ld, p), (w_g.num, w_g.den), (r.num, r.den)]]
