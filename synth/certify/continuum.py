"""Certificates over the continuum: a grid maximum refined, and a bound between grid points.

A check evaluated on a grid says nothing between its points.  Here the grid maximum is
refined by a bounded local search around the worst grid points, and the rise of the checked
function between neighbouring points is bounded from the coefficients of its rational
factors (:func:`rational_slope_bounds`, :func:`product_rise_bound`), so that a check passes
only when the worst case over the whole band is below its bound: :func:`continuum_check`
in frequency (from rational ``factors``, or from any bound of the function on an interval,
``upper_of``, with interval splitting); the same over frequency and the fractional delay
``d`` of ``F(z, d)`` is :mod:`synth.certify.continuum_fd`.  The checks keep the grid value
(``Check.grid_value``), the bound between points and ``proven``; the refinement of the
grid maximum is :func:`synth.certify.splitting.refine_maximum`.
"""

from __future__ import annotations

import numpy as np

from ..result import Check
from .splitting import grid_bounds, refine_maximum, split_cells

__all__ = ["continuum_check", "product_rise_bound", "rational_slope_bounds"]

#: Floor of a denominator's lower bound in a quotient used only where that bound is > 0 (it
#: keeps the masked-out entries finite).
TINY = 1e-300
#: ``factors`` must reproduce the checked function on the grid to this (a developer check).
FACTORS_RTOL, FACTORS_ATOL = 1e-8, 1e-12
#: :func:`continuum_check` with ``upper_of``: default levels, cells split a level (the highest).
UPPER_OF_LEVELS, UPPER_OF_MAX_CELLS = 5, 4000


def _interval_sup(vals: np.ndarray, slope: float, h: np.ndarray) -> np.ndarray:
    """Upper bound of ``|p|`` on each grid interval from its end values and a slope bound."""
    return np.maximum(vals[:-1], vals[1:]) + slope * h / 2


def _abs_coeff_sum(c) -> float:
    return float(np.sum(np.abs(np.asarray(c, dtype=complex))))


def rational_slope_bounds(num, den, omega, shift: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Per-interval bounds of ``|H|`` and ``|d|H|/d omega|`` for ``H = num(z)/den(z)`` on the
    unit circle ``z = e^{j omega}`` (coefficients in descending powers of ``z``).

    On ``[omega_i, omega_{i+1}]`` (length ``h``) a polynomial ``p`` has
    ``|d p(e^{jw})/dw| = |p'(e^{jw})| <= sum_k k |p_k|``, so ``|p| <= max(|p(w_i)|, |p(w_{i+1})|)
    + h/2 sum_k k |p_k|`` and ``|p| >= min(...) - h/2 sum_k k |p_k|``; the same holds for
    ``p'`` with the coefficients of ``p''``.  Then
    ``|H'| <= (sup|N'| sup|D| + sup|N| sup|D'|) / inf|D|^2`` (infinite when ``inf|D| <= 0``).

    With ``shift = k`` the numerator is the Laurent polynomial ``z^k num(z)`` (a
    zero-phase or delayed FIR): its derivatives in ``omega`` have the coefficients
    ``e_i num_i`` and ``e_i^2 num_i`` with the exponents ``e_i`` of ``z^k num``, so a
    centred filter's slope bound counts the taps' distance from ``n = -k``, not from 0.

    Parameters
    ----------
    num, den : array_like
        Numerator and denominator coefficients, descending powers of ``z``.
    omega : array_like, shape (n,)
        Increasing grid, rad/sample.
    shift : int
        The numerator's extra power ``k`` of ``z`` (``z^k num(z)``).

    Returns
    -------
    sup_abs, sup_slope : ndarray, shape (n - 1,)
        Bounds of ``|H|`` and of its slope on each interval.
    """
    w = np.asarray(omega, dtype=float)
    z = np.exp(1j * w)
    h = np.diff(w)
    n, d = np.atleast_1d(np.asarray(num, complex)), np.atleast_1d(np.asarray(den, complex))
    dd = np.polyder(d) if d.size > 1 else np.zeros(1)
    ddd = np.polyder(dd) if dd.size > 1 else np.zeros(1)
    if shift:  # |d/dw z^k N| = |sum e_i n_i z^(e_i)|, |d2/dw2| <= sum e_i^2 |n_i|
        ex = np.arange(n.size - 1, -1, -1) + int(shift)
        dn, ddn_sum = ex * n, _abs_coeff_sum(ex * ex * n)
    else:
        dn = np.polyder(n) if n.size > 1 else np.zeros(1)
        ddn_sum = _abs_coeff_sum(np.polyder(dn) if dn.size > 1 else np.zeros(1))
    sup = {}
    for key, p, slope_sum in (("n", n, _abs_coeff_sum(dn)), ("d", d, _abs_coeff_sum(dd)),
                              ("dn", dn, ddn_sum), ("dd", dd, _abs_coeff_sum(ddd))):
        sup[key] = _interval_sup(np.abs(np.polyval(p, z)), slope_sum, h)
    ad = np.abs(np.polyval(d, z))
    inf_d = np.minimum(ad[:-1], ad[1:]) - _abs_coeff_sum(dd) * h / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.where(inf_d > 0, (sup["dn"] * sup["d"] + sup["n"] * sup["dd"])
                         / np.maximum(inf_d, TINY) ** 2, np.inf)
        absb = np.where(inf_d > 0, sup["n"] / np.maximum(inf_d, TINY), np.inf)
    return absb, slope


def product_rise_bound(factors, omega) -> np.ndarray:
    """Per-interval bound of how far ``prod_i |N_i/D_i|(e^{j omega})`` can rise above the larger
    of its two end values: ``h/2`` times the slope bound of the product
    (``|(fg)'| <= |f'| sup|g| + sup|f| |g'|``, from :func:`rational_slope_bounds`).

    Parameters
    ----------
    factors : sequence of (num, den)
        The rational factors (descending powers of ``z``), or an object with
        ``bounds(omega)``.
    omega : array_like, shape (n,)
        Increasing grid, rad/sample.

    Examples
    --------
    The FIR ``z - 0.5`` (``|p'| <= 1``) on a grid of step 0.1 rises at most ``0.1 / 2``:

    >>> import numpy as np
    >>> r = product_rise_bound([([1.0, -0.5], [1.0])], np.linspace(0, 1, 11))
    >>> bool(np.allclose(r, 0.1 / 2))
    True
    """
    w = np.asarray(omega, dtype=float)
    _, slope = product_bounds(factors, w)
    return slope * np.diff(w) / 2


def _factors_rise(name, factors, w, v, grid_value, bound) -> tuple[float, bool]:
    """``(bound_between_points, proven)`` of :func:`continuum_check` with ``factors``."""
    if not np.allclose(factor_values(factors, w), v, rtol=FACTORS_RTOL, atol=FACTORS_ATOL):
        raise ValueError(f"{name}: factors do not reproduce the checked function on the "
                         "grid")
    upper = np.maximum(v[:-1], v[1:]) + product_rise_bound(factors, w)
    return (float(np.max(upper) - grid_value),
            bool(np.all(np.isfinite(upper)) and np.max(upper) < bound))


def _not_finite(name: str, bound: float, points: int, description: str, proven) -> Check:
    """The failed check of a function that is not finite on the grid."""
    return Check(name=name, value=np.inf, bound=float(bound), worst_frequency_hz=None,
                 grid_points=int(points), description=description, grid_value=np.inf,
                 bound_between_points=None, proven=proven)


def _rise(name, w, v, grid_value, bound, factors, upper_of, levels):
    """``(bound_between_points, proven)`` of :func:`continuum_check`: from ``factors``, from
    ``upper_of`` with interval splitting, or ``(None, None)`` with neither."""
    if factors is not None:
        return _factors_rise(name, factors, w, v, grid_value, bound)
    if upper_of is not None:
        top, _ = split_cells(grid_bounds(upper_of), w, threshold=bound, levels=levels,
                             max_cells=UPPER_OF_MAX_CELLS)
        return top - grid_value, bool(np.isfinite(top) and top < bound)
    return None, None


def continuum_check(name: str, fun, *, bound: float, omega, fs_hz: float | None,
                    factors=None, upper_of=None, levels: int = UPPER_OF_LEVELS,
                    description: str = "", hz=None) -> Check:
    """A check on the unit circle proven over the whole band: grid maximum, local refinement,
    between-points bound.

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
        an upper bound of ``fun`` over the continuum -- is below ``bound``.
    upper_of : callable, optional
        Instead of ``factors``, for a function that is not a product of moduli of rational
        factors: ``upper_of(grid)`` returns an upper bound of ``fun`` on each interval of an
        increasing grid (e.g. :meth:`~synth.certify.enclosure.Enclosure.sup` of
        :func:`synth.certify.slope_bounds.small_gain_enclosure`).  Intervals whose bound
        reaches ``bound`` are split and bounded again
        (:func:`synth.certify.splitting.split_cells` of
        :func:`~synth.certify.splitting.grid_bounds`, at most ``UPPER_OF_MAX_CELLS`` a level,
        the rest keeping their bound).  With neither, the check is refined but sampled only
        (``proven = None``).
    levels : int
        The splitting levels with ``upper_of``.
    description : str
    hz : callable, optional
        ``omega -> Hz`` when ``fs_hz`` is None.

    Returns
    -------
    Check
        ``value``: the refined worst value (``>=`` the grid maximum ``grid_value``,
        :func:`synth.certify.splitting.refine_maximum`); ``worst_frequency_hz`` where it
        occurs; ``bound_between_points`` the largest interval bound minus ``grid_value``;
        ``proven`` whether that bound is below ``bound``.

    Raises
    ------
    ValueError
        ``factors`` do not reproduce ``fun`` on the grid, or both ``factors`` and
        ``upper_of`` are given (developer errors).

    Examples
    --------
    ``|1 - 0.5 e^{-j omega}| = |z - 0.5| / |z|`` peaks at 1.5 at ``omega = pi``:

    >>> import numpy as np
    >>> f = lambda w: np.abs(1 - 0.5 * np.exp(-1j * np.asarray(w)))
    >>> c = continuum_check("x", f, bound=1.6, omega=np.linspace(0, np.pi, 65),
    ...                     fs_hz=2 * np.pi, factors=[([1.0, -0.5], [1.0, 0.0])])
    >>> round(c.value, 9), c.proven, bool(c.grid_value + c.bound_between_points < 1.6)
    (1.5, True, True)
    """
    if factors is not None and upper_of is not None:
        raise ValueError(f"{name}: expected factors or upper_of, not both")
    w = np.asarray(omega, dtype=float)
    v = np.asarray(fun(w), dtype=float)
    to_hz = hz if hz is not None else (lambda x: x * fs_hz / (2 * np.pi))
    if not np.all(np.isfinite(v)):  # a pole on the grid: failed, proven or not
        return _not_finite(name, bound, v.size, description,
                           False if factors or upper_of is not None else None)
    grid_value = float(v.max())
    w_best, value = refine_maximum(fun, w, v)
    rise, proven = _rise(name, w, v, grid_value, bound, factors, upper_of, levels)
    return Check(name=name, value=value, bound=float(bound),
                 worst_frequency_hz=float(to_hz(w_best)), grid_points=int(v.size),
                 description=description, grid_value=grid_value,
                 bound_between_points=rise, proven=proven)


# -- F(z, d): a variable fractional-delay filter, over omega and d ---------------------------

def product_bounds(factors, w) -> tuple[np.ndarray, np.ndarray]:
    """Per-interval ``sup`` and slope bounds of ``prod_i |N_i/D_i|`` (ones/zeros without
    factors), from :func:`rational_slope_bounds` and the product rule; ``factors`` may
    instead be an object with ``values(omega)`` and ``bounds(omega) -> (sup, slope)``."""
    if hasattr(factors, "bounds"):
        return factors.bounds(w)
    sup_abs, slope = np.ones(w.size - 1), np.zeros(w.size - 1)
    for num, den in factors or ():
        a, s = rational_slope_bounds(num, den, w)
        with np.errstate(invalid="ignore", over="ignore"):
            slope, sup_abs = slope * a + sup_abs * s, sup_abs * a
    return sup_abs, np.where(np.isnan(slope), np.inf, slope)


def factor_values(factors, w) -> np.ndarray:
    """``prod_i |N_i/D_i|`` at the frequencies ``w`` (ones without factors), or the values of
    a factors object that computes its own (``factors.values(w)``)."""
    if hasattr(factors, "values"):
        return np.asarray(factors.values(np.asarray(w, dtype=float)), dtype=float)
    z = np.exp(1j * np.asarray(w, dtype=float))
    out = np.ones(z.shape)
    for num, den in factors or ():
        out = out * np.abs(np.polyval(np.asarray(num, complex), z)
                           / np.polyval(np.asarray(den, complex), z))
    return out
