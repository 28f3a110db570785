"""Checks on measured plant data: the small gain of a plug-in loop closed on a measured
frequency response, exact over each point's uncertainty disc.

:func:`small_gain_on_data` is :func:`synth.harness.small_gain` with the plant response
``G`` replaced by its measurement ``G-hat`` and an uncertainty disc ``|G - G-hat| <= r``
around it; ``Gamma = E Y_w - M U_w`` is a Moebius map of ``G``, so the image of the disc is a
disc (:func:`synth.measured.uncertainty.mobius_disc`) and the worst ``rho`` over it is exact.
Nothing is claimed between the measured points: a task makes the check from the values
(:func:`synth.certify.grid.check_from_values`, over a family
:func:`synth.certify.grid.merge_members`).

A measured file may hold millions of points: :func:`small_gain_on_data` runs in chunks of
frequencies, and a *points x grid* quantity (e.g. eq. (21) of seed 000 over the points and
the delay grid ``d``) is reduced chunk by chunk to its worst value and where it lies
(:func:`worst_over_chunks`, :class:`Worst`), then made a check
(:func:`check_from_worst`, the same check as :func:`~synth.certify.grid.check_from_values`
of the whole array).  The chunk size is :func:`synth.problem.guards.chunk_rows`; the memory
guard counts one chunk (:func:`synth.problem.guards.measured_sizes`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..harness.plugin_loop import PluginLoop
from ..harness.small_gain import rc_parts
from ..measured.uncertainty import mobius_disc
from ..problem.guards import chunk_rows
from ..result import Check

__all__ = ["MeasuredSmallGain", "small_gain_on_data", "Worst", "worst_over_chunks",
           "check_from_worst", "POINT_TEMPORARIES"]

#: Complex temporaries per point of :func:`small_gain_on_data` (the size of its chunks).
POINT_TEMPORARIES = 24


@dataclass(frozen=True)
class MeasuredSmallGain:
    """``rho`` of a plug-in loop closed on measured plant data (:func:`small_gain_on_data`).

    Attributes
    ----------
    nominal : ndarray
        ``rho`` with the measured response ``G-hat`` itself.
    worst : ndarray
        The largest ``rho`` over each point's uncertainty disc ``|G - G-hat| <= r``
        (equal to ``nominal`` without radii); ``inf`` where the disc reaches the pole of the
        loop (``1 - K_y G = 0``: the data cannot exclude an unstable baseline there).
    """

    nominal: np.ndarray
    worst: np.ndarray


def small_gain_on_data(loop: PluginLoop, omega, response, radius=None) -> MeasuredSmallGain:
    """``rho = |h - N_f Gamma(G)|`` with the plant response ``G`` measured on ``omega``.

    ``Gamma = E Y_w - M U_w`` is a Moebius map of the plant response: with the
    controller's ``K_r, K_y``, ``Gamma = (E K_r G - M K_r)/(1 - K_y G)`` for reference
    injection and ``(E G - M)/(1 - K_y G)`` at the plant input.  The image of an
    uncertainty disc under it is a disc (:func:`synth.measured.uncertainty.mobius_disc`)
    with centre ``c`` and radius ``r_Gamma``, so the worst ``rho`` over the disc is
    ``|h - N_f c| + |N_f| r_Gamma`` -- exact, not a bound.  Nothing is claimed between
    the measured points.

    Parameters
    ----------
    loop : PluginLoop
        The loop (its plant model, if any, is not used).
    omega : array_like
        The measured frequencies (rad/sample), none at a pole of the controller.
    response : array_like of complex
        The measured ``G-hat`` on ``omega``.
    radius : array_like, optional
        The uncertainty disc radius of each point.

    Returns
    -------
    MeasuredSmallGain
        ``nominal`` (``rho`` with ``G-hat``) and ``worst`` (over each disc; ``nominal``
        again without radii) on ``omega``.

    Raises
    ------
    ValueError
        The controller has a pole on ``omega``, or ``loop`` is not a valid plug-in loop
        (:func:`synth.harness.small_gain.rc_parts`).

    Examples
    --------
    On data sampled from the loop's own model the nominal value is :func:`small_gain`:

    >>> import numpy as np
    >>> from synth.harness import PluginLoop, Stage, pi_state_space, small_gain
    >>> loop = PluginLoop(([0.5], [1.0, -0.5]), pi_state_space(0.1, 6000.0, 50e3),
    ...                   rc=[Stage.filter(delay=10, gain=0.5), Stage.loop(delay=10)],
    ...                   fs_hz=50e3)
    >>> w = np.array([0.1, 1.0])
    >>> g = 0.5 / (np.exp(1j * w) - 0.5)
    >>> out = small_gain_on_data(loop, w, g, radius=[0.0, 0.01])
    >>> bool(np.allclose(out.nominal, small_gain(loop, w)))
    True
    >>> bool(out.worst[0] == out.nominal[0] and out.worst[1] > out.nominal[1])
    True
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    g = np.asarray(response, dtype=complex).reshape(omega.shape)
    r = None if radius is None else np.asarray(radius, dtype=float).reshape(omega.shape)
    nominal, worst = np.empty(omega.shape), np.empty(omega.shape)
    rows = chunk_rows(16 * POINT_TEMPORARIES)
    for a in range(0, max(omega.size, 1), rows):
        s = slice(a, a + rows)
        nominal[s], worst[s] = _rho(loop, omega[s], g[s], None if r is None else r[s])
    return MeasuredSmallGain(nominal, worst)


def _rho(loop: PluginLoop, omega, g, radius):
    """``(nominal, worst)`` of :func:`small_gain_on_data` on one chunk of frequencies."""
    h, nf, e, m = rc_parts(loop, omega)
    kr, ky = loop.controller_response(omega)
    if not (np.all(np.isfinite(kr)) and np.all(np.isfinite(ky))):
        raise ValueError("omega: the controller has a pole on the measured grid (an "
                         "integrator at omega = 0?); drop that point")
    if loop.inject == "reference":
        alpha, beta = e * kr, -m * kr
    else:
        alpha, beta = e, -m
    gamma, delta = -ky, np.ones(omega.shape, complex)
    nominal = np.abs(h - nf * (alpha * g + beta) / (gamma * g + delta))
    if radius is None:
        return nominal, nominal
    centre, r_gamma = mobius_disc(g, radius, alpha, beta, gamma, delta, strict=False)
    worst = np.where(np.isfinite(r_gamma), np.abs(h - nf * centre) + np.abs(nf) * r_gamma,
                     np.inf)
    return nominal, worst


@dataclass(frozen=True)
class Worst:
    """The worst value of a quantity on ``points x grid`` and where it lies.

    As :func:`synth.certify.grid.check_from_values` finds it in the whole array: the
    largest value and its first index in C order, or ``inf`` at the first non-finite value.

    Attributes
    ----------
    value : float
        The largest value (``inf`` when one is not finite).
    index : tuple of int
        Its index in the whole array.
    shape : tuple of int
        The whole array's shape.
    maximum : float
        ``np.max`` of the whole array (NaN when one value is NaN).
    """

    value: float
    index: tuple
    shape: tuple
    maximum: float

    @property
    def size(self) -> int:
        """The number of values reduced."""
        return int(np.prod(self.shape))

    def scaled(self, factor: float) -> Worst:
        """The worst of the quantity times a constant ``factor > 0`` (same location).

        Parameters
        ----------
        factor : float
        """
        return Worst(self.value * factor, self.index, self.shape, self.maximum * factor)


def worst_over_chunks(values, n: int, *, row_bytes: float) -> Worst:
    """The :class:`Worst` of a quantity on ``n`` frequencies, computed a chunk at a time.

    Parameters
    ----------
    values : callable
        ``values(s)``: the quantity on the frequencies of the slice ``s`` (its first axis);
        every chunk the same shape beyond it.
    n : int
        The number of frequencies.
    row_bytes : float
        Bytes of one frequency's row of the largest array ``values`` forms (the chunks are
        :func:`synth.problem.guards.chunk_rows` of it).

    Returns
    -------
    Worst

    Examples
    --------
    >>> v = np.array([[0.2, 0.9], [0.5, 0.9], [0.1, 0.3]])
    >>> w = worst_over_chunks(lambda s: v[s], 3, row_bytes=1e12)   # one row per chunk
    >>> w.value, w.index, w.shape
    (0.9, (0, 1), (3, 2))
    """
    rows = chunk_rows(row_bytes)
    best, first_bad, top, tail = None, None, -np.inf, ()
    for a in range(0, max(int(n), 1), rows):
        v = np.asarray(values(slice(a, min(a + rows, int(n)))), dtype=float)
        tail = v.shape[1:]
        if v.size == 0:
            continue
        m = float(np.max(v))
        top = m if np.isnan(m) or m > top else top   # NaN stays (np.max's)
        if first_bad is None:
            bad = ~np.isfinite(v)
            if bad.any():
                i = np.unravel_index(int(np.flatnonzero(bad.ravel())[0]), v.shape)
                first_bad = (a + int(i[0]),) + tuple(int(x) for x in i[1:])
        k = int(np.argmax(v))
        if best is None or v.ravel()[k] > best[0]:
            i = np.unravel_index(k, v.shape)
            best = (float(v.ravel()[k]), (a + int(i[0]),) + tuple(int(x) for x in i[1:]))
    shape = (int(n),) + tuple(tail)
    if best is None:
        raise ValueError("values: expected at least one value, got none")
    if first_bad is not None:
        return Worst(np.inf, first_bad, shape, top)
    return Worst(best[0], best[1], shape, top)


def check_from_worst(name: str, worst: Worst, *, bound: float, frequency_hz,
                     description: str = "", other_axes: dict | None = None) -> Check:
    """The check :func:`synth.certify.grid.check_from_values` makes of the whole array whose
    :class:`Worst` is ``worst``.

    Parameters
    ----------
    name : str
    worst : Worst
    bound : float
    frequency_hz : array_like, shape (n,)
        Frequencies of the first axis, in Hz.
    description : str
    other_axes : dict, optional
        ``{axis_name: coordinates}`` for the remaining axes, in order.

    Raises
    ------
    ValueError
        The shapes of ``worst``, ``frequency_hz`` and ``other_axes`` disagree.

    Examples
    --------
    >>> v = np.array([[0.2, 0.9], [0.5, 0.1]])
    >>> w = worst_over_chunks(lambda s: v[s], 2, row_bytes=1e12)
    >>> c = check_from_worst("toy", w, bound=1.0, frequency_hz=[0.0, 10.0],
    ...                      other_axes={"d": [0.0, 1.0]})
    >>> round(c.margin, 12), c.worst_frequency_hz, c.where
    (0.1, 0.0, {'d': 1.0})
    """
    f = np.asarray(frequency_hz, dtype=float)
    if worst.shape[0] != f.size:
        raise ValueError(f"values: first axis has {worst.shape[0]} points, frequency_hz has "
                         f"{f.size}")
    axes = dict(other_axes or {})
    if len(axes) != len(worst.shape) - 1:
        raise ValueError(f"other_axes: expected {len(worst.shape) - 1} axes for values of "
                         f"shape {worst.shape}")
    where = {axis: float(np.asarray(coords, dtype=float)[i])
             for (axis, coords), i in zip(axes.items(), worst.index[1:], strict=True)}
    return Check(name=name, value=worst.value, bound=float(bound),
                 worst_frequency_hz=float(f[worst.index[0]]), grid_points=worst.size,
                 description=description, where=where)
