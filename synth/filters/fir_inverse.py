"""The least-squares FIR inverse: fit of a frequency response's inverse, and windowing.

Omidbeike et al. [1]_ eq. (8)-(16): least squares per element or jointly, then a window.
Taps are stored causally: ``a[i, j, n]``, ``n = 0..p-1``, so the implemented
filter is ``z^-q F_ij = a_0 + a_1 z^-1 + ... + a_{p-1} z^{-(p-1)}`` and the
feedforward aims at ``G F = I z^-q`` ([1]_ Sec. V-B): the zero-phase fit of ``F``
centred on the delay ``q``.  The fit grid is the
ETFE's one-sided uniform grid ``omega_k = pi k / (M - 1)``; because the taps
are real, its Hermitian mirror adds nothing (eq. 11 summed over both halves
counts each interior frequency twice).  The least squares is per frequency, so any
grid serves (a measured response's own frequencies): the joint fit's sums over the
grid are FFTs on the uniform grid and direct sums on any other
(:mod:`synth.filters.fir_inverse_joint`).

* :func:`fit_elementwise` -- eq. (11) for every element of ``H = G^-1``: one
  real-stacked least-squares matrix shared by all ``n^2`` elements, solved by
  a Householder QR of ``[A | B]`` (no normal equations).
* :func:`fit_elementwise_cvxpy` -- the same least squares through
  :func:`synth.solve.solve`, on a QR-compressed system of ``p`` rows;
* the joint fit of the product ``G F`` (beyond [1]_) is in
  :mod:`synth.filters.fir_inverse_joint`;
* :func:`window_taps` -- eq. (12)-(16): the taps times a window centred on the delay;
  :func:`parse_window` reads a window of a problem file.

Used by the tasks ``fir_inverse`` (the feedforward) and ``compose`` (its learning filter).

References
----------
.. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING

import cvxpy as cp
import numpy as np
from scipy import linalg
from scipy import signal as sps

from ..lti import fir_response
from ..solve import solve

if TYPE_CHECKING:
    from ..problem.reader import Reader

__all__ = ["Fit", "elementwise_objective", "eq9_delay", "fit_elementwise",
           "fit_elementwise_cvxpy", "parse_window", "window_taps", "window_values"]


@dataclass(frozen=True)
class Fit:
    """A fitted FIR matrix.

    Attributes
    ----------
    taps : ndarray, shape (n, n, p)
        Causal taps ``a[i, j, n]`` (before windowing).
    delay : int
        ``q``.
    objective : float
        The fit's least-squares objective at ``taps`` (regulariser included).
    status : str
        ``"optimal"`` for the closed forms, else the solver status.
    seconds : float
        Wall time of the solve.
    solver_seconds : float or None
    """

    taps: np.ndarray
    delay: int
    objective: float | None
    status: str = "optimal"
    seconds: float = 0.0
    solver_seconds: float | None = None


def eq9_delay(p: int) -> int:
    """The delay ``q`` of Omidbeike et al. [1]_ eq. (9): ``p/2`` for even ``p``, ``(p+1)/2``
    for odd.

    Parameters
    ----------
    p : int
        The number of taps.

    Returns
    -------
    int
        The delay ``q`` the fit centres the taps on.

    Examples
    --------
    >>> eq9_delay(400), eq9_delay(7)
    (200, 4)
    """
    return p // 2 if p % 2 == 0 else (p + 1) // 2


def fit_weights(weight, m_grid: int) -> np.ndarray:
    w = np.ones(m_grid) if weight is None else np.asarray(weight, dtype=float)
    if w.shape != (m_grid,) or np.any(~np.isfinite(w)) or np.any(w < 0):
        raise ValueError(f"weight: expected {m_grid} finite non-negative values, "
                         f"got shape {w.shape}")
    return w


def _elementwise_rhs(omega, H, q, weight):
    """Real-stacked, weighted right-hand sides of eq. (10)-(11): ``B`` (2M x n^2)."""
    sw = np.sqrt(weight)[:, None]
    b = sw * (H.reshape(len(omega), -1) * np.exp(-1j * omega * q)[:, None])
    return np.vstack([b.real, b.imag])


def _stacked_basis(omega, p, weight):
    sw = np.sqrt(weight)[:, None]
    X = sw * np.exp(-1j * np.outer(omega, np.arange(p)))  # causal basis; target H e^{-j w q}
    return np.vstack([X.real, X.imag])


_QR_CACHE: dict = {}
_QR_CACHE_BYTES = 200e6  # least recently used factorisations are dropped beyond this
# every read and write of _QR_CACHE (the threads of a worker design at once); the
# factorisation itself runs outside it
_QR_LOCK = threading.Lock()


def _qr(omega, p, weight, tap_energy):
    """Householder QR of the stacked basis (``mode="raw"``), cached per grid, ``p``, ``W``.

    The basis does not depend on ``H`` or ``q``, so designs that share the grid (another
    window, another plant estimate) reuse the factorisation.  Safe with several threads: two
    that miss the same key at once both factorise (the same numbers), the last one stored.
    """
    key = (len(omega), hash(np.asarray(omega, dtype=float).tobytes()), p,
           hash(weight.tobytes()), float(tap_energy))
    with _QR_LOCK:
        hit = _QR_CACHE.pop(key, None)
        if hit is not None:
            _QR_CACHE[key] = hit  # most recently used last
            return hit
    A = _stacked_basis(omega, p, weight)
    if tap_energy > 0:
        A = np.vstack([A, np.sqrt(tap_energy) * np.eye(p)])
    (qr, tau), r = linalg.qr(A, mode="raw", check_finite=False)
    entry = (qr, tau, np.triu(r[:p, :p]))
    with _QR_LOCK:
        _QR_CACHE.pop(key, None)
        _QR_CACHE[key] = entry
        while (len(_QR_CACHE) > 1
               and sum(v[0].nbytes for v in _QR_CACHE.values()) > _QR_CACHE_BYTES):
            _QR_CACHE.pop(next(iter(_QR_CACHE)))
    return entry


def _apply_qt(qr, tau, B):
    """``Q^T B`` with the stored Householder reflectors (LAPACK ``ormqr``)."""
    ormqr, = linalg.get_lapack_funcs(("ormqr",), (qr,))
    lwork = max(1, B.shape[1]) * 64
    cq, _, info = ormqr("L", "T", qr, tau, np.asfortranarray(B), lwork)
    if info != 0:
        raise RuntimeError(f"LAPACK ormqr failed with info = {info}")
    return cq


def _compressed(omega, H, p, q, weight, tap_energy):
    """``R`` (p x p), ``C = (Q^T B)[:p]`` and the residual rows ``(Q^T B)[p:]``."""
    B = _elementwise_rhs(omega, H, q, weight)
    if tap_energy > 0:
        B = np.vstack([B, np.zeros((p, B.shape[1]))])
    qr, tau, R = _qr(omega, p, weight, tap_energy)
    QtB = _apply_qt(qr, tau, B)
    return R, QtB[:p], QtB[p:]


def fit_elementwise(omega, H, p: int, q: int, *, weight=None, tap_energy: float = 0.0) -> Fit:
    """Least-squares FIR fit of every element of ``H`` ([1]_ eq. 10-11), by QR.

    Minimises, for each ``(i, j)``, ``sum_k W(k) |F_ij(e^{j w_k}) - H_ij(k)|^2 +
    tap_energy ||a_ij||^2`` with ``F_ij = z^q a^T z`` (eq. 8).  One Householder QR of the
    real-stacked basis serves all ``n^2`` elements; the objective is the residual norm
    of the rotated right-hand sides (no normal equations anywhere).

    Parameters
    ----------
    omega : ndarray, shape (M,)
        Fit grid (rad/sample).
    H : ndarray, shape (M, n, n)
        Inverse response ``G_hat(k)^-1`` (eq. 7).
    p, q : int
        Taps and delay (eq. 9).
    weight : ndarray, shape (M,), optional
        ``W(k)`` (default 1).
    tap_energy : float
        Weight of the tap-energy regulariser.

    Returns
    -------
    Fit
        The taps, shape ``(n, n, p)``, and the residual objective.

    Examples
    --------
    >>> w = np.linspace(0, np.pi, 65)
    >>> H = (0.5 + 0.25 * np.exp(-1j * w))[:, None, None]  # exactly an FIR
    >>> f = fit_elementwise(w, H, 4, 2)
    >>> np.round(f.taps[0, 0], 10).tolist() == [0.0, 0.0, 0.5, 0.25]
    True
    """
    w = fit_weights(weight, len(omega))
    R, C, rest = _compressed(omega, H, p, q, w, tap_energy)
    taps = linalg.solve_triangular(R, C, check_finite=False)
    n = H.shape[1]
    return Fit(taps=taps.T.reshape(n, n, p), delay=q, objective=float(np.sum(rest**2)))


def elementwise_objective(omega, H, taps, q, *, weight=None, tap_energy: float = 0.0) -> float:
    """Eq. (11) summed over the elements, evaluated directly at ``taps`` (n, n, p).

    Parameters
    ----------
    omega : ndarray, shape (M,)
        Grid (rad/sample).
    H : ndarray, shape (M, n, n)
        The inverse response the taps fit.
    taps : ndarray, shape (n, n, p)
        Causal taps.
    q : int
        Delay.
    weight : ndarray, shape (M,), optional
        ``W(k)`` (default 1).
    tap_energy : float
        Weight of the tap-energy regulariser.

    Returns
    -------
    float
        ``sum_k W(k) sum_ij |F_ij(k) - H_ij(k) e^{-j w_k q}|^2 + tap_energy ||a||^2``.

    Examples
    --------
    >>> w = np.linspace(0, np.pi, 33)
    >>> H = (0.5 + 0.25 * np.exp(-1j * w))[:, None, None]
    >>> taps = np.array([[[0.0, 0.5, 0.25]]])    # z^-1 H: exact for q = 1
    >>> round(elementwise_objective(w, H, taps, 1), 12), elementwise_objective(w, H, taps, 1,
    ...                                                                           tap_energy=2.0)
    (0.0, 0.625)
    """
    w = fit_weights(weight, len(omega))
    E = fir_response(taps, omega) - H * np.exp(-1j * omega * q)[:, None, None]
    return float(np.sum(w[:, None, None] * np.abs(E) ** 2) + tap_energy * np.sum(taps**2))


def fit_elementwise_cvxpy(omega, H, p: int, q: int, *, weight=None, tap_energy: float = 0.0,
                          solver: str = "CLARABEL", solver_options=None) -> Fit:
    """The least squares of :func:`fit_elementwise` as a CVXPY problem.

    The stacked system ``A a ~ B`` (``A`` real ``2M x p``) is compressed by its QR
    factorisation: ``||B - A T||^2 = ||R T - C||^2 + c_0`` with ``R`` (``p x p``),
    ``C = Q_1^T B`` (``p x n^2``) and ``c_0 = ||Q_2^T B||^2``, so CVXPY sees ``p`` rows per
    element instead of ``2M``; the tap-energy term ``tap_energy ||T||^2`` is given to
    CVXPY as is.  The reported objective adds ``c_0`` back (eq. 11 over the elements).

    Parameters
    ----------
    omega, H, p, q, weight, tap_energy
        As :func:`fit_elementwise`.
    solver : str
        The CVXPY solver.
    solver_options : dict, optional
        Passed to :func:`synth.solve.solve`.

    Returns
    -------
    Fit
        ``taps`` ``None`` when the solver returned no point; ``status`` the solver's.

    Examples
    --------
    >>> w = np.linspace(0, np.pi, 65)
    >>> H = (0.5 + 0.25 * np.exp(-1j * w))[:, None, None]
    >>> f = fit_elementwise_cvxpy(w, H, 4, 2)
    >>> f.status, bool(np.allclose(f.taps[0, 0], [0.0, 0.0, 0.5, 0.25], atol=1e-6))
    ('optimal', True)
    """
    w = fit_weights(weight, len(omega))
    R, C, rest = _compressed(omega, H, p, q, w, 0.0)
    c0 = float(np.sum(rest**2))
    T = cp.Variable((p, C.shape[1]))
    obj = cp.sum_squares(R @ T - C)
    if tap_energy > 0:
        obj = obj + tap_energy * cp.sum_squares(T)
    res = solve(cp.Problem(cp.Minimize(obj)), solver=solver, solver_options=solver_options,
                context="fir_inverse element-wise LS (eq. 11)")
    n = H.shape[1]
    taps = None if T.value is None else np.asarray(T.value).T.reshape(n, n, p)
    objective = None if res.objective is None else res.objective + c0
    return Fit(taps=taps, delay=q, objective=objective, status=res.status, seconds=res.seconds,
               solver_seconds=res.solver_seconds)


def window_values(p: int, q: int, window) -> np.ndarray:
    """The window ``gamma(n)``, ``n = 0..p-1``, centred on the delay ``q`` (eq. 12-16).

    ``window`` is ``None``/``"none"`` (no window: the truncated LS filter), or any
    :func:`scipy.signal.get_window` spec (``"hann"``, ``("kaiser", 8.0)``, ...).  A
    symmetric window of odd length ``2 max(q, p-1-q) + 1`` is centred on ``n = q``
    and sampled on the taps: the circular shift by ``M/2`` before windowing of [1]_
    (eq. 14-16) is this centring.

    Parameters
    ----------
    p : int
        The number of taps.
    q : int
        The delay the window is centred on.
    window : None, str or tuple
        ``None``, ``"none"``, or a :func:`scipy.signal.get_window` window.

    Returns
    -------
    ndarray, shape (p,)
        The window's values on the taps (ones for no window).

    Examples
    --------
    >>> np.round(window_values(4, 2, "hann"), 3).tolist()
    [0.0, 0.5, 1.0, 0.5]
    """
    if window is None or (isinstance(window, str) and window == "none"):
        return np.ones(p)
    half = max(q, p - 1 - q)
    g = sps.get_window(window, 2 * half + 1, fftbins=False)
    return g[np.arange(p) - q + half]


def window_taps(taps, q: int, window) -> np.ndarray:
    """``taps * gamma`` (eq. 12/15) with :func:`window_values`.

    Parameters
    ----------
    taps : array_like, shape (..., p)
        Causal taps (the last axis).
    q : int
        The delay the window is centred on.
    window : None, str or tuple
        As :func:`window_values`.

    Returns
    -------
    ndarray
        The windowed taps, the shape of ``taps``.

    Examples
    --------
    >>> window_taps([[[2.0, 2.0, 2.0, 2.0]]], 2, "hann").tolist()
    [[[0.0, 1.0, 2.0, 1.0]]]
    """
    taps = np.asarray(taps, dtype=float)
    return taps * window_values(taps.shape[-1], q, window)


def parse_window(value, r: Reader | None = None, key: str = "window"):
    """A window of a problem file: ``"none"`` -> ``None``; a scipy window name (optionally
    with parameters) as is.

    Parameters
    ----------
    value : None, str or tuple
        The window as read (``"none"``, ``"hann"``, ``("kaiser", 8.0)``, ...).
    r : synth.problem.reader.Reader, optional
        The section it was read from: the error then names the key in its file.
    key : str
        The key, for the error message.

    Returns
    -------
    None, str or tuple
        ``None`` for no window, else ``value`` (what :func:`window_values` takes).

    Raises
    ------
    synth.ProblemError
        Through ``r``, for a name :func:`scipy.signal.get_window` does not know.
    ValueError
        The same without ``r``.

    Examples
    --------
    >>> parse_window("none") is None, parse_window(("kaiser", 8.0))
    (True, ('kaiser', 8.0))
    >>> parse_window("hanning-ish")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: window: expected 'none' or a scipy.signal.get_window window (e.g. 'hann', ...
    """
    if value in (None, "none"):
        return None
    try:
        sps.get_window(value, 9, fftbins=False)
    except (ValueError, TypeError) as exc:
        msg = (f"expected 'none' or a scipy.signal.get_window window (e.g. 'hann', "
               f"'blackman'), got {value!r}: {exc}")
        if r is not None:
            raise r.error(key, msg) from None
        raise ValueError(f"{key}: {msg}") from None
    return value
