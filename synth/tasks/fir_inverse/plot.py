"""Figures of task ``fir_inverse``: Omidbeike et al. [1]_ Fig. 4 (responses) and Fig. 6
(tracking).

References
----------
.. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
"""

from __future__ import annotations

import numpy as np

from ...lti import fir_response
from ...plotting import certificate_panel, mark_harmonics, mark_not_evaluated, task_figure
from .metrics import product_response

__all__ = ["plot"]


def _db(x):
    return 20 * np.log10(np.maximum(np.abs(x), 1e-12))


def plot(design, *, harmonics: int = 10, certificate: bool = True):
    """Fig. 4 (3x3 magnitudes: ETFE, FIR inverse unwindowed / windowed, product on the
    true plant) and Fig. 6 (feedforward vs open-loop error of each axis) of Omidbeike et al.

    Parameters
    ----------
    design : Design
        A ``fir_inverse`` design.
    harmonics : int
        Number of harmonics of the triangle (scan) frequency marked on the diagonal
        response panels.
    certificate : bool, default True
        Add a full-width last row with every certificate check against its bound
        (:func:`synth.plotting.certificate_panel`).

    Returns
    -------
    matplotlib.figure.Figure
        ``n x n`` response panels, then ``n`` tracking panels ("not evaluated
        (evaluate=False)" without the simulation), then the certificate panel.

    Notes
    -----
    A triangle of frequency ``f`` has its energy at the odd harmonics ``(2k - 1) f`` (the
    marks are at every ``k f``); the product ``G F`` must be flat (0 dB, delay ``q``) over
    the harmonics that carry the reference.
    """
    a = design.artifacts
    spec, est = a["spec"], a["estimate"]
    v = design.values
    taps, q = np.asarray(v["taps"], dtype=float), v["delay"]
    n = taps.shape[0]
    fig, axes, cert_ax = task_figure(n + 1, n, certificate=certificate, figsize=(12, 12),
                                     cert_height=0.5, constrained_layout=True)
    scan_hz = spec.evaluation.triangle_hz if spec.evaluation is not None else None
    _response_panels(axes, spec, est, v, taps, a.get("unwindowed_taps", taps), q,
                     scan_hz=scan_hz, harmonics=harmonics)
    _tracking_panels(axes[n], spec, a.get("signals"), design)
    if cert_ax is not None:
        certificate_panel(cert_ax, design)
    fig.suptitle(f"{design.problem.name}: {v['fit']} fit, p = {v['taps_count']}, q = {q}, "
                 f"window {v['window']}")
    return fig


def _product(spec, est, taps, Fw, q):
    """``G F z^q`` on the estimate's grid, and its legend: on the true plant, the stand-in
    at the measured points, or the measured data (without a stand-in)."""
    plant = spec.plant
    if plant is not None and spec.identification.source != "measured":
        _, _, T = product_response(plant, taps, q, est.G.shape[0])
        return T, "product G F (true plant)"
    if plant is not None:  # designed from the data: the stand-in on the measured points
        T = (plant.frequency_response(est.omega) @ Fw) * np.exp(
            1j * est.omega * q)[:, None, None]
        return T, "product G F (stand-in)"
    # the stage as measured: the product on the data
    T = (est.G @ Fw) * np.exp(1j * est.omega * q)[:, None, None]
    return T, "product G F (measured)"


def _response_panels(axes, spec, est, v, taps, unwindowed, q, *, scan_hz, harmonics):
    """The ``n x n`` magnitude panels of Fig. 4: the estimate, the FIR inverse without and
    with its window, and the product."""
    n = taps.shape[0]
    f = est.frequency_hz
    Fw = fir_response(taps, est.omega)
    Fu = fir_response(unwindowed, est.omega)
    T, t_label = _product(spec, est, taps, Fw, q)
    for i in range(n):
        for j in range(n):
            ax = axes[i, j]
            ax.semilogx(f[1:], _db(est.G[1:, i, j]), lw=1,
                        label="measured G" + ("" if est.segments == 0 else " (ETFE)"))
            ax.semilogx(f[1:], _db(Fu[1:, i, j]), lw=0.8, label="FIR inverse, no window")
            ax.semilogx(f[1:], _db(Fw[1:, i, j]), lw=0.8, label=f"FIR inverse, {v['window']}")
            ax.semilogx(f[1:], _db(T[1:, i, j]), lw=1, label=t_label)
            ax.set_title(f"{spec.outputs[i]} <- {spec.inputs[j]}", fontsize=9)
            ax.set_ylim(-160, 60)
            ax.grid(True, which="both", lw=0.3)
            if i == n - 1:
                ax.set_xlabel("frequency (Hz)")
            if j == 0:
                ax.set_ylabel("magnitude (dB)")
            if i == j and scan_hz:
                mark_harmonics(ax, scan_hz, 2 * f[-1], harmonics)
    axes[0, 0].legend(fontsize=7)


def _tracking_panels(row, spec, sig, design=None):
    """The tracking panels of Fig. 6, one per input ("not evaluated" without ``sig``)."""
    n = len(spec.inputs)
    for j in range(n):
        ax = row[j]
        name = spec.inputs[j]
        if sig is None:
            ax.set(xticks=[], yticks=[], title=f"tracking, {name}")
            mark_not_evaluated(ax, design=design)
            continue
        s = sig[name]
        t_ms = 1e3 * sig["t_s"]
        rng = spec.output_range[j]
        unit = spec.output_units[j]
        ax.plot(t_ms, rng * s["r"] / 2, "k:", lw=0.8, label="reference")
        ax.plot(t_ms, rng * s["y_ol"][:, j] / 2, lw=0.8, label="open loop")
        ax.plot(t_ms, rng * s["y_ff"][:, j] / 2, lw=0.8, label="feedforward (advanced by q)")
        for i in range(n):
            if i != j:
                ax.plot(t_ms, rng * s["y_ff"][:, i] / 2, lw=0.6, ls="--",
                        label=f"FF coupling into {spec.outputs[i]}")
        ax.set_title(f"{spec.evaluation.triangle_hz:g} Hz triangle on {name}", fontsize=9)
        ax.set_xlabel("time (ms)")
        ax.set_ylabel(f"{spec.outputs[j]} ({unit})" if unit else spec.outputs[j])
        ax.legend(fontsize=6)
