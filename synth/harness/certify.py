"""Certificate helpers: verification grids and worst-case checks.

A small-gain condition checked only on the design grid can fail between
grid points, so every certificate is evaluated on a *verification grid*
at least 8x denser in frequency than the design grid (4x in the
fractional delay ``d`` for ``F(z, d)``), and reports the worst value and
where it occurs.
"""

from __future__ import annotations

import numpy as np

from ..result import Check

__all__ = ["DENSITY", "check_from_values", "verification_grid", "verification_grid_log",
           "refine_count"]

#: Minimum verification-grid density relative to any design grid.
DENSITY = 8


def refine_count(n_design: int, factor: int = DENSITY) -> int:
    """Points of a grid ``factor`` x denser than an ``n_design``-point grid over the same span."""
    if n_design < 2:
        raise ValueError(f"n_design: expected >= 2 grid points, got {n_design}")
    if factor < 1:
        raise ValueError(f"factor: expected >= 1, got {factor}")
    return factor * (n_design - 1) + 1


def verification_grid(n_design: int, *, factor: int = DENSITY, lo: float = 0.0,
                      hi: float = np.pi) -> np.ndarray:
    """Uniform grid on ``[lo, hi]`` (rad/sample), ``factor`` x denser than ``n_design`` points.

    Examples
    --------
    >>> w = verification_grid(101)
    >>> w.size, float(w[-1]) == float(np.pi)
    (801, True)
    """
    return np.linspace(lo, hi, refine_count(n_design, factor))


def verification_grid_log(lo: float, hi: float, n_design: int, *,
                          factor: int = DENSITY) -> np.ndarray:
    """Log-spaced grid on ``[lo, hi]`` (e.g. rad/s), ``factor`` x denser than ``n_design``."""
    if not (0 < lo < hi):
        raise ValueError(f"expected 0 < lo < hi, got lo={lo}, hi={hi}")
    return np.geomspace(lo, hi, refine_count(n_design, factor))


def check_from_values(name: str, values, *, bound: float, frequency_hz, description: str = "",
                      other_axes: dict | None = None) -> Check:
    """Build a :class:`~synth.result.Check` from the small-gain quantity on a grid.

    Parameters
    ----------
    name : str
    values : array_like, shape (n_freq,) or (n_freq, n_1, ...)
        The quantity that must stay below ``bound``; NaN counts as a failure.
    bound : float
    frequency_hz : array_like, shape (n_freq,)
        Frequencies of the first axis, in Hz.
    description : str
        The condition with its seed equation.
    other_axes : dict, optional
        ``{axis_name: coordinates}`` for the remaining axes, in order.

    Examples
    --------
    >>> c = check_from_values("toy", [[0.2, 0.9], [0.5, 0.1]], bound=1.0,
    ...                       frequency_hz=[0.0, 10.0], other_axes={"d": [0.0, 1.0]})
    >>> round(c.margin, 12), c.worst_frequency_hz, c.where
    (0.1, 0.0, {'d': 1.0})
    """
    v = np.asarray(values, dtype=float)
    f = np.asarray(frequency_hz, dtype=float)
    if v.shape[0] != f.size:
        raise ValueError(f"values: first axis has {v.shape[0]} points, frequency_hz has {f.size}")
    axes = dict(other_axes or {})
    if len(axes) != v.ndim - 1:
        raise ValueError(f"other_axes: expected {v.ndim - 1} axes for values of shape {v.shape}")
    if np.any(~np.isfinite(v)):
        flat = int(np.flatnonzero(~np.isfinite(v.ravel()))[0])
        worst = np.inf
    else:
        flat = int(np.argmax(v))
        worst = float(v.ravel()[flat])
    idx = np.unravel_index(flat, v.shape)
    where = {}
    for (axis, coords), i in zip(axes.items(), idx[1:], strict=True):
        where[axis] = float(np.asarray(coords, dtype=float)[i])
    return Check(name=name, value=worst, bound=float(bound),
                 worst_frequency_hz=float(f[idx[0]]), grid_points=int(v.size),
                 description=description, where=where)
