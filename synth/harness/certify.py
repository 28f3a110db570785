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

__all__ = ["DENSITY", "check_from_values", "continuum_check", "merge_members",
           "product_rise_bound", "rational_slope_bounds", "verification_grid",
           "verification_grid_log", "refine_count"]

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


# -- certificates over the continuum ---------------------------------------------------------

def _interval_sup(vals: np.ndarray, slope: float, h: np.ndarray) -> np.ndarray:
    """Upper bound of ``|p|`` on each grid interval from its end values and a slope bound."""
    return np.maximum(vals[:-1], vals[1:]) + slope * h / 2


def _abs_coeff_sum(c) -> float:
    return float(np.sum(np.abs(np.asarray(c, dtype=complex))))


def rational_slope_bounds(num, den, omega) -> tuple[np.ndarray, np.ndarray]:
    """Per-interval bounds of ``|H|`` and ``|d|H|/d omega|`` for ``H = num(z)/den(z)`` on the
    unit circle ``z = e^{j omega}`` (coefficients in descending powers of ``z``).

    On ``[omega_i, omega_{i+1}]`` (length ``h``) a polynomial ``p`` has
    ``|d p(e^{jw})/dw| = |p'(e^{jw})| <= sum_k k |p_k|``, so ``|p| <= max(|p(w_i)|, |p(w_{i+1})|)
    + h/2 sum_k k |p_k|`` and ``|p| >= min(...) - h/2 sum_k k |p_k|``; the same holds for
    ``p'`` with the coefficients of ``p''``.  Then
    ``|H'| <= (sup|N'| sup|D| + sup|N| sup|D'|) / inf|D|^2`` (infinite when ``inf|D| <= 0``).

    Returns
    -------
    sup_abs, sup_slope : ndarray, shape (n - 1,)
        Bounds of ``|H|`` and of its slope on each interval.
    """
    w = np.asarray(omega, dtype=float)
    z = np.exp(1j * w)
    h = np.diff(w)
    n, d = np.atleast_1d(np.asarray(num, complex)), np.atleast_1d(np.asarray(den, complex))
    dn, dd = np.polyder(n) if n.size > 1 else np.zeros(1), np.polyder(d) if d.size > 1 \
        else np.zeros(1)
    ddn = np.polyder(dn) if dn.size > 1 else np.zeros(1)
    ddd = np.polyder(dd) if dd.size > 1 else np.zeros(1)
    sup = {}
    for key, p, dp in (("n", n, dn), ("d", d, dd), ("dn", dn, ddn), ("dd", dd, ddd)):
        sup[key] = _interval_sup(np.abs(np.polyval(p, z)), _abs_coeff_sum(dp), h)
    ad = np.abs(np.polyval(d, z))
    inf_d = np.minimum(ad[:-1], ad[1:]) - _abs_coeff_sum(dd) * h / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.where(inf_d > 0, (sup["dn"] * sup["d"] + sup["n"] * sup["dd"])
                         / np.maximum(inf_d, 1e-300) ** 2, np.inf)
        absb = np.where(inf_d > 0, sup["n"] / np.maximum(inf_d, 1e-300), np.inf)
    return absb, slope


def product_rise_bound(factors, omega) -> np.ndarray:
    """Per-interval bound of how far ``prod_i |N_i/D_i|(e^{j omega})`` can rise above the larger
    of its two end values: ``h/2`` times the slope bound of the product
    (``|(fg)'| <= |f'| sup|g| + sup|f| |g'|``, from :func:`rational_slope_bounds`)."""
    w = np.asarray(omega, dtype=float)
    sup_abs, slope = np.ones(w.size - 1), np.zeros(w.size - 1)
    for num, den in factors:
        a, s = rational_slope_bounds(num, den, w)
        with np.errstate(invalid="ignore", over="ignore"):
            slope, sup_abs = slope * a + sup_abs * s, sup_abs * a
    slope = np.where(np.isnan(slope), np.inf, slope)
    return slope * np.diff(w) / 2


def _refine_1d(fun, w, v, top: int = 8):
    """Local maximisation (bounded Brent) around the ``top`` largest local maxima of ``v``."""
    from scipy.optimize import minimize_scalar

    order = np.argsort(v)[::-1]
    peaks = [i for i in order if (i == 0 or v[i] >= v[i - 1]) and
             (i == v.size - 1 or v[i] >= v[i + 1])][:top]
    best_w, best_v = float(w[order[0]]), float(v[order[0]])
    for i in peaks:
        lo, hi = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]
        res = minimize_scalar(lambda x: -float(fun(np.array([x]))[0]), bounds=(lo, hi),
                              method="bounded", options={"xatol": 1e-13 * max(1.0, hi)})
        if -res.fun > best_v:
            best_w, best_v = float(res.x), float(-res.fun)
    return best_w, best_v


def continuum_check(name: str, fun, *, bound: float, omega, fs_hz: float | None,
                    factors=None, description: str = "", hz=None) -> Check:
    """A check proven over the whole band: grid maximum, local refinement, between-points bound.

    Parameters
    ----------
    name : str
    fun : callable
        ``fun(omega) -> values`` (vectorised, real, ``>= 0``), the quantity that must stay below
        ``bound`` (e.g. :func:`synth.harness.small_gain` of a loop).
    bound : float
    omega : array_like
        The verification grid in rad/sample (a discrete check), increasing.
    fs_hz : float or None
        Sampling rate for the reported frequency (``None``: ``hz`` converts).
    factors : sequence of (num, den), optional
        ``fun = prod |num_i(z)/den_i(z)|`` at ``z = e^{j omega}`` (descending powers of z;
        an FIR is ``(taps, [1])``).  With them the check states ``bound_between_points``
        (:func:`product_rise_bound`: the most ``fun`` can exceed the larger of two neighbouring
        grid values) and is ``proven``: it passes only when ``grid maximum + that bound`` --
        an upper bound of ``fun`` over the continuum -- is below ``bound``.  Without them the
        check is refined but sampled only (``proven = None``).
    description : str
    hz : callable, optional
        ``omega -> Hz`` when ``fs_hz`` is None.

    Returns
    -------
    Check
        ``value``: the refined worst value (``>=`` the grid maximum ``grid_value``);
        ``worst_frequency_hz`` where it occurs.

    Raises
    ------
    ValueError
        ``factors`` do not reproduce ``fun`` on the grid (a developer error).
    """
    w = np.asarray(omega, dtype=float)
    v = np.asarray(fun(w), dtype=float)
    to_hz = hz if hz is not None else (lambda x: x * fs_hz / (2 * np.pi))
    if not np.all(np.isfinite(v)):
        return Check(name=name, value=np.inf, bound=float(bound), worst_frequency_hz=None,
                     grid_points=int(v.size), description=description, grid_value=np.inf,
                     bound_between_points=None, proven=False if factors else None)
    grid_value = float(v.max())
    w_best, value = _refine_1d(fun, w, v)
    rise, proven = None, None
    if factors is not None:
        z = np.exp(1j * w)
        prod = np.ones(w.size)
        for num, den in factors:
            prod = prod * np.abs(np.polyval(np.asarray(num, complex), z)
                                 / np.polyval(np.asarray(den, complex), z))
        if not np.allclose(prod, v, rtol=1e-8, atol=1e-12):
            raise ValueError(f"{name}: factors do not reproduce the checked function on the "
                             "grid")
        r = product_rise_bound(factors, w)
        upper = np.maximum(v[:-1], v[1:]) + r
        rise = float(np.max(upper) - grid_value)
        proven = bool(np.all(np.isfinite(upper)) and np.max(upper) < bound)
    return Check(name=name, value=value, bound=float(bound),
                 worst_frequency_hz=float(to_hz(w_best)), grid_points=int(v.size),
                 description=description, grid_value=grid_value,
                 bound_between_points=rise, proven=proven)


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
