"""The FIR fit (seed 004 eq. 8-16): least squares per element or jointly, and windowing.

Taps are stored causally: ``a[i, j, n]``, ``n = 0..p-1``, so the implemented
filter is ``z^-q F_ij = a_0 + a_1 z^-1 + ... + a_{p-1} z^{-(p-1)}`` and the
feedforward aims at ``G F = I z^-q`` (seed 004 Sec. V-B).  The fit grid is the
ETFE's one-sided uniform grid ``omega_k = pi k / (M - 1)``; because the taps
are real, its Hermitian mirror adds nothing (eq. 11 summed over both halves
counts each interior frequency twice).  The least squares is per frequency, so any
grid serves (a measured response's own frequencies, ``identification.source =
"measured"``): the joint fit's sums over the grid are FFTs on the uniform grid and
direct sums on any other.

* :func:`fit_elementwise` -- eq. (11) for every element of ``H = G^-1``: one
  real-stacked least-squares matrix shared by all ``n^2`` elements, solved by
  a Householder QR of ``[A | B]`` (no normal equations).
* :func:`fit_joint` -- beyond the seed: ``sum_k W(k) ||G(k) F(k) - I e^{-j w_k q}||_F^2``,
  the product the feedforward needs, without inverting ``G(k)``.  The columns of
  ``F`` decouple; their common Gram matrix is block-Toeplitz and built by FFT,
  and the solve is a Cholesky factorisation with one step of refinement on the
  true residual (corrected semi-normal equations, Bjorck 1987): a dense QR of the
  ``2 n M x n p`` system (24006 x 1200 at the paper size) costs ~100x more.
* ``*_cvxpy`` -- the same least squares through :func:`synth.solve.solve`, on a
  QR- (element-wise) or Cholesky- (joint) compressed system of ``p`` (``n p``) rows.
* :func:`window_taps` -- eq. (12)-(16): the taps times a window centred on the delay.
"""

from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from scipy import linalg
from scipy import signal as sps

from ...lti import fir_response
from ...solve import solve

__all__ = ["Fit", "elementwise_objective", "eq9_delay", "fit_elementwise",
           "fit_elementwise_cvxpy", "fit_joint", "fit_joint_cvxpy", "product_objective",
           "window_taps", "window_values"]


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
    """The delay ``q`` of seed 004 eq. (9): ``p/2`` for even ``p``, ``(p+1)/2`` for odd.

    Examples
    --------
    >>> eq9_delay(400), eq9_delay(7)
    (200, 4)
    """
    return p // 2 if p % 2 == 0 else (p + 1) // 2


def _weights(weight, m_grid: int) -> np.ndarray:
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


def _qr(omega, p, weight, tap_energy):
    """Householder QR of the stacked basis (``mode="raw"``), cached per grid, ``p``, ``W``.

    The basis does not depend on ``H`` or ``q``, so designs that share the grid (another
    window, another plant estimate) reuse the factorisation.
    """
    key = (len(omega), hash(np.asarray(omega, dtype=float).tobytes()), p,
           hash(weight.tobytes()), float(tap_energy))
    if key in _QR_CACHE:
        _QR_CACHE[key] = _QR_CACHE.pop(key)  # most recently used last
        return _QR_CACHE[key]
    A = _stacked_basis(omega, p, weight)
    if tap_energy > 0:
        A = np.vstack([A, np.sqrt(tap_energy) * np.eye(p)])
    (qr, tau), r = linalg.qr(A, mode="raw", check_finite=False)
    _QR_CACHE[key] = (qr, tau, np.triu(r[:p, :p]))
    while len(_QR_CACHE) > 1 and sum(v[0].nbytes for v in _QR_CACHE.values()) > _QR_CACHE_BYTES:
        _QR_CACHE.pop(next(iter(_QR_CACHE)))
    return _QR_CACHE[key]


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
    """Least-squares FIR fit of every element of ``H`` (seed 004 eq. 10-11), by QR.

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

    Examples
    --------
    >>> w = np.linspace(0, np.pi, 65)
    >>> H = (0.5 + 0.25 * np.exp(-1j * w))[:, None, None]  # exactly an FIR
    >>> f = fit_elementwise(w, H, 4, 2)
    >>> np.round(f.taps[0, 0], 10).tolist() == [0.0, 0.0, 0.5, 0.25]
    True
    """
    w = _weights(weight, len(omega))
    R, C, rest = _compressed(omega, H, p, q, w, tap_energy)
    taps = linalg.solve_triangular(R, C, check_finite=False)
    n = H.shape[1]
    return Fit(taps=taps.T.reshape(n, n, p), delay=q, objective=float(np.sum(rest**2)))


def elementwise_objective(omega, H, taps, q, *, weight=None, tap_energy: float = 0.0) -> float:
    """Eq. (11) summed over the elements, evaluated directly at ``taps`` (n, n, p)."""
    w = _weights(weight, len(omega))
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
    """
    w = _weights(weight, len(omega))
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


def _uniform(omega) -> bool:
    """``omega`` is the one-sided uniform grid ``pi k / (M - 1)`` (the FFT applies)."""
    M = len(omega)
    return M >= 2 and np.allclose(omega, np.pi * np.arange(M) / (M - 1), rtol=0, atol=1e-12)


def _sum_exp(omega, v, lags, sign: int):
    """``sum_k v[k] e^{sign j w_k d}`` for each lag ``d``: shape ``(len(lags), *v.shape[1:])``.

    On the uniform grid an FFT of the one-sided sequence zero-extended to ``2 (M - 1)``
    (``d`` taken modulo it); on any other grid the direct sum.
    """
    M = len(omega)
    lags = np.asarray(lags)
    if _uniform(omega):
        nfft = 2 * (M - 1)
        e = (np.fft.fft(v, n=nfft, axis=0) if sign < 0
             else nfft * np.fft.ifft(v, n=nfft, axis=0))
        return e[lags % nfft]
    E = np.exp(sign * 1j * np.outer(lags, omega))  # (lags, M)
    return np.tensordot(E, v, axes=(1, 0))


def _joint_normal(omega, G, p, q, weight):
    """Gram matrix (n p x n p, shared by all columns) and right-hand sides (n p x n)."""
    n = G.shape[1]
    Mg = np.einsum("kil,kim->klm", G.conj(), G) * weight[:, None, None]
    # c[d] = sum_k Mg(k) e^{-j w_k d} for the lags d = n' - n in (-p, p)
    lags = np.arange(-(p - 1), p)
    c = _sum_exp(omega, Mg, lags, -1)
    idx = (np.arange(p)[None, :] - np.arange(p)[:, None]) + (p - 1)  # lag n' - n
    gram = np.block([[c[idx, a, b].real for b in range(n)] for a in range(n)])
    # rhs_j[l, n] = Re sum_k W conj(G_jl(k)) e^{j w_k (n - q)}
    v = weight[:, None, None] * np.conj(G)  # v[k, j, l]
    e = _sum_exp(omega, v, np.arange(p) - q, +1)
    rhs = np.stack([e[:, j, :].T.reshape(-1).real for j in range(n)], axis=1)
    return gram, rhs


def _joint_apply(omega, G, x):
    """``G(k) F_col(k)`` for stacked taps ``x`` (n p x cols): shape ``(M, n, cols)``."""
    n = G.shape[1]
    p = x.shape[0] // n
    F = fir_response(x.T.reshape(x.shape[1], n, p), omega)  # (M, cols, n)
    return np.einsum("kil,kcl->kic", G, F)


def _joint_residual(omega, G, x, q, weight):
    n = G.shape[1]
    r = -_joint_apply(omega, G, x)
    r[:, np.arange(n), np.arange(n)] += np.exp(-1j * omega * q)[:, None]
    return r * np.sqrt(weight)[:, None, None]


def _joint_adjoint(omega, G, r, p, weight):
    """``A^T r`` of the real-stacked joint system for complex residuals ``r`` (M, n, cols)."""
    v = np.einsum("kil,kic->klc", G.conj(), r * np.sqrt(weight)[:, None, None])
    e = _sum_exp(omega, v, np.arange(p), +1)  # (p, n, cols)
    n = G.shape[1]
    return np.transpose(e.real, (1, 0, 2)).reshape(n * p, -1)


def product_objective(omega, G, taps, q, *, weight=None) -> float:
    """``sum_k W(k) ||G(k) F(k) - I e^{-j w_k q}||_F^2`` for causal ``taps`` (n, n, p).

    Examples
    --------
    >>> w = np.linspace(0, np.pi, 33)
    >>> G = np.exp(-1j * w)[:, None, None] * 2.0          # 2 z^-1
    >>> taps = np.array([[[0.0, 0.5, 0.0]]])              # 0.5 z^-1: G F = z^-2
    >>> round(product_objective(w, G, taps, 2), 12)
    0.0
    """
    w = _weights(weight, len(omega))
    n = G.shape[1]
    F = fir_response(taps, omega)
    E = G @ F - np.eye(n)[None] * np.exp(-1j * omega * q)[:, None, None]
    return float(np.sum(w * np.sum(np.abs(E) ** 2, axis=(1, 2))))


def fit_joint(omega, G, p: int, q: int, *, weight=None, tap_energy: float = 0.0,
              refine: int = 1) -> Fit:
    """Joint FIR fit of the whole matrix: the product error, not the inverse's elements.

    Minimises ``sum_k W(k) ||G(k) A(k) - I e^{-j w_k q}||_F^2 + tap_energy ||a||^2``
    over the causal taps, ``A(k) = sum_n a_n e^{-j w_k n}``.  Beyond seed 004, which
    fits each element of ``G^-1`` (eq. 11): the joint cost weights the inverse's
    error by ``G^H G``, so it needs no inverse of an ill-conditioned ``G(k)``.

    Parameters
    ----------
    omega : ndarray, shape (M,)
    G : ndarray, shape (M, n, n)
        The plant estimate.
    p, q : int
    weight : ndarray, optional
    tap_energy : float
    refine : int
        Refinement steps of the corrected semi-normal equations.

    Returns
    -------
    Fit

    Examples
    --------
    >>> w = np.linspace(0, np.pi, 65)
    >>> G = (1.0 / (1 - 0.5 * np.exp(-1j * w)))[:, None, None]   # 1/(1 - 0.5 z^-1)
    >>> f = fit_joint(w, G, 4, 1)                                # inverse: z^-1 (1 - 0.5 z^-1)
    >>> (np.round(f.taps[0, 0], 8) + 0.0).tolist()  # + 0.0: no -0
    [0.0, 1.0, -0.5, 0.0]
    """
    w = _weights(weight, len(omega))
    n = G.shape[1]
    gram, rhs = _joint_normal(omega, G, p, q, w)
    gram[np.diag_indices_from(gram)] += tap_energy
    cf = linalg.cho_factor(gram, check_finite=False)
    x = linalg.cho_solve(cf, rhs, check_finite=False)
    for _ in range(refine):
        r = _joint_residual(omega, G, x, q, w)
        x = x + linalg.cho_solve(cf, _joint_adjoint(omega, G, r, p, w) - tap_energy * x,
                                 check_finite=False)
    taps = np.transpose(x.reshape(n, p, n), (0, 2, 1))  # x[l*p + t, j] -> taps[l, j, t]
    r = _joint_residual(omega, G, x, q, w)
    obj = float(np.sum(np.abs(r) ** 2) + tap_energy * np.sum(x**2))
    return Fit(taps=taps, delay=q, objective=obj)


def fit_joint_cvxpy(omega, G, p: int, q: int, *, weight=None, tap_energy: float = 0.0,
                    solver: str = "CLARABEL", solver_options=None) -> Fit:
    """The joint least squares of :func:`fit_joint` as a CVXPY problem.

    With the Gram matrix ``A^T A = L L^T`` (Cholesky) and ``g = A^T b``, the cost is
    ``||L^T x - L^-1 g||^2 + (||b||^2 - ||L^-1 g||^2)``: CVXPY sees ``n p`` rows per
    column of ``F``; ``tap_energy ||x||^2`` is given to CVXPY as is.
    """
    w = _weights(weight, len(omega))
    n = G.shape[1]
    gram, rhs = _joint_normal(omega, G, p, q, w)
    L = linalg.cholesky(gram, lower=True, check_finite=False)
    C = linalg.solve_triangular(L, rhs, lower=True, check_finite=False)
    b2 = float(n * np.sum(w))  # ||b||^2: each column targets e_j e^{-j w q} with |.| = 1
    c0 = b2 - float(np.sum(C**2))
    X = cp.Variable(rhs.shape)
    obj = cp.sum_squares(L.T @ X - C)
    if tap_energy > 0:
        obj = obj + tap_energy * cp.sum_squares(X)
    res = solve(cp.Problem(cp.Minimize(obj)), solver=solver, solver_options=solver_options,
                context="fir_inverse joint LS")
    taps = None if X.value is None else np.transpose(np.asarray(X.value).reshape(n, p, n),
                                                     (0, 2, 1))
    objective = None if res.objective is None else res.objective + c0
    return Fit(taps=taps, delay=q, objective=objective, status=res.status, seconds=res.seconds,
               solver_seconds=res.solver_seconds)


def window_values(p: int, q: int, window) -> np.ndarray:
    """The window ``gamma(n)``, ``n = 0..p-1``, centred on the delay ``q`` (eq. 12-16).

    ``window`` is ``None``/``"none"`` (no window: the truncated LS filter), or any
    :func:`scipy.signal.get_window` spec (``"hann"``, ``("kaiser", 8.0)``, ...).  A
    symmetric window of odd length ``2 max(q, p-1-q) + 1`` is centred on ``n = q``
    and sampled on the taps: the seed's circular shift by ``M/2`` before windowing
    (eq. 14-16) is this centring.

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
    """``taps * gamma`` (eq. 12/15) with :func:`window_values`."""
    taps = np.asarray(taps, dtype=float)
    return taps * window_values(taps.shape[-1], q, window)
