"""The product ``T = G F e^{j w q}`` against ``I``: on a plant, or on measured points.

* :func:`product_metrics` -- on a plant (the *true* stand-in, not only its estimate), on a
  grid: the worst diagonal error in dB over the band, and the reduction of each
  off-diagonal element at the first resonance relative to the open-loop
  cross-coupling ``|G_ij| / |(G F)_ij|`` (Omidbeike et al. [1]_ Sec. V-B: 50-100 dB,
  70 dB for ``G_zy``).  The plant is in units of the nominal range, so both are on one
  scale.  :func:`verification_metrics` is it on the verification grid of a problem.
* :func:`measured_metrics` -- the product metrics on a measurement's own points, at the
  nominal data and at the worst plant of each uncertainty disc.

References
----------
.. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
"""

from __future__ import annotations

import numpy as np

from ...certify.grid import refine_count
from ...lti import fir_response

__all__ = ["first_resonance", "measured_metrics", "product_metrics", "product_response",
           "smax", "verification_metrics"]


def product_response(plant, taps, q: int, n_grid: int):
    """``omega``, ``G``, ``T = G F e^{j omega q}`` on ``n_grid`` points of ``[0, pi]``.

    Parameters
    ----------
    plant : ModalPlant
    taps : array_like, shape (n, n, p)
        Causal taps.
    q : int
        Delay.
    n_grid : int
        Grid points.
    """
    omega = np.linspace(0.0, np.pi, n_grid)
    G = plant.frequency_response(omega)
    T = (G @ fir_response(taps, omega)) * np.exp(1j * omega * q)[:, None, None]
    return omega, G, T


def smax(M) -> np.ndarray:
    """Largest singular value of each matrix of a stack, via ``eigvalsh(M^H M)``.

    Parameters
    ----------
    M : ndarray, shape (..., l, m)
    """
    gram = np.conj(np.swapaxes(M, -1, -2)) @ M
    return np.sqrt(np.maximum(np.linalg.eigvalsh(gram)[..., -1], 0.0))


def first_resonance(omega, G) -> int:
    """Index of the first resonance: the lowest local maximum of ``s_max(G)`` that
    stands 6 dB above its DC value (the lowest lightly damped mode).

    Parameters
    ----------
    omega : ndarray
        Grid (rad/sample), from DC.
    G : ndarray, shape (len(omega), l, m)
    """
    s = smax(G)
    peaks = np.flatnonzero((s[1:-1] > s[:-2]) & (s[1:-1] >= s[2:]) & (s[1:-1] > 2 * s[0])) + 1
    return int(peaks[0]) if peaks.size else int(np.argmax(s))


def product_metrics(plant, taps, q: int, band_hz, n_grid: int) -> dict:
    """Diagonal error, off-diagonal reduction and product error of ``taps`` on ``plant``.

    Parameters
    ----------
    plant : ModalPlant
    taps : array_like, shape (n, n, p)
        Causal taps.
    q : int
        Delay.
    band_hz : tuple of float
        ``(lo, hi)`` in Hz.
    n_grid : int
        Grid points on ``[0, pi]``.

    Returns
    -------
    dict
        ``diag_error_db`` (worst ``|20 log10 |T_ii||`` over the band),
        ``diag_error_frequency_hz``, ``cross_coupling_reduction_db`` (the smallest over
        the off-diagonal pairs, at the first resonance), ``reduction_db_pairs``
        (``"out<-in"`` -> dB), ``first_resonance_hz``, ``product_error_rms_band``
        (RMS over the band of ``||T - I||_F``), ``product_error_max_band``
        (largest ``s_max(T - I)`` over the band), ``product_error_max_frequency_hz``
        and ``grid_points``.
    """
    omega, G, T = product_response(plant, taps, q, n_grid)
    f = omega * plant.fs_hz / (2 * np.pi)
    inb = (f >= band_hz[0]) & (f <= band_hz[1])
    n = G.shape[1]
    with np.errstate(divide="ignore"):
        d = np.abs(20 * np.log10(np.abs(np.diagonal(T, axis1=1, axis2=2))))
    kb = np.flatnonzero(inb)
    worst = kb[np.argmax(d[inb].max(axis=1))]
    k1 = first_resonance(omega, G)
    GF = T * np.exp(-1j * omega[k1] * q)
    pairs = {}
    for i in range(n):
        for j in range(n):
            if i != j:
                name = f"{plant.outputs[i]}<-{plant.inputs[j]}"
                pairs[name] = float(20 * np.log10(abs(G[k1, i, j]) / abs(GF[k1, i, j])))
    E = T - np.eye(n)[None]
    s_band = smax(E[inb])
    return {
        "diag_error_db": float(d[worst].max()),
        "diag_error_frequency_hz": float(f[worst]),
        "cross_coupling_reduction_db": min(pairs.values()),
        "reduction_db_pairs": pairs,
        "first_resonance_hz": float(f[k1]),
        "product_error_rms_band": float(np.sqrt(np.mean(np.sum(np.abs(E[inb]) ** 2,
                                                               axis=(1, 2))))),
        "product_error_max_band": float(s_band.max()),
        "product_error_max_frequency_hz": float(f[kb[np.argmax(s_band)]]),
        "grid_points": int(n_grid),
    }


def measured_metrics(measurement, taps, q: int, band_hz, outputs, inputs) -> dict:
    """The product ``T = G F e^{j w q}`` on a measurement's own points, nominal and worst.

    Only the measured frequencies are used (nothing between them, nothing outside the
    measured band).  With radii (``measurement.radius``, a bound on the spectral norm of
    the error of ``G_hat`` at each point) every quantity is also given at the worst
    plant of the discs ``G = G_hat + r Delta``, ``||Delta|| <= 1``:

    * ``T_ij`` is affine in ``G``: ``T_ij = e_i^T G F e_j e^{j w q}``, so it ranges over
      the disc of centre ``T_hat_ij`` and radius ``r ||F e_j||`` exactly
      (:func:`synth.measured.uncertainty.worst_affine`); the diagonal error is the worse
      of ``20 log10(|T_ii| + rho)`` and ``-20 log10(|T_ii| - rho)`` (``inf`` when the disc
      reaches 0);
    * the reduction ``|G_ij| / |(G F)_ij|`` at the first resonance: the numerator's least
      ``|G_hat_ij| - r`` over the denominator's largest ``|(G_hat F)_ij| + r ||F e_j||``
      (a bound: the two extremes need not come from one ``Delta``);
    * ``s_max(I - T) <= s_max(I - T_hat) + r s_max(F)`` (triangle inequality; a bound).

    Parameters
    ----------
    measurement : synth.measured.MeasuredResponse
    taps : array_like, shape (n, n, p)
        Causal taps.
    q : int
        Delay.
    band_hz : tuple of float
        ``(lo, hi)`` in Hz.
    outputs, inputs : sequence of str
        Channel names (the keys of the pairs).

    Returns
    -------
    dict
        ``diag_error_db`` (nominal) and ``diag_error_db_worst``, each with its frequency;
        ``cross_coupling_reduction_db`` / ``_worst``, ``reduction_db_pairs`` /
        ``_worst``, ``first_resonance_hz`` (the first resonance of the data,
        :func:`first_resonance`); ``product_error_max_band`` / ``_worst`` with their
        frequencies; arrays ``frequency_hz``, ``product_error_worst``,
        ``diag_error_db_worst_per_point``, ``reduction_db_worst_per_pair`` for the
        checks (under ``"_arrays"``); ``points_in_band``, ``band_hz`` (measured),
        ``largest_gap_hz``, ``discs`` (radii given).
    """
    f, omega, G, r, F, T, rho = _product_on_points(measurement, taps, q)
    n = G.shape[1]
    inb = (f >= band_hz[0]) & (f <= band_hz[1])
    kb = np.flatnonzero(inb)
    d_nom, d_worst = _diagonal_db(T, rho)
    E = T - np.eye(n)[None]
    s_nom = smax(E)
    s_worst = s_nom + r * smax(F)
    k1 = first_resonance(omega, G)
    pairs, pairs_worst = _reduction_pairs(G[k1], F[k1], r[k1], rho[k1], outputs, inputs)
    kd = kb[np.argmax(d_nom[kb].max(axis=1))]
    kdw = kb[np.argmax(d_worst[kb].max(axis=1))]
    ks = kb[np.argmax(s_nom[kb])]
    ksw = kb[np.argmax(s_worst[kb])]
    return {
        "diag_error_db": float(d_nom[kd].max()),
        "diag_error_frequency_hz": float(f[kd]),
        "diag_error_db_worst": float(d_worst[kdw].max()),
        "diag_error_worst_frequency_hz": float(f[kdw]),
        "cross_coupling_reduction_db": min(pairs.values()),
        "cross_coupling_reduction_db_worst": min(pairs_worst.values()),
        "reduction_db_pairs": pairs,
        "reduction_db_pairs_worst": pairs_worst,
        "first_resonance_hz": float(f[k1]),
        "product_error_max_band": float(s_nom[ks]),
        "product_error_max_frequency_hz": float(f[ks]),
        "product_error_max_band_worst": float(s_worst[ksw]),
        "product_error_worst_frequency_hz": float(f[ksw]),
        "points_in_band": int(kb.size),
        "band_hz": list(measurement.band_hz),
        "largest_gap_hz": measurement.largest_gap_hz,
        "discs": measurement.radius is not None,
        "_arrays": {"frequency_hz": f[kb], "product_error_worst": s_worst[kb],
                    "diag_error_db_worst": d_worst[kb]},
    }


def _product_on_points(measurement, taps, q: int):
    """``(f, omega, G, r, F, T, rho)`` on the measured points: ``rho`` the radius of ``T_ij``."""
    f = measurement.frequency_hz
    omega = measurement.omega
    G = measurement.H if measurement.H.ndim == 3 else measurement.H[:, None, None]
    r = (np.zeros(f.size) if measurement.radius is None
         else np.asarray(measurement.radius, dtype=float))
    F = fir_response(np.asarray(taps, dtype=float), omega)
    T = (G @ F) * np.exp(1j * omega * q)[:, None, None]
    colnorm = np.linalg.norm(F, axis=1)               # ||F e_j|| per point: (k, j)
    rho = r[:, None, None] * np.broadcast_to(colnorm[:, None, :], G.shape)  # of T_ij
    return f, omega, G, r, F, T, rho


def _diagonal_db(T, rho):
    """``|20 log10 |T_ii||`` per point: nominal, and worst over the discs of radius
    ``rho_ii`` (the worse of ``20 log10(|T_ii| + rho)`` and ``-20 log10(|T_ii| - rho)``;
    ``inf`` where the disc reaches 0)."""
    from ...measured.uncertainty import worst_affine

    Td = np.abs(np.diagonal(T, axis1=1, axis2=2))
    rd = np.diagonal(rho, axis1=1, axis2=2)
    hi = worst_affine(0.0, 1.0, np.diagonal(T, axis1=1, axis2=2), rd)  # |T_ii| + rho
    lo = Td - rd
    with np.errstate(divide="ignore"):
        d_nom = np.abs(20 * np.log10(Td))
        d_worst = np.where(lo > 0, np.maximum(20 * np.log10(hi),
                                              -20 * np.log10(np.where(lo > 0, lo, 1.0))),
                           np.inf)
    return d_nom, d_worst


def _reduction_pairs(G1, F1, r1, rho1, outputs, inputs) -> tuple[dict, dict]:
    """``20 log10 |G_ij| / |(G F)_ij|`` per off-diagonal pair at one point (the first
    resonance), nominal and its bound over the discs (``-inf`` where ``|G_hat_ij| <= r``)."""
    from ...measured.uncertainty import worst_affine

    n = G1.shape[0]
    GF = G1 @ F1
    pairs, pairs_worst = {}, {}
    for i in range(n):
        for j in range(n):
            if i != j:
                name = f"{outputs[i]}<-{inputs[j]}"
                pairs[name] = float(20 * np.log10(abs(G1[i, j]) / abs(GF[i, j])))
                num = abs(G1[i, j]) - r1
                den = worst_affine(0.0, 1.0, GF[i, j], rho1[i, j])
                pairs_worst[name] = (float(20 * np.log10(num / den)) if num > 0
                                     else -np.inf)
    return pairs, pairs_worst


def verification_metrics(spec, taps, q: int) -> dict:
    """:func:`product_metrics` of ``spec.plant`` on the verification grid (8x the fit grid).

    Parameters
    ----------
    spec : FIRSpec
        The problem (its stand-in, ``evaluation.band_hz`` and fit grid).
    taps : array_like, shape (n, n, p)
        Causal taps.
    q : int
        Delay.

    Returns
    -------
    dict
        As :func:`product_metrics`.
    """
    return product_metrics(spec.plant, np.asarray(taps, dtype=float), int(q),
                           spec.evaluation.band_hz,
                           refine_count(spec.identification.frequency_samples))
