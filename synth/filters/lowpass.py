"""The zero-phase low-pass ``q(z, z^-1)``: the ``(a z^-1 + b + a z)^i`` family and the general
symmetric FIR -- their taps, frequency responses and cutoffs.

For the family (Li et al. [1]_ eq. 10, ``2a + b = 1``) ``q(e^{j omega}) = s^i`` with
``s = 1 - 2a (1 - cos omega)``, real (zero phase) with ``q(1) = 1``.  Its cutoff solves
``s(omega_c) = g^{1/i}``: ``cos omega_c = 1 - (1 - g^{1/i})/(2a)``, decreasing in ``a``.
The general FIR of length ``2M + 1`` is given by its half ``[h0, h1, ..., hM]``
(``q = h0 + 2 sum_k h_k cos(k omega)``).  The designs that choose ``a`` and the taps are
the task's (:mod:`synth.tasks.mrc_lowpass`); the compose task builds loops with the family.

References
----------
.. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE T-ASE, 2015.
"""

from __future__ import annotations

import numpy as np

from .. import lti

__all__ = ["family_taps", "family_response", "family_cutoff", "fir_response", "fir_cutoff"]


def family_taps(a: float, i: int) -> np.ndarray:
    """Causal taps of ``z^-i (a z^-1 + b + a z)^i`` (length ``2i + 1``, symmetric).

    Parameters
    ----------
    a : float
        The outer tap; ``b = 1 - 2a`` (unit DC gain).
    i : int
        The exponent.

    Returns
    -------
    numpy.ndarray
        The ``2i + 1`` taps, powers of ``z^-1`` (``q`` delayed by ``i`` samples).

    Examples
    --------
    >>> family_taps(0.25, 2).tolist()
    [0.0625, 0.25, 0.375, 0.25, 0.0625]
    """
    base = np.array([a, 1.0 - 2.0 * a, a])
    out = np.array([1.0])
    for _ in range(i):
        out = np.convolve(out, base)
    return out


def family_response(a: float, i: int, omega) -> np.ndarray:
    """``q(e^{j omega}) = (b + 2a cos omega)^i`` with ``b = 1 - 2a`` (Li et al. [1]_ eq. 10).

    Parameters
    ----------
    a : float
        The outer tap.
    i : int
        The exponent.
    omega : array_like
        Frequencies (rad/sample).

    Returns
    -------
    numpy.ndarray
        The (real) response at ``omega``.

    Examples
    --------
    >>> float(family_response(0.25, 1, np.array([np.pi]))[0])
    0.0
    """
    return (1.0 - 2.0 * a * (1.0 - np.cos(np.asarray(omega, dtype=float)))) ** i


def family_cutoff(a: float, i: int, gain: float = 0.707) -> float:
    """Cutoff ``omega_c`` (rad/sample) where ``|q| = gain``; ``nan`` when ``|q|`` never falls there.

    Parameters
    ----------
    a : float
        The outer tap (``a <= 0``: no cutoff).
    i : int
        The exponent.
    gain : float
        ``|q(omega_c)|`` (0.707, Li et al. [1]_ eq. 21).

    Returns
    -------
    float
        ``arccos(1 - (1 - gain^{1/i})/(2a))``, or ``nan``.

    Examples
    --------
    ``q = (z^-1 + 2 + z)/4 = cos^2(omega/2)``: the cutoff of Li et al. [1]_ Sec. III-C is
    9.1 kHz at 50 kHz.

    >>> round(family_cutoff(0.25, 1) * 50e3 / (2 * np.pi), 1)
    9103.3
    """
    if a <= 0:
        return float("nan")
    c = 1.0 - (1.0 - gain ** (1.0 / i)) / (2.0 * a)
    return float(np.arccos(c)) if -1.0 <= c <= 1.0 else float("nan")


def fir_response(half_taps, omega) -> np.ndarray:
    """``q(e^{j omega}) = h0 + 2 sum_k h_k cos(k omega)`` for ``half_taps = [h0, h1, ..., hM]``.

    The zero-phase FIR ``[h_M .. h_1, h_0, h_1 .. h_M]`` centred on ``n = 0`` through
    :func:`synth.lti.fir_response` (``first_index = -M``); its response is real, so the
    real part is returned.  A 2-D ``half_taps`` (one filter per row) gives one column per
    filter: the identity gives the matrix of the task's FIR LPs.

    Parameters
    ----------
    half_taps : array_like
        ``[h0 .. hM]``, or one such row per filter.
    omega : array_like
        Frequencies (rad/sample).

    Returns
    -------
    numpy.ndarray
        The real response, one row per frequency (a column per filter for 2-D taps).

    Examples
    --------
    ``q = (z^-1 + 2 + z)/4 = cos^2(omega/2)`` (Li et al. [1]_ Sec. III-C):

    >>> np.round(fir_response([0.5, 0.25], [0.0, np.pi / 2, np.pi]), 12) + 0.0
    array([1. , 0.5, 0. ])
    >>> fir_response(np.eye(3), [0.0, np.pi]).round(12).tolist()  # columns 1, 2cos w, 2cos 2w
    [[1.0, 2.0, 2.0], [1.0, -2.0, 2.0]]
    """
    h = np.asarray(half_taps, dtype=float)
    return lti.fir_response(lti.zero_phase_taps(h), omega, first_index=-(h.shape[-1] - 1)).real


def fir_cutoff(half_taps, omega, gain: float = 0.707) -> float:
    """First ``omega`` (rad/sample, interpolated on the grid) where ``|q|`` falls to ``gain``.

    Parameters
    ----------
    half_taps : array_like
        ``[h0 .. hM]``.
    omega : array_like
        Increasing grid (rad/sample).
    gain : float
        The cutoff's ``|q|``.

    Returns
    -------
    float
        Linear interpolation between the last grid point above ``gain`` and the first below;
        0 when ``|q(omega[0])| < gain``, ``nan`` when ``|q|`` never falls below ``gain``.

    Examples
    --------
    ``cos^2(omega/2) = 1/2`` at ``omega = pi/2``:

    >>> w = np.linspace(0.0, np.pi, 2001)
    >>> round(fir_cutoff([0.5, 0.25], w, 0.5) / np.pi, 6)
    0.5
    """
    omega = np.asarray(omega, dtype=float)
    mag = np.abs(fir_response(half_taps, omega))
    below = np.flatnonzero(mag < gain)
    if below.size == 0:
        return float("nan")
    k = int(below[0])
    if k == 0:
        return 0.0
    t = (mag[k - 1] - gain) / (mag[k - 1] - mag[k])
    return float(omega[k - 1] + t * (omega[k] - omega[k - 1]))
