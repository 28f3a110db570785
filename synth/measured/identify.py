"""Identification from records (Omidbeike et al. [1]_ Sec. IV): ETFE, coherence, inverse.

The one identification module of synth: task ``fir_inverse`` forms its estimate here
(:mod:`synth.tasks.fir_inverse.experiment` simulates the experiments on the stand-in, or
reads ``identification.data``), and a ``kind = "records"`` plant table
(:mod:`synth.measured.readers`) turns measured records into a
:class:`~synth.measured.response.MeasuredResponse` with it.  Everything here reads
experiment records only; no function here sees a plant.

* :func:`check_records` -- shapes and finiteness of the records of one experiment per
  input (``u`` of shape ``(m, n, m)``, ``y`` of shape ``(m, n, l)``).
* :func:`etfe` -- the empirical transfer-function estimate (eq. 4-6) with
  Welch sectioning and averaging (Omidbeike et al. [1]_ ref. [19]), as the H1 estimator
  ``G_ij = S_{u_j y_i} / S_{u_j u_j}`` (``scipy.signal.csd`` / ``welch``), and on request
  the magnitude-squared coherence ``|S_{u_j y_i}|^2 / (S_{u_j u_j} S_{y_i y_i})`` of
  experiment ``j`` (as :func:`scipy.signal.coherence`, without detrending).
* :func:`inverse` -- the per-frequency inverse (eq. 7) with the condition
  number of ``G(k)``; above ``cond_max`` a Tikhonov-regularised inverse.

References
----------
.. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import ProblemError

__all__ = ["Estimate", "IllConditionedWarning", "check_records", "constant_input", "etfe",
           "inverse"]


class IllConditionedWarning(UserWarning):
    """``G(k)`` is ill-conditioned at some frequencies; a regularised inverse is used there."""


@dataclass(frozen=True)
class Estimate:
    """An ETFE of a square plant on a uniform one-sided grid.

    Attributes
    ----------
    frequency_hz : ndarray, shape (M,)
        ``k fs / (2 (M - 1))``, ``k = 0..M-1``.
    omega : ndarray, shape (M,)
        The same grid in rad/sample, ``pi k / (M - 1)``.
    G : ndarray, shape (M, l, m)
        The estimate ``G_hat(k)`` (outputs x inputs).
    fs_hz : float
    segments : int
        Welch segments averaged per estimate.
    coherence : ndarray, shape (M, l, m), optional
        Magnitude-squared coherence ``gamma^2_ij`` between input ``j`` and output ``i`` in
        experiment ``j`` (``None`` unless :func:`etfe` was asked for it).
    """

    frequency_hz: np.ndarray
    omega: np.ndarray
    G: np.ndarray
    fs_hz: float
    segments: int
    coherence: np.ndarray | None = None


def check_records(u, y):
    """Validate experiment records (shapes, square plant, finiteness); return float arrays.

    Parameters
    ----------
    u : array_like, shape (m, n, m)
        Inputs of the ``m`` experiments, ``n`` samples each.
    y : array_like, shape (m, n, l)
        Outputs of the experiments.

    Raises
    ------
    ProblemError
        Naming what was expected and what came.
    """
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    if u.ndim != 3 or y.ndim != 3 or u.shape[:2] != y.shape[:2]:
        raise ProblemError(f"measured data: expected u of shape (m, n, m) and y of shape "
                           f"(m, n, n_out) with the same m and n, got {u.shape} and {y.shape}")
    m_exp, n, m = u.shape
    n_out = y.shape[2]
    if m_exp != m:
        raise ProblemError(f"measured data: expected one experiment per input ({m}), "
                           f"got {m_exp}")
    if n_out != m:
        raise ProblemError(f"measured data: expected a square plant (outputs == inputs), "
                           f"got {n_out} outputs and {m} inputs")
    for name, arr in (("u", u), ("y", y)):
        bad = ~np.isfinite(arr)
        if bad.any():
            e, k, c = np.argwhere(bad)[0]
            raise ProblemError(f"measured data: {name} has {int(bad.sum())} non-finite "
                               f"values (first: experiment {e}, sample {k}, channel {c}); "
                               "expected finite numbers")
    return u, y


def constant_input(u) -> tuple[int, float] | None:
    """The first experiment ``j`` whose exciting input ``u[j, :, j]`` is constant, and the
    value: ``(j, value)``, or ``None`` when every input varies (or has one sample).

    Constant to ``1e-12`` of its magnitude: such an input excites no frequency but 0 (its
    Welch cross-spectra are rounding noise), so no estimate can be formed from it.

    Parameters
    ----------
    u : array_like, shape (m, n, m)
        The inputs of the experiments (:func:`check_records`).

    Examples
    --------
    >>> constant_input(np.ones((1, 8, 1))), constant_input(np.arange(8.0)[None, :, None])
    ((0, 1.0), None)
    """
    u = np.asarray(u, dtype=float)
    for j in range(u.shape[0]):
        col = u[j, :, j]
        if col.size > 1 and np.ptp(col) <= 1e-12 * np.max(np.abs(col)):
            return j, float(col[0])
    return None


def etfe(u, y, *, fs_hz: float, frequency_samples: int = 4001, window: str = "hann",
         overlap: float = 0.5, coherence: bool = False) -> Estimate:
    """Empirical transfer-function estimate with Welch averaging (Omidbeike et al. [1]_ eq. 4-6).

    Parameters
    ----------
    u : array_like, shape (m, n, m)
        Inputs of the ``m`` experiments (experiment ``j`` excites input ``j``).
    y : array_like, shape (m, n, l)
        Outputs of the experiments.
    fs_hz : float
    frequency_samples : int
        ``M``: the one-sided grid has ``M`` points from 0 to ``fs/2`` (segments
        of ``2 (M - 1)`` samples; Omidbeike et al. [1]_ Sec. III uses 4001).
    window : str
        Welch segment window.
    overlap : float
        Segment overlap in ``[0, 1)``.
    coherence : bool
        Also estimate the magnitude-squared coherence (``Estimate.coherence``): one more
        Welch auto-spectrum of the outputs per experiment.  ``G`` is the same either way.

    Notes
    -----
    Segments are not detrended (scipy's default removes each segment's mean, which
    would erase the DC bin the fit needs).  The coherence is therefore
    :func:`scipy.signal.coherence` with ``detrend=False``; where an output has no power
    at all it is reported as 0.

    Returns
    -------
    Estimate

    Raises
    ------
    ProblemError
        Non-finite data, inconsistent shapes, a constant input (:func:`constant_input`), or
        records shorter than one segment.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal((1, 4000, 1))
    >>> est = etfe(u, 0.5 * u, fs_hz=1000.0, frequency_samples=101)
    >>> est.G.shape, bool(np.allclose(est.G, 0.5))
    ((101, 1, 1), True)

    With output noise the coherence drops below one:

    >>> y = 0.5 * u + 0.5 * rng.standard_normal(u.shape)
    >>> c = etfe(u, y, fs_hz=1000.0, frequency_samples=101, coherence=True).coherence
    >>> c.shape, bool(0.3 < c.mean() < 0.7)
    ((101, 1, 1), True)

    References
    ----------
    .. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
       feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
    """
    u, y = check_records(u, y)
    _, n, m = u.shape
    n_out = y.shape[2]
    const = constant_input(u)
    if const is not None:
        raise ProblemError(f"measured data: input {const[0]} is constant in experiment "
                           f"{const[0]} (value {const[1]:g}): it excites no frequency")
    nperseg = 2 * (frequency_samples - 1)
    if n < nperseg:
        raise ProblemError(f"measured data: records of {n} samples are shorter than one "
                           f"Welch segment of 2*(frequency_samples-1) = {nperseg} samples")
    noverlap = int(round(overlap * nperseg))
    G = np.zeros((frequency_samples, n_out, m), dtype=complex)
    coh = np.zeros((frequency_samples, n_out, m)) if coherence else None
    for j in range(m):
        f = _experiment(u, y, j, G, coh, fs_hz=fs_hz, window=window, nperseg=nperseg,
                        noverlap=noverlap)
    segments = 1 + (n - nperseg) // (nperseg - noverlap)
    omega = np.pi * np.arange(frequency_samples) / (frequency_samples - 1)
    return Estimate(frequency_hz=f, omega=omega, G=G, fs_hz=float(fs_hz), segments=segments,
                    coherence=None if coh is None else np.clip(coh, 0.0, 1.0))


def _experiment(u, y, j, G, coh, *, fs_hz, window, nperseg, noverlap):
    """Fill column ``j`` of ``G`` (and of ``coh``) from experiment ``j``; return its grid."""
    from scipy import signal  # lazy: scipy.signal costs ~0.8 s to import

    # one cross-spectral call per experiment: [u_j, y_0, ..., y_{l-1}] against u_j
    sig = np.column_stack([u[j, :, j], y[j]])
    f, p = signal.csd(u[j, :, j][:, None], sig, fs=fs_hz, window=window, nperseg=nperseg,
                      noverlap=noverlap, detrend=False, axis=0)
    puu = p[:, 0].real
    if np.any(puu <= 0):
        raise ProblemError(f"measured data: input {j} has no power at "
                           f"{f[puu <= 0][0]:g} Hz in experiment {j}")
    G[:, :, j] = p[:, 1:] / puu[:, None]
    if coh is not None:
        _, pyy = signal.welch(y[j], fs=fs_hz, window=window, nperseg=nperseg,
                              noverlap=noverlap, detrend=False, axis=0)
        num = np.abs(p[:, 1:]) ** 2
        den = puu[:, None] * pyy
        coh[:, :, j] = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    return f


def inverse(G, *, cond_max: float, frequency_hz=None):
    """Per-frequency inverse ``H(k) = G(k)^-1`` (Omidbeike et al. [1]_ eq. 7) and condition numbers.

    Where ``cond(G(k)) > cond_max`` the Tikhonov-regularised inverse
    ``H = V diag(s / (s^2 + lam^2)) U^H`` with ``lam = s_max / cond_max`` is used
    (``G = U diag(s) V^H``): it keeps the gain of ``H`` below ``cond_max / (2 s_max)``
    in the weak directions instead of ``1 / s_min``, and an
    :class:`IllConditionedWarning` names how many frequencies, the worst condition
    number and where.

    Parameters
    ----------
    G : ndarray, shape (M, n, n)
    cond_max : float
    frequency_hz : ndarray, optional
        For the warning message.

    Returns
    -------
    H : ndarray, shape (M, n, n)
    cond : ndarray, shape (M,)
        ``s_max / s_min`` (``inf`` where ``G(k)`` is singular).
    regularised : ndarray of bool, shape (M,)

    Raises
    ------
    ProblemError
        A non-square ``G``, non-finite values, or ``G(k) = 0`` at some frequency.

    Examples
    --------
    >>> G = np.array([[[2.0, 0.0], [0.0, 1.0]]])
    >>> H, cond, reg = inverse(G, cond_max=1e3)
    >>> H[0].real.tolist(), cond.tolist(), reg.tolist()
    ([[0.5, 0.0], [0.0, 1.0]], [2.0], [False])

    References
    ----------
    .. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
       feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
    """
    G = np.asarray(G, dtype=complex)
    if G.ndim != 3 or G.shape[1] != G.shape[2]:
        raise ProblemError(f"inverse: expected a square plant response of shape (M, n, n), "
                           f"got {G.shape}")
    if not np.all(np.isfinite(G)):
        raise ProblemError("inverse: the plant estimate has non-finite values")
    U, s, Vh = np.linalg.svd(G)
    smax, smin = s[:, 0], s[:, -1]
    if np.any(smax == 0):
        k = int(np.flatnonzero(smax == 0)[0])
        raise ProblemError(f"inverse: the plant estimate is zero at frequency sample {k}")
    with np.errstate(divide="ignore"):
        cond = np.where(smin > 0, smax / np.where(smin > 0, smin, 1.0), np.inf)
    reg = cond > cond_max
    lam = smax / cond_max
    gain = np.where(reg[:, None], s / (s**2 + (lam**2)[:, None]),
                    1.0 / np.where(s > 0, s, 1.0))
    H = np.einsum("kji,kj,kpj->kip", Vh.conj(), gain, U.conj())
    if reg.any():
        k = int(np.argmax(cond))
        where = f" (at {frequency_hz[k]:g} Hz)" if frequency_hz is not None else ""
        warnings.warn(
            f"G(k) is ill-conditioned at {int(reg.sum())} of {reg.size} frequencies: "
            f"condition number up to {cond[k]:.3g}{where} > cond_max = {cond_max:g}; "
            "the Tikhonov-regularised inverse (lam = s_max/cond_max) is used there",
            IllConditionedWarning, stacklevel=2)
    return H, cond, reg
