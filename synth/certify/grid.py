"""Grid checks: verification grids and the worst case of a check on a grid.

A small-gain condition checked only on the design grid can fail between
grid points, so every certificate is evaluated on a *verification grid*
at least 8x denser in frequency than the design grid (4x in the
fractional delay ``d`` for ``F(z, d)``), and reports the worst value and
where it occurs (:func:`check_from_values`; over a family of measurements
:func:`merge_members`).  What lies between the grid points is the business of
the continuum checks (:func:`synth.certify.continuum.continuum_check` and its
siblings).
"""

from __future__ import annotations

import numpy as np

from ..result import Check

__all__ = ["DENSITY", "check_from_values", "merge_members", "verification_grid",
           "verification_grid_log", "refine_count"]

#: Minimum verification-grid density relative to any design grid.
DENSITY = 8


def refine_count(n_design: int, factor: int = DENSITY) -> int:
    """Points of a grid ``factor`` x denser than an ``n_design``-point grid over the same span.

    Parameters
    ----------
    n_design : int
        Points of the design grid (``>= 2``).
    factor : int
        The density factor (``>= 1``).

    Examples
    --------
    >>> refine_count(101), refine_count(101, 4)
    (801, 401)
    """
    if n_design < 2:
        raise ValueError(f"n_design: expected >= 2 grid points, got {n_design}")
    if factor < 1:
        raise ValueError(f"factor: expected >= 1, got {factor}")
    return factor * (n_design - 1) + 1


def verification_grid(n_design: int, *, factor: int = DENSITY, lo: float = 0.0,
                      hi: float = np.pi) -> np.ndarray:
    """Uniform grid on ``[lo, hi]`` (rad/sample), ``factor`` x denser than ``n_design`` points.

    Parameters
    ----------
    n_design : int
        Points of the design grid.
    factor : int
        The density factor.
    lo, hi : float
        The band's ends, rad/sample.

    Examples
    --------
    >>> w = verification_grid(101)
    >>> w.size, float(w[-1]) == float(np.pi)
    (801, True)
    """
    return np.linspace(lo, hi, refine_count(n_design, factor))


def verification_grid_log(lo: float, hi: float, n_design: int, *,
                          factor: int = DENSITY) -> np.ndarray:
    """Log-spaced grid on ``[lo, hi]`` (e.g. rad/s), ``factor`` x denser than ``n_design``.

    Parameters
    ----------
    lo, hi : float
        The band's ends, ``0 < lo < hi`` (e.g. rad/s).
    n_design : int
        Points of the design grid.
    factor : int
        The density factor.

    Examples
    --------
    >>> w = verification_grid_log(1.0, 100.0, 3)
    >>> w.size, float(w[8])
    (17, 10.0)
    """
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

    Returns
    -------
    Check
        ``value`` the largest value (``inf`` at the first non-finite one),
        ``worst_frequency_hz`` and ``where`` its coordinates, ``grid_points`` the values'
        count; a sampled check (``proven`` is ``None``).

    Raises
    ------
    ValueError
        The shapes of ``values``, ``frequency_hz`` and ``other_axes`` disagree.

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


def merge_members(per_member, sources) -> list[Check]:
    """One check per name over a family of measurements: the worst member's, every member's
    worst value, margin and frequency in ``where["members"]``, the worst one named.

    Parameters
    ----------
    per_member : sequence of list of Check
        The same checks (same names, same order) evaluated on each member.
    sources : sequence of str
        Each member's file.

    Returns
    -------
    list of Check
        ``per_member[0]`` unchanged for a single measurement; else for each name the check
        of the member with the smallest margin (NaN counts as the worst), its ``where``
        extended by ``member`` (the worst member's file), ``member_index`` (from 1) and
        ``members``, ``grid_points`` summed.

    Examples
    --------
    >>> a = [Check("x_measured", 0.5, 1.0, 10.0, 3)]
    >>> b = [Check("x_measured", 1.2, 1.0, 20.0, 3)]
    >>> c = merge_members([a, b], ["a.csv", "b.csv"])[0]
    >>> c.value, c.where["member"], c.grid_points
    (1.2, 'b.csv', 6)
    >>> [round(m["margin"], 6) for m in c.where["members"]]
    [0.5, -0.2]
    """
    per_member = [list(cs) for cs in per_member]
    if len(per_member) == 1:
        return per_member[0]
    import dataclasses

    out = []
    for group in zip(*per_member, strict=True):
        names = {c.name for c in group}
        if len(names) != 1:
            raise ValueError(f"expected the same check on every member, got {sorted(names)}")
        margins = [c.margin if np.isfinite(c.margin) else -np.inf for c in group]
        k = int(np.argmin(margins))
        worst = group[k]
        members = [{"source": s, "value": float(c.value), "margin": float(c.margin),
                    "worst_frequency_hz": c.worst_frequency_hz, "passed": c.passed}
                   for s, c in zip(sources, group, strict=True)]
        out.append(dataclasses.replace(
            worst, grid_points=int(sum(c.grid_points for c in group)),
            description=(f"{worst.description}; worst of {len(group)} measurements of a "
                         f"family: {sources[k]}"),
            where={**worst.where, "member": sources[k], "member_index": k + 1,
                   "members": members}))
    return out
