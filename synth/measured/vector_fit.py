"""Relaxed vector fitting: a stable real-coefficient pole-residue fit of sampled data.

The numerics behind :func:`synth.measured.fit.fit_model` (which chooses the order, the delay
and the weights, and turns the result into a model): :func:`vector_fit_best` fits
``D + sum_i r_i / (x - p_i)`` of order ``n`` to ``F`` at the points ``x`` (``exp(j omega)``
in z, or ``j omega / scale`` in s) and returns ``(poles, residues, D, weighted error)``.

The iteration
    Relaxed vector fitting (Gustavsen and Semlyen 1999; Gustavsen 2006) in the variable
    ``z = exp(j omega)`` or ``s = j omega`` (scaled): with the poles fixed, the weighted
    linearised problem ``w (sigma H - f) = 0`` is a linear least-squares problem in real
    unknowns; the zeros of ``sigma`` are the next poles; a final weighted least-squares
    solve gives the residues.  The partial-fraction basis is well conditioned on both
    uniform and log-spaced grids; the starting poles sit at quantiles of the measured
    frequencies (so a log-spaced grid gets log-spaced starting poles and a uniform grid
    uniform ones); order ``n`` is also started from order ``n - 2``'s poles plus a pair
    where its error is largest, and the better of the two is kept.

When a fit stops
    At the first of: the poles converged (``1e-9`` relative), 20 iterations, or an
    iteration that did not lower the best weighted error by a factor ``exp(-1/(2N))`` --
    one unit of the selection's BIC (``2N`` real residuals, :mod:`synth.measured.fit`):
    an iteration that no longer moves the criterion that compares the fits is not worth
    its cost.  The best iteration is returned.  The stall stop ends the fits of orders
    that cannot reach the data (they creep or wander to the cap): on the noise-free data of
    Li et al. [1]_ it cuts the search from 357 to 93 iterations (what that moved:
    :mod:`synth.measured.fit`, "Cost").

Cost
    Both least-squares problems of an iteration live on one real ``2N x (2n + 2)``
    matrix ``A = ri([w Phi, w, -w F Phi, -w F])`` (``ri``: real parts over imaginary
    parts; the ``w`` column only with ``D``): its first ``n`` (``n + 1``) columns are
    the residue problem's, its last column minus
    that problem's right-hand side, and all of it (with the relaxation row) the next
    relocation's.  One Householder QR of ``A`` (LAPACK ``geqrf``, the ``R`` factor only)
    per basis reduces both to ``(2n + 2)``-row problems with the same solutions,
    residuals and singular values (``Q`` is orthonormal; no normal equations), solved
    as before (column-scaled ``lstsq``); the weighted error of the residue fit is the
    reduced problem's residual.  This replaced two SVD least-squares solves on ``2N``
    rows per iteration (about 3x less time per fit).

Why not a library
    ``scipy.interpolate.AAA`` (scipy >= 1.15, installed) interpolates the data exactly
    at its greedily chosen support points (so it interpolates noise), gives a complex
    type ``(m-1, m-1)`` approximant with no real-coefficient structure, no stability, no
    delay or strict properness and no per-point weighting by the uncertainty radii.
    scikit-rf's ``VectorFitting`` is s-domain only (no z-domain fit for sampled data),
    works on ``skrf.Network`` (S-parameter) objects, has per-sample weighting only in an
    unmerged pull request (scikit-rf #1231) and an open report of inaccurate fits on
    non-uniform (log-spaced) frequency vectors (scikit-rf #846); it is not a dependency of
    ``synth`` and would add one for ~150 lines of numpy.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
   stages for high-speed scanning using low-pass FIR variable fractional delay filter",
   IEEE/ASME Transactions on Mechatronics.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dgeqrf as _geqrf

_ITERATIONS = 20
_POLE_RTOL = 1e-9
_STALL = 1   # iterations without a BIC unit of progress before a fit stops
_IMAG_TOL = 1e-9


def _split(poles):
    """Real poles and one of each conjugate pair (positive imaginary part)."""
    poles = np.asarray(poles, dtype=complex)
    scale = np.maximum(np.abs(poles), 1.0)
    real = np.abs(poles.imag) <= _IMAG_TOL * scale
    re = np.sort(poles[real].real)
    cx = poles[~real & (poles.imag > 0)]
    cx = cx[np.argsort(cx.imag)]
    # an eigen-solver returns pairs; if one member drifted, keep the upper one only
    return re, cx


def _basis(x, re, cx):
    """Real-coefficient partial-fraction basis, shape (len(x), n): ``1/(x - a)`` for each
    real pole, ``u + v`` and ``j (u - v)`` (``u, v = 1/(x - a), 1/(x - conj a)``) for each
    pair."""
    k = re.size
    Phi = np.empty((x.size, k + 2 * cx.size), complex)
    Phi[:, :k] = 1.0 / (x[:, None] - re[None, :])
    u = 1.0 / (x[:, None] - cx[None, :])
    v = 1.0 / (x[:, None] - np.conj(cx)[None, :])
    Phi[:, k::2] = u + v
    Phi[:, k + 1::2] = 1j * (u - v)
    return Phi


def _stabilise(re, cx, discrete):
    if discrete:
        re = np.where(np.abs(re) > 1, 1 / re, re)
        big = np.abs(cx) > 1
        cx = np.where(big, 1 / np.conj(cx), cx)
    else:
        re = -np.abs(re)
        cx = -np.abs(cx.real) + 1j * cx.imag
    return re, cx


def _scaled_lstsq(A, b):
    """``lstsq`` on unit-norm columns (the basis columns differ by orders of magnitude)."""
    cols = np.linalg.norm(A, axis=0)
    cols[cols == 0] = 1.0
    return np.linalg.lstsq(A / cols, b, rcond=None)[0] / cols


def _triangle(Phi, F, w, with_d):
    """``R`` of the QR factorisation of ``A = ri([w Phi, w (with_d), -w F Phi, -w F])``.

    ``A``'s first ``m = n + with_d`` columns are the residue problem's matrix and its last
    column is minus its right-hand side ``ri(w F)``; the whole of ``A`` (with the
    relaxation row) is the pole relocation's.  ``A = Q R`` with ``Q`` orthonormal, so both
    least-squares problems keep their solutions, residuals and singular values on the
    ``(2n + 2)``-row ``R`` (:func:`_residues`, :func:`_relocate`): the ``2N``-row matrix
    is factorised once per basis (no normal equations).
    """
    N, n = Phi.shape
    m = n + int(with_d)
    A = np.empty((2 * N, m + n + 1), order="F")   # Fortran order: LAPACK's, no copy
    wPhi = w[:, None] * Phi
    wFPhi = -F[:, None] * wPhi
    A[:N, :n], A[N:, :n] = wPhi.real, wPhi.imag
    if with_d:
        A[:N, n], A[N:, n] = w, 0.0
    A[:N, m:-1], A[N:, m:-1] = wFPhi.real, wFPhi.imag
    A[:N, -1], A[N:, -1] = -(w * F).real, -(w * F).imag
    qr = _geqrf(A, overwrite_a=1)[0]
    return np.triu(qr[:A.shape[1]])


def _relocate(R, Phi, w, relax, re, cx, discrete):
    """One relaxed pole relocation at the poles ``(re, cx)`` (their basis ``Phi`` and its
    :func:`_triangle` ``R``); the zeros of sigma, stabilised.

    ``relax = (scale, sum w)``: the relaxation ``Re sum_k w_k sigma(x_k) = sum_k w_k`` (a
    non-triviality constraint), its row scaled by ``scale = |w F| / N``.
    """
    n = Phi.shape[1]
    scale, wsum = relax
    A = np.zeros((R.shape[0] + 1, R.shape[1]))
    A[:-1] = R
    A[-1, -(n + 1):-1] = scale * (w @ Phi).real
    A[-1, -1] = scale * wsum
    b = np.zeros(A.shape[0])
    b[-1] = scale * wsum
    sol = _scaled_lstsq(A, b)
    ct, dt = sol[-(n + 1):-1], sol[-1]
    if abs(dt) < 1e-8:
        dt = 1e-8 if dt >= 0 else -1e-8
    # zeros of sigma: eig(Am - bm ct / dt) (Gustavsen's real form)
    Am = np.zeros((n, n))
    bm = np.zeros(n)
    i = 0
    for a in re:
        Am[i, i] = a
        bm[i] = 1.0
        i += 1
    for a in cx:
        Am[i:i + 2, i:i + 2] = [[a.real, a.imag], [-a.imag, a.real]]
        bm[i] = 2.0
        i += 2
    z = np.linalg.eigvals(Am - np.outer(bm, ct) / dt)
    re2, cx2 = _split(z)
    return _stabilise(re2, cx2, discrete)


def _residues(R, n, with_d):
    """Real residues (and ``D``) of the basis of :func:`_triangle`'s ``R`` and the weighted
    squared error ``sum |w (fit - F)|^2`` of the fit they give."""
    m = n + int(with_d)
    top = -R[:m, -1]                    # Q1^T ri(w F)
    sol = _scaled_lstsq(R[:m, :m], top)
    err = float(np.sum((R[:m, :m] @ sol - top) ** 2) + np.sum(R[m:, -1] ** 2))
    c = sol[:n]
    d = float(sol[-1]) if with_d else 0.0
    return c, d, err


def _poles_residues(re, cx, c):
    poles, res = list(re.astype(complex)), list(c[:re.size].astype(complex))
    k = re.size
    for a in cx:
        r = c[k] + 1j * c[k + 1]
        poles += [a, np.conj(a)]
        res += [r, np.conj(r)]
        k += 2
    return np.array(poles), np.array(res)


def pole_residue_polynomials(poles, res, d):
    """``d + sum r/(x - p)`` as real ``(num, den)`` in descending powers of x."""
    den = np.real(np.poly(poles)) if poles.size else np.array([1.0])
    num = d * den.astype(complex)
    for i in range(poles.size):
        others = np.delete(poles, i)
        term = res[i] * (np.poly(others) if others.size else np.array([1.0]))
        num = num + np.concatenate([np.zeros(den.size - term.size), term])
    return np.real(num), den


def _start_poles(omega, n, discrete, scale):
    """Starting poles at quantiles of the measured (positive) frequencies."""
    w = omega[omega > 0] if np.any(omega > 0) else omega + 1e-3
    pairs, reals = n // 2, n % 2
    beta = np.quantile(w, (np.arange(pairs) + 0.5) / max(pairs, 1)) if pairs else np.array([])
    re = np.array([-np.quantile(w, 0.5)]) if reals else np.array([])
    if discrete:
        beta = np.clip(beta, 1e-3, np.pi - 1e-3)
        return np.exp(re), np.exp(-beta / 100 + 1j * beta)
    return re / scale, (-beta / 100 + 1j * beta) / scale


def _vf(x, omega, F, w, n, *, discrete, with_d, scale, start=None):
    """Vector fitting of order n; returns (poles, residues, d, err) of the best iteration.

    ``start``: starting poles (a lower order's fit plus a pair); default quantile poles.
    """
    re, cx = _start_poles(omega, n, discrete, scale) if start is None else _split(start)
    best = None
    prev = None
    Phi = _basis(x, re, cx)   # the basis of the current poles: relocation, then residues
    R = _triangle(Phi, F, w, with_d)
    relax = (np.linalg.norm(w * F) / F.size, np.sum(w))
    progress = np.exp(-1.0 / (2 * F.size))   # an error ratio worth one BIC unit
    stalled = 0
    for _ in range(_ITERATIONS):
        re, cx = _relocate(R, Phi, w, relax, re, cx, discrete)
        if re.size + 2 * cx.size != n:   # lost a pole to the real/complex split
            break
        Phi = _basis(x, re, cx)
        R = _triangle(Phi, F, w, with_d)
        c, d, err = _residues(R, n, with_d)
        poles, res = _poles_residues(re, cx, c)
        stalled = 0 if best is None or err < progress * best[0] else stalled + 1
        if best is None or err < best[0]:
            best = (err, poles, res, d)
        if stalled >= _STALL:
            break
        cur = np.sort_complex(poles)
        if prev is not None and cur.size == prev.size and np.all(   # np.allclose's test
                np.abs(cur - prev) <= _POLE_RTOL * (1.0 + np.abs(prev))):
            break
        prev = cur
    if best is None:
        return None
    return best[1:] + (best[0],)


def _warm_start(prev, x, omega, F, w, discrete, scale):
    """A lower order's poles plus a pair where its weighted error is largest."""
    poles, res, d, _ = prev
    fit = d + np.sum(res[None, :] / (x[:, None] - poles[None, :]), axis=1)
    i = int(np.argmax(np.abs(w * (fit - F))))
    beta = max(float(omega[i]), float(np.min(omega[omega > 0])) if np.any(omega > 0) else 1e-3)
    if discrete:
        beta = min(beta, np.pi - 1e-3)
        a = np.exp(-beta / 100 + 1j * beta)
    else:
        a = (-beta / 100 + 1j * beta) / scale
    return np.concatenate([poles, [a, np.conj(a)]])


def vector_fit_best(x, omega, F, w, n, prev, *, discrete, with_d, scale):
    """The better of a cold (quantile) start and a warm start from order n - 2."""
    tries = [_vf(x, omega, F, w, n, discrete=discrete, with_d=with_d, scale=scale)]
    if prev is not None:
        start = _warm_start(prev, x, omega, F, w, discrete, scale)
        tries.append(_vf(x, omega, F, w, n, discrete=discrete, with_d=with_d, scale=scale,
                         start=start))
    tries = [t for t in tries if t is not None]
    if not tries:
        raise RuntimeError(f"vector fitting of order {n} lost its poles")  # pragma: no cover
    return min(tries, key=lambda t: t[3])
