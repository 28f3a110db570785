"""The loop of seed 000 Fig. 1 and its four schemes (Table I) on the shared harness.

Baseline: PI ``C_f(z) = kp + ki Ts/(z - 1)`` around the plant of eq. (26); ``T = P C_f /
(1 + P C_f)``; ``C_i`` the ZPETC inverse of ``T`` (eq. 17-18, :func:`synth.lti.zpetc`) with
phase lead ``z^m`` so that ``z^m C_i T = B_u B_f / beta^2`` (eq. 22).  The RC output is added
to the reference of the closed loop (``C_i`` inverts the closed loop), and the RC path is

.. math::  L = k_c z^m C_i \\frac{F z^{-\\tilde N}}{1 - F z^{-\\tilde N}}, \\qquad
           S = \\frac{S_0 (1 - F z^{-\\tilde N})}{1 - F z^{-\\tilde N}(1 - k_c z^m C_i T)}

(eq. 19).  ``F`` has taps ``f_n``, ``n = n1..n2`` (non-causal for ``n1 < 0``), so with
``b(z^-1) = sum f_n z^-(n - n1)``: ``F z^-N = z^-(N + n1) b``.  As harness stages:

* ``Stage.loop(b, delay = N + n1)``: ``1/(1 - F z^-N)``;
* ``Stage.filter(b * C_i.b, C_i.a, delay = N + n1 - m, gain = kc)``: ``kc z^m C_i F z^-N``
  (the seed's "delay term ``z^{-N+m}``" absorbing the phase lead and ``F``'s non-causal taps).

Schemes: ``RC`` -- ``F = q(z)``, ``N = round(N)``; ``LIFRC`` -- ``F = L(z, d) q(z)`` (Lagrange
eq. 24-25, order M), ``N = floor(N) - 1``, ``d = N - floor(N) + 1 in [1, 2)``; ``FDFRC`` --
``F = F(z, d)``, ``N = floor(N)``, ``d = N - floor(N) in [0, 1)``; ``PI`` -- no RC.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ...errors import ProblemError
from ...harness.plugin_loop import PluginLoop
from ...harness.stages import Stage
from ...harness.statespace import pi_state_space
from ...lti import ZPETC, feedback, pi_controller, require_stable_loop, zpetc
from .spec import VFDSpec
from .wls import vfd_taps

__all__ = ["FRACTIONAL_SCHEMES", "LoopSetup", "SchemeFilter", "lagrange_taps", "scheme_filter",
           "rc_stages", "fir_response"]

FRACTIONAL_SCHEMES = ("PI", "RC", "LIFRC", "FDFRC")


def lagrange_taps(d: float, order: int = 3) -> np.ndarray:
    """``A_k = prod_{i != k} (d - i)/(k - i)``, ``k = 0..M``: ``L(z, d) = sum A_k z^-k`` (eq. 25).

    Examples
    --------
    >>> (lagrange_taps(1.0) + 0.0).tolist()   # an integer delay is exact
    [0.0, 1.0, 0.0, 0.0]
    >>> float(lagrange_taps(1.5).sum())   # unity DC gain
    1.0
    """
    a = np.ones(order + 1)
    for k in range(order + 1):
        for i in range(order + 1):
            if i != k:
                a[k] *= (d - i) / (k - i)
    return a


def fir_response(taps, n1: int, omega) -> np.ndarray:
    """``sum_n f_n e^{-j omega n}``, ``n = n1 .. n1 + len(taps) - 1``."""
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    n = np.arange(n1, n1 + len(taps))
    return np.exp(-1j * np.outer(omega, n)) @ np.asarray(taps, dtype=float)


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
        return fir_response(self.taps, self.n1, omega)


def scheme_filter(scheme: str, n_period: float, *, q_taps, G=None, n1_vfd: int = -1,
                  lagrange_order: int = 3) -> SchemeFilter:
    """The filter of ``scheme`` at ``N = n_period`` samples per period (Table I)."""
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


def rc_stages(filt: SchemeFilter, inverse: ZPETC, kc: float) -> list[Stage]:
    """The RC path ``L = kc z^m C_i F z^-N / (1 - F z^-N)`` as two harness stages."""
    d_loop = filt.delay + filt.n1
    d_out = d_loop - inverse.m
    if d_loop < 1 or d_out < 0:
        raise ProblemError(
            f"{filt.scheme}: the delay line of N~ = {filt.delay} samples is too short for the "
            f"filter's {-filt.n1} non-causal taps and the phase lead m = {inverse.m} "
            f"(needs N~ >= {inverse.m - filt.n1}); lower scan_hz")
    return [Stage.loop(filt.taps, delay=d_loop),
            Stage.filter(np.convolve(filt.taps, inverse.b), inverse.a, delay=d_out, gain=kc)]


class LoopSetup:
    """Plant, baseline PI loop, its ZPETC inverse and the frequency functions of eq. (19-22).

    Raises
    ------
    ProblemError
        When the baseline PI loop is unstable (Theorem 1 assumes it stable).
    """

    def __init__(self, spec: VFDSpec):
        self.spec = spec
        self.fs_hz = spec.fs_hz
        self.controller_tf = pi_controller(spec.kp, spec.ki, spec.fs_hz)
        self.rho = require_stable_loop(spec.plant, self.controller_tf,
                                       what="baseline PI loop (seed 000 Theorem 1)")
        self.closed_loop = feedback(spec.plant, self.controller_tf)
        self.inverse = zpetc(self.closed_loop, normalisation="beta")
        self.kc = spec.kc

    def hz(self, omega):
        return np.asarray(omega) * self.fs_hz / (2 * np.pi)

    def h0(self, omega) -> np.ndarray:
        """``z^m C_i T = B_u B_f / beta^2`` on the unit circle (eq. 22), real in [0, 1]."""
        return self.inverse.product_response(omega)

    def loop_factor(self, omega) -> np.ndarray:
        """``|1 - kc z^m C_i T|``: the part of eq. (21) that does not depend on ``F``."""
        return np.abs(1.0 - self.kc * self.h0(omega))

    @cached_property
    def controller_ss(self):
        return pi_state_space(self.spec.kp, self.spec.ki, self.fs_hz)

    def plugin_loop(self, filt: SchemeFilter | None) -> PluginLoop:
        """The harness loop of one scheme (``None``: PI alone)."""
        rc = () if filt is None else rc_stages(filt, self.inverse, self.kc)
        return PluginLoop(self.spec.plant, self.controller_ss, rc=rc, inject="reference",
                          fs_hz=self.fs_hz)

    def small_gain(self, filt: SchemeFilter, omega) -> np.ndarray:
        """``|F z^-N (1 - kc z^m C_i T)| = |F| |1 - kc B_u B_f/beta^2|`` (eq. 21)."""
        return np.abs(filt.response(omega)) * self.loop_factor(omega)
