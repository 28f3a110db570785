"""Coefficient lists and zero/pole/gain factors: the normal forms behind every system.

Polynomials are coefficient lists in *descending* powers (the convention of
:func:`numpy.polyval`); factors are ``(zeros, poles, gain)`` with conjugate-closed,
read-only complex arrays and a real gain (:mod:`synth.factored`).
"""

from __future__ import annotations

import numpy as np

from .. import factored


def coefficients(c, name: str) -> np.ndarray:
    """Finite 1-D coefficients with leading zeros stripped (``[0.]`` for a zero numerator).

    Parameters
    ----------
    c : array_like
        Coefficients in descending powers.
    name : str
        Named in error messages (``"den"`` may not be all zeros).
    """
    arr = np.atleast_1d(np.asarray(c, dtype=float))
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name}: expected a non-empty 1-D coefficient list, "
                         f"got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite coefficients, got {arr.tolist()}")
    nz = np.flatnonzero(arr)
    if nz.size == 0:
        if name == "den":
            raise ValueError("den: expected a non-zero polynomial, got all zeros")
        return np.zeros(1)
    return arr[nz[0]:]


def factor_roots(f) -> np.ndarray:
    """Roots of one polynomial factor (none for a constant).

    Parameters
    ----------
    f : array_like
        The factor's coefficients, descending powers.
    """
    f = coefficients(f, "factor")
    return np.roots(f) if f.size > 1 else np.zeros(0)


def normalise_factors(zeros, poles, gain) -> tuple:
    """Normalised factors: conjugate-closed complex arrays (read-only) and a real gain.

    Parameters
    ----------
    zeros, poles : array_like
        Roots (complex; conjugate pairs up to rounding).
    gain : float or complex
        Gain (its imaginary part must be rounding only).
    """
    z = factored.conjugate_closed(zeros)
    p = factored.conjugate_closed(poles)
    for a in (z, p):
        a.flags.writeable = False
    g = complex(gain)
    if abs(g.imag) > 1e-9 * max(abs(g), 1e-300):
        raise ValueError(f"gain: expected a real gain, got {gain}")
    return z, p, float(g.real)


def expand_factors(f) -> tuple[np.ndarray, np.ndarray]:
    """``num``/``den`` (descending) of factors: for display, export and polynomial users.

    Parameters
    ----------
    f : tuple
        ``(zeros, poles, gain)``, as :func:`normalise_factors` returns them.
    """
    z, p, k = f
    num = k * (np.real(np.poly(z)) if z.size else np.ones(1))
    den = np.real(np.poly(p)) if p.size else np.ones(1)
    if k == 0.0:
        num = np.zeros(1)
    return num, den


def product_factors(a, b) -> tuple:
    """Factors of the product of two factored systems.

    Parameters
    ----------
    a, b : tuple
        ``(zeros, poles, gain)`` of each system.
    """
    return np.concatenate([a[0], b[0]]), np.concatenate([a[1], b[1]]), a[2] * b[2]

