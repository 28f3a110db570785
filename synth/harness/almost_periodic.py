"""The steady state of a sampled triangle whose period is not a whole number of samples.

A reference of fundamental ``f`` sampled at ``fs`` repeats in samples only when
``fs/f = p/q`` with a short ``p`` (:func:`synth.harness.steady_state.sample_period`); then the
exact periodic steady state runs over those ``p`` samples.  A lab's scan rate is whatever its
experiment needs (``numpy.geomspace(100, 1587.3, 100)``): ``p`` is then astronomically long or
does not exist, and the sampled reference is *almost periodic*.  Its samples are those of the
continuous triangle,

.. math::  r[n] = \\sum_{k\\ \\mathrm{odd}} a_k \\sin(k\\, \\omega_0 n), \\qquad
           a_k = \\pm\\frac{8A}{\\pi^2 k^2}, \\quad \\omega_0 = 2\\pi f/f_s ,

and a stable loop's steady-state error is ``e[n] = sum_k a_k |S(e^{j omega_k})| sin(...)``
with ``omega_k = k omega_0`` folded into ``[0, pi]``.  When no two of the harmonics summed
alias onto one frequency -- ``2 K < p``, with ``K`` the highest order summed -- the powers of
these sinusoids add (the mean square of an almost periodic signal is the sum of its
sinusoids' powers):

.. math::  e_\\mathrm{rms}^2 = \\sum_{k \\le K} \\tfrac{1}{2} a_k^2 |S(e^{j\\omega_k})|^2 .

The harmonics beyond ``K`` are bounded, not dropped.  Their powers add to the sum's, so the
true mean square exceeds the sum's by at most ``(sup|S| * rms(r_tail))^2``, and
``sum_{k > K, odd} k^-4 <= 1/(6 K^3)`` gives ``rms(r_tail) <= (8 A / pi^2) / sqrt(12 K^3)``
(:func:`triangle_tail_rms`): the true ``e_rms`` lies in
``[e_K, sqrt(e_K^2 + (sup|S| rms(r_tail))^2)]``.  ``sup|S|`` is the largest ``|S|`` on a
uniform grid of :data:`SUP_GRID` points of ``[0, pi]`` and at every harmonic summed: a grid
supremum, not a proof between its points.  For a rational ``fs/f = p/q`` the harmonics beyond
``p/2`` fold back onto those summed and add coherently; their amplitudes are below
``8 A / (pi^2 (p/2)^2)``, and ``p > 2 K >= 8190`` here.  :func:`triangle_series_rms` adds
harmonics (four times as many each pass) until the bound is below ``rtol`` of the result.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .steady_state import sample_period

__all__ = ["FIRST_HARMONICS", "MAX_HARMONICS", "SERIES_RTOL", "SUP_GRID", "SeriesRms",
           "folded_omega", "triangle_series_rms", "triangle_tail_rms"]

#: Default target of the tail bound, relative to the computed ``e_rms``.
SERIES_RTOL = 1e-4
#: Odd harmonics of the first pass; each further pass sums four times as many in all.
FIRST_HARMONICS = 2 ** 11
#: Most odd harmonics summed (``K = 2 MAX_HARMONICS - 1``).
MAX_HARMONICS = 2 ** 20
#: Points of the uniform grid of ``[0, pi]`` on which ``sup |S|`` is taken for the bound.
SUP_GRID = 2 ** 14 + 1


@dataclass(frozen=True)
class SeriesRms:
    """The steady-state rms of :func:`triangle_series_rms`, one value per loop.

    Attributes
    ----------
    e_rms, e_rms_pct : ndarray
        The rms error, absolute and in % of the reference's peak-to-peak range.
    tail_bound, tail_bound_pct : ndarray
        Upper bound of ``true e_rms - e_rms`` (``>= 0``) from the harmonics not summed (same
        units).
    s_max : ndarray
        The ``sup |S|`` the bound uses.
    harmonics : int
        Odd harmonics summed (orders ``1, 3, .., 2 harmonics - 1``).
    converged : bool
        Whether every bound is within ``rtol`` of its ``e_rms`` (else ``MAX_HARMONICS`` was
        reached; the bound still holds).
    """

    e_rms: np.ndarray
    e_rms_pct: np.ndarray
    tail_bound: np.ndarray
    tail_bound_pct: np.ndarray
    s_max: np.ndarray
    harmonics: int
    converged: bool


def folded_omega(orders, scan_hz: float, fs_hz: float) -> np.ndarray:
    """``k * 2 pi f/fs`` folded into ``[0, pi]`` (rad/sample): where harmonic ``k`` lands.

    Parameters
    ----------
    orders : array_like of int
        Harmonic orders ``k``.
    scan_hz, fs_hz : float
        Fundamental and sampling rate.

    Examples
    --------
    >>> folded_omega([1, 3, 5], 1000.0, 8000.0) / np.pi
    array([0.25, 0.75, 0.75])
    """
    turns = np.mod(np.asarray(orders, dtype=float) * (float(scan_hz) / float(fs_hz)), 1.0)
    return 2.0 * np.pi * np.minimum(turns, 1.0 - turns)


def triangle_tail_rms(range_: float, last_order: int) -> float:
    """Upper bound of the rms of a triangle's odd harmonics above ``last_order``.

    ``sqrt(sum_{k > K, odd} a_k^2 / 2) <= (8 A / pi^2) / sqrt(12 K^3)``, ``A = range_/2``,
    ``K = last_order`` (odd), from ``sum_{j >= 1} (K + 2j)^-4 <= (1/2) int_K^inf x^-4 dx``.

    Parameters
    ----------
    range_ : float
        Peak-to-peak range of the triangle.
    last_order : int
        The highest (odd) order summed.

    Examples
    --------
    >>> k = np.arange(101, 200001, 2)
    >>> exact = np.sqrt(np.sum((8 / np.pi ** 2 / k ** 2) ** 2 / 2))   # range 2: A = 1
    >>> bool(exact <= triangle_tail_rms(2.0, 99) < 1.05 * exact)
    True
    """
    a = float(range_) / 2.0
    return 8.0 * a / np.pi ** 2 / np.sqrt(12.0 * float(last_order) ** 3)


def triangle_series_rms(sensitivity: Callable[[np.ndarray], np.ndarray], range_: float, *,
                        scan_hz: float, fs_hz: float, rtol: float = SERIES_RTOL,
                        max_harmonics: int = MAX_HARMONICS) -> SeriesRms:
    """Steady-state rms error of loops tracking a sampled triangle, by its harmonic series.

    The module docstring gives the series and its bound.  For a rate with a short sample
    period use :func:`synth.harness.steady_state.periodic_rms` (exact); this one is for the
    others, and refuses a rate whose aliases would coincide among the harmonics it sums.

    Parameters
    ----------
    sensitivity : callable
        ``sensitivity(omega)`` -> ``S(e^{j omega})``, shape ``(len(omega),)`` for one loop or
        ``(m, len(omega))`` for ``m`` loops; ``omega`` in rad/sample within ``[0, pi]``.
    range_ : float
        Peak-to-peak range of the triangle (the denominator of ``e_rms_pct``).
    scan_hz, fs_hz : float
        Fundamental and sampling rate (``0 < scan_hz < fs_hz / 2``).
    rtol : float
        Harmonics are added until every tail bound is within ``rtol`` of its ``e_rms``.
    max_harmonics : int
        Most odd harmonics summed.

    Returns
    -------
    SeriesRms

    Raises
    ------
    ValueError
        ``fs/f = p/q`` with ``p <= 2 K``: harmonics summed alias onto one frequency (use the
        exact periodic steady state), or bad arguments.

    Examples
    --------
    A first-order sensitivity ``S = 1 - 0.5 z^-1`` at a scan rate with no short period:

    >>> s = lambda w: 1 - 0.5 * np.exp(-1j * w)
    >>> res = triangle_series_rms(s, 2.0, scan_hz=1234.5678901, fs_hz=50e3)
    >>> bool(res.converged and res.tail_bound[0] <= 1e-4 * res.e_rms[0])
    True
    """
    if not (np.isfinite(range_) and range_ > 0):
        raise ValueError(f"range_: expected a positive range, got {range_!r}")
    if not 0 < rtol < 1:
        raise ValueError(f"rtol: expected a number in (0, 1), got {rtol!r}")
    if not 0 < scan_hz < fs_hz / 2:
        raise ValueError(f"scan_hz: expected a rate in (0, {fs_hz / 2:g}) Hz, got {scan_hz!r}")
    grid = np.linspace(0.0, np.pi, SUP_GRID)
    s_max = np.abs(np.atleast_2d(sensitivity(grid))).max(axis=1)
    power = np.zeros(s_max.shape)
    a = float(range_) / 2.0
    done, n = 0, min(FIRST_HARMONICS, int(max_harmonics))
    while True:
        k = 2.0 * np.arange(done, n) + 1.0
        s = np.abs(np.atleast_2d(sensitivity(folded_omega(k, scan_hz, fs_hz))))
        ak = 8.0 * a / (np.pi ** 2 * k ** 2)
        power += (s ** 2) @ (ak ** 2 / 2.0)
        s_max = np.maximum(s_max, s.max(axis=1))
        done = n
        e_rms = np.sqrt(power)
        bound = np.sqrt(power + (s_max * triangle_tail_rms(range_, 2 * n - 1)) ** 2) - e_rms
        converged = bool(np.all(bound <= rtol * e_rms))
        if converged or n >= max_harmonics:
            break
        n = min(4 * n, int(max_harmonics))
    _check_no_alias(scan_hz, fs_hz, 2 * n - 1)
    pct = 100.0 / float(range_)
    return SeriesRms(e_rms, pct * e_rms, bound, pct * bound, s_max, int(n), converged)


def _check_no_alias(scan_hz: float, fs_hz: float, last_order: int) -> None:
    """Refuse a rate with ``fs/f = p/q``, ``p <= 2 K``: two harmonics summed would alias."""
    try:
        p, q = sample_period(fs_hz, scan_hz, max_samples=max(2 * last_order, 2))
    except ValueError:
        return  # no period of at most 2 K samples: the K harmonics land on distinct bins
    raise ValueError(f"scan_hz: fs/f = {p}/{q} repeats every {p} samples, within the "
                     f"{last_order} harmonics summed (their aliases coincide): use the exact "
                     "periodic steady state (synth.harness.steady_state.periodic_rms)")
