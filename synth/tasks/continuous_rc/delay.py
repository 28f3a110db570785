"""Delay offset ``delta`` of Eielsen et al. [1]_ Sec. 4.2.2 (Table 4) and the BBD clock (eq. 27).

With ``tilde_tau_p = tau_p - delta`` the numerator of the sensitivity (eq. 9)
contains ``Z(s) = 1 - Q(s) e^{-tilde_tau_p s}``; in steady state ``Z r`` is
``r(t) - (q * r)(t + delta)``.  ``delta*`` minimises the L2 norm of ``Z r`` over
one period.  For a ``tau_p``-periodic ``r`` with Fourier coefficients ``c_k``
this is exactly (Parseval)

    J(delta)^2 = tau_p * sum_k |1 - Q(j k w_p) e^{j k w_p delta}|^2 |c_k|^2 ,

evaluated here as the exact periodic steady state of ``Z`` on the modified triangle
sampled with ``points`` samples per period
(:func:`synth.harness.steady_state.periodic_steady_state`, the shared one).

References
----------
.. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning" (docs/references.md).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy import optimize

from ...harness.signals import modified_triangle
from ...harness.steady_state import periodic_steady_state
from ...lti import butterworth

__all__ = ["bbd_clock_hz", "delay_cost", "optimal_delta"]


def delay_cost(delta_s, scan_hz, q, *, linear_range_um=27.0, h=0.9, points=8192):
    """``J(delta)`` (Sec. 4.2.2) as an rms over one period (um).

    The rms of ``Z r`` in steady state, ``Z(s) = 1 - Q(s) e^{delta s}`` (the advance
    ``delta`` of the module docstring), for the modified triangle sampled at
    ``points`` samples per period: :func:`~synth.harness.steady_state.periodic_steady_state`
    with ``Z`` on the bins ``k w_p``.

    Parameters
    ----------
    delta_s : float or array_like
    scan_hz : float
        Fundamental ``f_p``.
    q : ContinuousTF
        The filter ``Q(s)``.
    linear_range_um, h : float
        The modified triangle (Sec. 5.2): ``2 lambda`` and ``h = lambda/alpha``.
    points : int
        Samples per period used for the harmonics.

    Examples
    --------
    Without a delay offset, ``Q = 1`` leaves nothing; ``Q = 0`` leaves the reference:

    >>> from synth.lti import ContinuousTF
    >>> delay_cost(0.0, 25.0, ContinuousTF([1.0], [1.0]), points=64)
    0.0
    >>> r = modified_triangle(30.0, 25.0, 25.0 * 64, 0.9)
    >>> bool(np.isclose(delay_cost(0.0, 25.0, ContinuousTF([0.0], [1.0]), points=64),
    ...                 np.sqrt(np.mean(r ** 2))))
    True
    """
    fs = float(scan_hz) * int(points)
    r = modified_triangle(linear_range_um / h, scan_hz, fs, h, n_periods=1)

    def z(d):
        return lambda w: 1.0 - q.frequency_response(w * fs) * np.exp(1j * w * fs * d)

    d = np.atleast_1d(np.asarray(delta_s, dtype=float))
    out = np.array([periodic_steady_state(z(x), r, fs_hz=fs, scan_hz=scan_hz).e_rms
                    for x in d])
    return out if np.ndim(delta_s) else float(out[0])


def optimal_delta(scan_hz, order, omega_Q_rad_s, *, linear_range_um=27.0, h=0.9,
                  points=8192) -> float:
    """``delta*`` minimising ``J(delta)`` for a Butterworth ``Q`` (Table 4).

    Starts from the DC group delay of ``Q`` and refines by Brent in
    ``[0.5, 1.5]`` times it (``delta in (0, tau_p)`` as the seed requires).

    Parameters
    ----------
    scan_hz : float
        Fundamental ``f_p`` (Hz).
    order : int
        Order ``n_r`` of ``Q``.
    omega_Q_rad_s : float
        Cutoff of ``Q`` (rad/s).
    linear_range_um : float
        ``2 lambda`` of the modified triangle (um).
    h : float
        ``lambda/alpha`` of the modified triangle.
    points : int
        Samples per period.

    References
    ----------
    .. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
       repetitive control: application in nanopositioning" (docs/references.md).

    Examples
    --------
    Eielsen et al. [1]_ Table 4, 25 Hz: 3.07709e-4 s for the 6th-order Q at 2 pi 2000 rad/s:

    >>> d = optimal_delta(25.0, 6, 2 * np.pi * 2000)
    >>> abs(d / 3.07709e-4 - 1) < 0.015
    True

    It depends on ``Q`` and the scan only, not on the plant: computed once per arguments
    and process (a batch of perturbed plants asks for the same ones).
    """
    return _optimal_delta(float(scan_hz), int(order), float(omega_Q_rad_s),
                          float(linear_range_um), float(h), int(points))


@lru_cache(maxsize=256)
def _optimal_delta(scan_hz, order, omega_Q_rad_s, linear_range_um, h, points) -> float:
    q = butterworth(order, omega_Q_rad_s)
    # group delay at DC: -d(phase)/d(omega) = a1/a0 - b1/b0 for the monic den, constant num
    gd0 = float(q.den[-2] / q.den[-1])
    lo, hi = 0.5 * gd0, min(1.5 * gd0, 0.999 / scan_hz)
    res = optimize.minimize_scalar(
        lambda d: delay_cost(d, scan_hz, q, linear_range_um=linear_range_um, h=h, points=points),
        bounds=(lo, hi), method="bounded", options={"xatol": 1e-13})
    return float(res.x)


def bbd_clock_hz(total_delay_s, stages: int = 1024) -> float:
    """Clock of an ``N``-stage bucket-brigade device giving ``tau = N/(2 f_cp)`` (eq. 27).

    Parameters
    ----------
    total_delay_s : float
        The delay ``tau`` (s).
    stages : int
        ``N``.

    Examples
    --------
    >>> bbd_clock_hz(0.04, 1024)       # 25 Hz period, no offset
    12800.0
    """
    return float(stages / (2.0 * total_delay_s))
