"""The joint least-squares FIR inverse: the product ``G F``, not the inverse's elements.

Beyond Omidbeike et al. [1]_, which fits each element of ``G^-1`` (eq. 11,
:func:`synth.filters.fir_inverse.fit_elementwise`):

* :func:`fit_joint` -- ``sum_k W(k) ||G(k) F(k) - I e^{-j w_k q}||_F^2``, the product the
  feedforward needs, without inverting ``G(k)``.  The columns of ``F`` decouple; their
  common Gram matrix is block-Toeplitz and built by FFT, and the solve is a Cholesky
  factorisation with one step of refinement on the true residual (corrected semi-normal
  equations, Bjorck [2]_): a dense QR of the ``2 n M x n p`` system (24006 x 1200 at the
  paper size) costs ~100x more.
* :func:`fit_joint_cvxpy` -- the same least squares through :func:`synth.solve.solve`, on
  a Cholesky-compressed system of ``n p`` rows.
* :func:`product_objective` -- the product error of given taps.

The taps, the grid and the delay are those of :mod:`synth.filters.fir_inverse`.  The sums
over the grid are FFTs on the one-sided uniform grid ``pi k / (M - 1)`` and direct sums on
any other (a measured response's own frequencies).

References
----------
.. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
.. [2] A. Bjorck, "Stability analysis of the method of seminormal equations for linear
   least squares problems", Linear Algebra Appl. 88/89, 1987.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
from scipy import linalg

from ..lti import fir_response
from ..solve import solve
from .fir_inverse import Fit, fit_weights

__all__ = ["fit_joint", "fit_joint_cvxpy", "product_objective"]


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

    Parameters
    ----------
    omega : ndarray, shape (M,)
        Grid (rad/sample).
    G : ndarray, shape (M, n, n)
        The plant's response.
    taps : ndarray, shape (n, n, p)
        Causal taps of ``F``.
    q : int
        Delay.
    weight : ndarray, shape (M,), optional
        ``W(k)`` (default 1).

    Returns
    -------
    float
        The weighted product error (the joint fit's cost without its regulariser).

    Examples
    --------
    >>> w = np.linspace(0, np.pi, 33)
    >>> G = np.exp(-1j * w)[:, None, None] * 2.0          # 2 z^-1
    >>> taps = np.array([[[0.0, 0.5, 0.0]]])              # 0.5 z^-1: G F = z^-2
    >>> round(product_objective(w, G, taps, 2), 12)
    0.0
    """
    w = fit_weights(weight, len(omega))
    n = G.shape[1]
    F = fir_response(taps, omega)
    E = G @ F - np.eye(n)[None] * np.exp(-1j * omega * q)[:, None, None]
    return float(np.sum(w * np.sum(np.abs(E) ** 2, axis=(1, 2))))


def fit_joint(omega, G, p: int, q: int, *, weight=None, tap_energy: float = 0.0,
              refine: int = 1) -> Fit:
    """Joint FIR fit of the whole matrix: the product error, not the inverse's elements.

    Minimises ``sum_k W(k) ||G(k) A(k) - I e^{-j w_k q}||_F^2 + tap_energy ||a||^2``
    over the causal taps, ``A(k) = sum_n a_n e^{-j w_k n}``.  Beyond [1]_, which
    fits each element of ``G^-1`` (eq. 11): the joint cost weights the inverse's
    error by ``G^H G``, so it needs no inverse of an ill-conditioned ``G(k)``.

    Parameters
    ----------
    omega : ndarray, shape (M,)
        Fit grid (rad/sample).
    G : ndarray, shape (M, n, n)
        The plant estimate.
    p, q : int
        Taps and delay.
    weight : ndarray, optional
        ``W(k)`` (default 1).
    tap_energy : float
        Weight of the tap-energy regulariser.
    refine : int
        Refinement steps of the corrected semi-normal equations.

    Returns
    -------
    Fit
        The taps, shape ``(n, n, p)``, and the objective at them.

    Examples
    --------
    >>> w = np.linspace(0, np.pi, 65)
    >>> G = (1.0 / (1 - 0.5 * np.exp(-1j * w)))[:, None, None]   # 1/(1 - 0.5 z^-1)
    >>> f = fit_joint(w, G, 4, 1)                                # inverse: z^-1 (1 - 0.5 z^-1)
    >>> (np.round(f.taps[0, 0], 8) + 0.0).tolist()  # + 0.0: no -0
    [0.0, 1.0, -0.5, 0.0]
    """
    w = fit_weights(weight, len(omega))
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

    Parameters
    ----------
    omega, G, p, q, weight, tap_energy
        As :func:`fit_joint`.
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
    >>> G = (1.0 / (1 - 0.5 * np.exp(-1j * w)))[:, None, None]
    >>> f = fit_joint_cvxpy(w, G, 4, 1)
    >>> f.status, bool(np.allclose(f.taps[0, 0], [0.0, 1.0, -0.5, 0.0], atol=1e-6))
    ('optimal', True)
    """
    w = fit_weights(weight, len(omega))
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
