"""Evaluation on the *true* stand-in plant (not only its estimate).

* :func:`product_metrics` -- ``T = G F e^{j w q}`` against ``I`` on a grid: the
  worst diagonal error in dB over the band, and the reduction of each
  off-diagonal element at the first resonance relative to the open-loop
  cross-coupling ``|G_ij| / |(G F)_ij|`` (seed 004 Sec. V-B: 50-100 dB, 70 dB for
  ``G_zy``).  The plant is in units of the nominal range, so both are on one scale.
* :func:`tracking` -- a triangle on each input independently, open loop
  (``u = r``) against feedforward (``u = F r``, output compared with ``r`` delayed
  by ``q``): ``e_max`` and ``e_rms`` in % of the range (Table I), and the
  cross-coupling into the other axes (Fig. 6).
* :func:`measured_metrics` -- the product metrics on a measurement's own points, at the
  nominal data and at the worst plant of each uncertainty disc.
"""

from __future__ import annotations

import numpy as np
from scipy import signal as sps

from ...harness.metrics import tracking_errors
from ...lti import fir_response
from ...plant import require_model

__all__ = ["first_resonance", "measured_metrics", "product_metrics", "product_response", "table1",
           "tracking"]


def product_response(plant, taps, q: int, n_grid: int):
    """``omega``, ``G``, ``T = G F e^{j omega q}`` on ``n_grid`` points of ``[0, pi]``."""
    omega = np.linspace(0.0, np.pi, n_grid)
    G = plant.frequency_response(omega)
    T = (G @ fir_response(taps, omega)) * np.exp(1j * omega * q)[:, None, None]
    return omega, G, T


def _smax(M) -> np.ndarray:
    """Largest singular value of each matrix of a stack, via ``eigvalsh(M^H M)``."""
    gram = np.conj(np.swapaxes(M, -1, -2)) @ M
    return np.sqrt(np.maximum(np.linalg.eigvalsh(gram)[..., -1], 0.0))


def first_resonance(omega, G) -> int:
    """Index of the first resonance: the lowest local maximum of ``s_max(G)`` that
    stands 6 dB above its DC value (the lowest lightly damped mode)."""
    s = _smax(G)
    peaks = np.flatnonzero((s[1:-1] > s[:-2]) & (s[1:-1] >= s[2:]) & (s[1:-1] > 2 * s[0])) + 1
    return int(peaks[0]) if peaks.size else int(np.argmax(s))


def product_metrics(plant, taps, q: int, band_hz, n_grid: int) -> dict:
    """Diagonal error, off-diagonal reduction and product error of ``taps`` on ``plant``.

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
    smax = _smax(E[inb])
    return {
        "diag_error_db": float(d[worst].max()),
        "diag_error_frequency_hz": float(f[worst]),
        "cross_coupling_reduction_db": min(pairs.values()),
        "reduction_db_pairs": pairs,
        "first_resonance_hz": float(f[k1]),
        "product_error_rms_band": float(np.sqrt(np.mean(np.sum(np.abs(E[inb]) ** 2,
                                                               axis=(1, 2))))),
        "product_error_max_band": float(smax.max()),
        "product_error_max_frequency_hz": float(f[kb[np.argmax(smax)]]),
        "grid_points": int(n_grid),
    }


def _fir_filter(taps, r):
    """``u_i = sum_j a_ij * r_j`` (causal FIR matrix on signals of shape (n, m))."""
    n_out, n_in, _ = taps.shape
    u = np.zeros((r.shape[0], n_out))
    for j in range(n_in):
        if np.any(r[:, j]):
            for i in range(n_out):
                u[:, i] += sps.lfilter(taps[i, j], [1.0], r[:, j])
    return u


def tracking(plant, taps, q: int, *, triangle_hz: float, amplitude: float, periods: int,
             hysteresis=None):
    """Table I / Fig. 6 of seed 004: a triangle on each input, open loop vs feedforward.

    The last full period of ``periods`` is the steady state.  With ``hysteresis`` (a
    :class:`~synth.harness.hysteresis.ColemanHodgdon`), every input channel passes
    through its own copy of the operator before the linear plant -- the piezo
    nonlinearity the seed's Table I includes and a linear FIR inverse cannot undo.
    Errors are in % of the reference's range (``2 amplitude``): ``e = r - y`` open loop
    (``u = r``), and ``e = r(n - q) - y`` with feedforward (``u = F r``; ``G F ~ I z^-q``).

    Returns
    -------
    dict
        Per input axis name: ``{ol_e_max_pct, ol_e_rms_pct, ff_e_max_pct, ff_e_rms_pct,
        ol_coupling_pct, ff_coupling_pct}`` where the coupling entries are
        ``{other output: max |y| in % of range}``.
    signals : dict
        Time series of the last period for plotting: ``t_s``, and per axis ``r``
        (= ``r_ol``, the reference), ``y_ol`` and ``y_ff`` (advanced by ``q`` so it lines
        up with ``r``: ``r - y_ff`` is the feedforward error).
    """
    model = require_model(plant, needed_for="the time simulation of the triangle tracking "
                                            "(seed 004 Table I)")
    fs = plant.fs_hz
    per = int(round(fs / triangle_hz))
    n = per * periods
    t = np.arange(n) / fs
    tri = amplitude * sps.sawtooth(2 * np.pi * triangle_hz * t + np.pi / 2, width=0.5)
    ss = slice(n - per, n)
    out, sig = {}, {"t_s": t[ss] - t[ss][0]}
    n_out, m = model.shape

    def run(u):
        if hysteresis is not None:
            u = np.column_stack([hysteresis.apply(u[:, i]) for i in range(m)])
        return model.simulate(u)

    def pct(e, r):
        """The last period's errors in % of the reference's range ``2 amplitude``."""
        return tracking_errors(e, r, period_samples=per, n_periods=1, range_=2 * amplitude)

    for j in range(m):
        r = np.zeros((n, m))
        r[:, j] = tri
        y_ol = run(r)
        y_ff = run(_fir_filter(taps, r))
        r_del = np.zeros(n)
        r_del[q:] = tri[: n - q]
        ol, ff = pct(tri - y_ol[:, j], tri), pct(r_del - y_ff[:, j], r_del)
        others = [i for i in range(n_out) if i != j]
        out[plant.inputs[j]] = {
            "output": plant.outputs[j],
            "ol_e_max_pct": ol.e_max_pct,
            "ol_e_rms_pct": ol.e_rms_pct,
            "ff_e_max_pct": ff.e_max_pct,
            "ff_e_rms_pct": ff.e_rms_pct,
            # the coupling into output i: its error against a zero reference
            "ol_coupling_pct": {plant.outputs[i]: pct(y_ol[:, i], tri).e_max_pct
                                for i in others},
            "ff_coupling_pct": {plant.outputs[i]: pct(y_ff[:, i], tri).e_max_pct
                                for i in others},
        }
        # the steady state is periodic, so advancing by q is a roll within the period
        sig[plant.inputs[j]] = {"r": tri[ss], "r_ol": tri[ss], "y_ol": y_ol[ss],
                                "y_ff": np.roll(y_ff[ss], -q, axis=0)}
    return out, sig


def table1(tracking_result: dict) -> str:
    """Format :func:`tracking` output in the layout of seed 004 Table I (OL vs FF rows).

    Examples
    --------
    >>> row = {"ol_e_max_pct": 7.8, "ol_e_rms_pct": 4.5, "ff_e_max_pct": 2.8, "ff_e_rms_pct": 1.8}
    >>> print(table1({"u_z": {"output": "d_z", **row}}))  # doctest: +NORMALIZE_WHITESPACE
                d_z
          e_max(%)  e_rms(%)
    OL        7.80      4.50
    FF        2.80      1.80
    """
    axes = list(tracking_result.values())
    head1 = "    " + "".join(f"{a['output']:^20}" for a in axes).rstrip()
    head2 = "    " + "".join(f"{'e_max(%)':>10}{'e_rms(%)':>10}" for _ in axes)
    rows = [head1, head2]
    for tag in ("ol", "ff"):
        rows.append(f"{tag.upper():<4}" + "".join(
            f"{a[tag + '_e_max_pct']:>10.2f}{a[tag + '_e_rms_pct']:>10.2f}" for a in axes))
    return "\n".join(rows)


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
    from ...measured.uncertainty import worst_affine

    f = measurement.frequency_hz
    omega = measurement.omega
    G = measurement.H if measurement.H.ndim == 3 else measurement.H[:, None, None]
    r = (np.zeros(f.size) if measurement.radius is None
         else np.asarray(measurement.radius, dtype=float))
    F = fir_response(np.asarray(taps, dtype=float), omega)
    T = (G @ F) * np.exp(1j * omega * q)[:, None, None]
    n = G.shape[1]
    colnorm = np.linalg.norm(F, axis=1)               # ||F e_j|| per point: (k, j)
    rho = r[:, None, None] * np.broadcast_to(colnorm[:, None, :], G.shape)  # of T_ij
    inb = (f >= band_hz[0]) & (f <= band_hz[1])
    kb = np.flatnonzero(inb)
    Td = np.abs(np.diagonal(T, axis1=1, axis2=2))
    rd = np.diagonal(rho, axis1=1, axis2=2)
    hi = worst_affine(0.0, 1.0, np.diagonal(T, axis1=1, axis2=2), rd)  # |T_ii| + rho
    lo = Td - rd
    with np.errstate(divide="ignore"):
        d_nom = np.abs(20 * np.log10(Td))
        d_worst = np.where(lo > 0, np.maximum(20 * np.log10(hi),
                                              -20 * np.log10(np.where(lo > 0, lo, 1.0))),
                           np.inf)
    E = T - np.eye(n)[None]
    s_nom = _smax(E)
    s_worst = s_nom + r * _smax(F)
    k1 = first_resonance(omega, G)
    GF = G[k1] @ F[k1]
    pairs, pairs_worst = {}, {}
    for i in range(n):
        for j in range(n):
            if i != j:
                name = f"{outputs[i]}<-{inputs[j]}"
                pairs[name] = float(20 * np.log10(abs(G[k1, i, j]) / abs(GF[i, j])))
                num = abs(G[k1, i, j]) - r[k1]
                den = worst_affine(0.0, 1.0, GF[i, j], rho[k1, i, j])
                pairs_worst[name] = (float(20 * np.log10(num / den)) if num > 0
                                     else -np.inf)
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
