"""Figures of the ``mrc_lowpass`` task: bounds and filters (eq. 12, 18), sensitivity (Fig. 7),
error spectra (Fig. 11) and impulse responses (Fig. 12)."""

from __future__ import annotations

import numpy as np

from ...plotting import certificate_panel, mark_harmonics, mark_not_evaluated, task_figure
from .bounds import LoopResponses, robust_bound
from .certify import fir_of_values, q_of_values
from .evaluate import mrc_loop
from .setup import setup

__all__ = ["plot"]


def plot(design, *, figsize=(11, 8), harmonics: int = 20, certificate: bool = True):
    """Draw the bounds and filters, the eq. (21) optimum per exponent, the sensitivity with
    the harmonics of the scan frequency, the steady error spectrum, and optionally the
    certificate checks.

    Parameters
    ----------
    design : Design
        An ``mrc_lowpass`` design.
    figsize : tuple of float
        Size of the 2 x 2 panels.
    harmonics : int
        Number of harmonics ``k fs / N`` marked on the sensitivity panel (``N = 100``).
    certificate : bool, default True
        Add a full-width last row with every certificate check against its bound
        (:func:`synth.plotting.certificate_panel`).

    Returns
    -------
    matplotlib.figure.Figure
        Axes 0-3: bounds and low-pass filters (eq. 12, 18), cutoff per exponent (eq. 21),
        |S| for N = 100 (Fig. 7), steady error spectrum (Fig. 11; "not evaluated
        (evaluate=False)" without the simulation); 4: the certificate panel.

    Notes
    -----
    The RC/MRC notches of |S| sit at the harmonics ``k fs / N`` of the scan
    (C.-X. Li et al. (2015) [1]_ Fig. 7); the modified RC (``beta``) narrows them.

    References
    ----------
    .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a
       nanopositioning stage using modified repetitive control", IEEE Transactions on
       Automation Science and Engineering, 2015.
    """
    st = design.artifacts.get("setup") or setup(design.problem.spec)
    v = design.values
    fig, axes, cert_ax = task_figure(2, 2, certificate=certificate, figsize=figsize)
    _bounds_panel(axes[0, 0], st, v)
    ax = axes[0, 1]
    rows = [row for row in v.get("per_order", []) if row["cutoff_hz"] is not None]
    ax.plot([row["i"] for row in rows], [row["cutoff_hz"] / 1e3 for row in rows], "o-")
    ax.set(xlabel="i", ylabel="cutoff (kHz)", title="eq. (21) optimum per exponent i")
    ax = axes[1, 0]
    if v.get("a") is not None:
        period = 100
        wf = np.linspace(1e-4, np.pi, 20000)
        for scheme, beta in (("PI", 0.0), ("CRC", 0.0), ("MRC", st.spec.beta)):
            loop = mrc_loop(st.loop, st.inverse, v["q_taps"], v["n_q"], period, scheme, beta)
            ax.semilogx(st.hz(wf), 20 * np.log10(np.abs(loop.sensitivity(wf))), label=scheme)
        fs_hz = 2 * float(st.hz(np.pi))
        mark_harmonics(ax, fs_hz / period, fs_hz, harmonics)
        ax.set(xlabel="Hz", ylabel="|S| (dB)", title="sensitivity, N = 100 (Fig. 7)")
        ax.legend(fontsize=8)
    ax = axes[1, 1]
    spectra = design.artifacts.get("spectra", {})
    for (scan, scheme), (fr, mag) in spectra.items():
        if scan == st.spec.evaluation["scan_hz"][0]:
            sel = fr <= 2000
            ax.semilogy(fr[sel], mag[sel] * 1e3 + 1e-6, label=scheme, lw=0.8)
    ax.set(xlabel="Hz", ylabel="nm", title="steady error spectrum (Fig. 11)")
    if spectra:
        ax.legend(fontsize=8)
    elif not design.evaluation:
        mark_not_evaluated(ax, design=design)
    if cert_ax is not None:
        certificate_panel(cert_ax, design)
    fig.tight_layout()
    return fig


def _bounds_panel(ax, st, v):
    """The first panel: ``|L_s|``, ``R`` and the designed filters (eq. 12, 18)."""
    omega = np.linspace(0, np.pi, 2049)[1:]
    f = st.hz(omega) / 1e3
    resp = LoopResponses(st.spec.plant, st.controller, st.inverse, omega)
    dp = st.uncertainty.magnitude(omega)
    r = robust_bound(resp, dp)
    ax.semilogy(f, resp.ls, label="|L_s| (eq. 12)")
    ax.semilogy(f, r, label="robust bound R (eq. 18)")
    if v.get("a") is not None:
        qf, _ = q_of_values(v)
        ax.semilogy(f, np.abs(qf(omega)) + 1e-6,
                    label=f"q family i={v['i']} ({v['cutoff_hz'] / 1e3:.2f} kHz)")
        fir = fir_of_values(v)
        if fir is not None:
            ax.semilogy(f, np.abs(fir[0](omega)) + 1e-6,
                        label=f"FIR M={fir[1]} ({v['fir']['cutoff_hz'] / 1e3:.2f} kHz)")
    ax.set(xlabel="kHz", ylabel="magnitude", title="bounds and low-pass filters", ylim=(1e-3, 1e2))
    ax.legend(fontsize=8)
