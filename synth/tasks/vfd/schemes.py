"""The loop of Li et al. [1]_ Fig. 1 and its four schemes (Table I) on the shared harness.

Baseline: PI ``C_f(z) = kp + ki Ts/(z - 1)`` around the plant of eq. (26); ``T = P C_f /
(1 + P C_f)``; ``C_i`` the ZPETC inverse of ``T`` (eq. 17-18,
:func:`synth.filters.zpetc.zpetc`) with phase lead ``z^m`` so that
``z^m C_i T = B_u B_f / beta^2`` (eq. 22).  The RC output is added
to the reference of the closed loop (``C_i`` inverts the closed loop), and the RC path is

.. math::  L = k_c z^m C_i \\frac{F z^{-\\tilde N}}{1 - F z^{-\\tilde N}}, \\qquad
           S = \\frac{S_0 (1 - F z^{-\\tilde N})}{1 - F z^{-\\tilde N}(1 - k_c z^m C_i T)}

(eq. 19).  ``F`` has taps ``f_n``, ``n = n1..n2`` (non-causal for ``n1 < 0``), so with
``b(z^-1) = sum f_n z^-(n - n1)``: ``F z^-N = z^-(N + n1) b``.  As harness stages:

* ``Stage.loop(b, delay = N + n1)``: ``1/(1 - F z^-N)``;
* ``Stage.filter(b * C_i.b, C_i.a, delay = N + n1 - m, gain = kc)``: ``kc z^m C_i F z^-N``
  (the paper's "delay term ``z^{-N+m}``" absorbing the phase lead and ``F``'s non-causal taps).

Schemes: ``RC`` -- ``F = q(z)``, ``N = round(N)``; ``LIFRC`` -- ``F = L(z, d) q(z)`` (Lagrange
eq. 24-25, order M), ``N = floor(N) - 1``, ``d = N - floor(N) + 1 in [1, 2)``; ``FDFRC`` --
``F = F(z, d)``, ``N = floor(N)``, ``d = N - floor(N) in [0, 1)``; ``PI`` -- no RC.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import ProblemError
from ...filters.farrow import vfd_taps
from ...filters.lagrange import lagrange_taps
from ...filters.zpetc import ZPETC
from ...harness.stages import Stage
from ...lti import fir_response

__all__ = ["FRACTIONAL_SCHEMES", "SchemeFilter", "scheme_filter", "delay_line_error",
           "rc_stages"]

FRACTIONAL_SCHEMES = ("PI", "RC", "LIFRC", "FDFRC")


@dataclass(frozen=True)
class SchemeFilter:
    """The filter and delay of one scheme at one ``N = fs/f_d``.

    Attributes
    ----------
    scheme : str
    taps : ndarray
        ``f_n`` for ``n = n1 ..`` (the zero-phase part, before the delay line).
    n1 : int
    delay : int
        ``N~`` (round, floor - 1 or floor of ``N``).
    d : float or None
        Fractional delay the filter provides (None for RC).
    """

    scheme: str
    taps: np.ndarray
    n1: int
    delay: int
    d: float | None

    def response(self, omega) -> np.ndarray:
        """``sum_n f_n e^{-j omega n}``, ``n = n1 ..`` (:func:`synth.lti.fir_response`).

        Parameters
        ----------
        omega : array_like
            Frequencies (rad/sample).
        """
        return fir_response(self.taps, omega, first_index=self.n1)


def scheme_filter(scheme: str, n_period: float, *, q_taps, G=None, n1_vfd: int = -1,
                  lagrange_order: int = 3) -> SchemeFilter:
    """The filter of ``scheme`` at ``N = n_period`` samples per period (Table I).

    Parameters
    ----------
    scheme : {"RC", "LIFRC", "FDFRC"}
    n_period : float
        ``N = fs/f_d``, samples per period (fractional).
    q_taps : array_like
        Zero-phase low-pass ``q(z)``, odd length.
    G : array_like, optional
        The Farrow matrix (FDFRC only).
    n1_vfd : int, default -1
        First tap index of ``F(z, d)``.
    lagrange_order : int, default 3
        ``M`` of LIFRC's Lagrange filter.
    """
    q = np.asarray(q_taps, dtype=float)
    nq = -(q.size - 1) // 2
    if scheme == "RC":
        return SchemeFilter("RC", q, nq, int(np.floor(n_period + 0.5)), None)
    if scheme == "LIFRC":
        nt = int(np.floor(n_period)) - 1
        d = float(n_period - nt)
        return SchemeFilter("LIFRC", np.convolve(lagrange_taps(d, lagrange_order), q), nq, nt, d)
    if scheme == "FDFRC":
        if G is None:
            raise ValueError("FDFRC needs the designed G")
        nt = int(np.floor(n_period))
        d = float(n_period - nt)
        return SchemeFilter("FDFRC", vfd_taps(G, d), n1_vfd, nt, d)
    raise ValueError(f"scheme: expected one of RC, LIFRC, FDFRC, got {scheme!r}")


def delay_line_error(filt: SchemeFilter, m: int) -> str | None:
    """Why the plug-in path of ``filt`` cannot be built with phase lead ``m``, or ``None``.

    The delay line ``z^-N~`` must hold the filter's ``-n1`` non-causal taps and the lead:
    ``N~ + n1 >= max(m, 1)`` (Li et al. Fig. 1, eq. 18).

    Parameters
    ----------
    filt : SchemeFilter
    m : int
        Phase lead of ``z^m C_i``.

    Examples
    --------
    >>> f = scheme_filter("FDFRC", 7.5, q_taps=[0.25, 0.5, 0.25], G=np.zeros((6, 11)))
    >>> delay_line_error(f, 6) is None
    True
    >>> delay_line_error(f, 7)[-32:]
    'phase lead m = 7 (needs N~ >= 8)'
    """
    need = max(m, 1) - filt.n1
    if filt.delay >= need:
        return None
    return (f"{filt.scheme}: the delay line of N~ = {filt.delay} samples is too short for the "
            f"filter's {-filt.n1} non-causal taps and the phase lead m = {m} "
            f"(needs N~ >= {need})")


def rc_stages(filt: SchemeFilter, inverse: ZPETC, kc: float) -> list[Stage]:
    """The RC path ``L = kc z^m C_i F z^-N / (1 - F z^-N)`` as two harness stages.

    Parameters
    ----------
    filt : SchemeFilter
    inverse : synth.filters.zpetc.ZPETC
        ``C_i`` with its lead ``m``.
    kc : float
        RC gain.
    """
    d_loop = filt.delay + filt.n1
    d_out = d_loop - inverse.m
    msg = delay_line_error(filt, inverse.m)
    if msg is not None:
        raise ProblemError(f"{msg}; lower scan_hz")
    return [Stage.loop(filt.taps, delay=d_loop),
            Stage.filter(np.convolve(filt.taps, inverse.b), inverse.a, delay=d_out, gain=kc)]
