"""Figures of the ``vfd`` task: filter responses (Li et al. [1]_ Fig. 2-3), sensitivity
(Fig. 6) and the e_rms sweep (Table II).

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
"""

from __future__ import annotations

import numpy as np

from ...filters.farrow import vfd_response
from ...lti import fir_response
from ...plotting import certificate_panel, mark_harmonics, mark_not_evaluated, task_figure
from .schemes import FRACTIONAL_SCHEMES, scheme_filter
from .setup import Setup

__all__ = ["plot"]


def plot(design, *, scan_hz: float = 1100.0, figsize=(11, 8), harmonics: int = 20,
         certificate: bool = True):
    """Draw |F| and phase delay (d = 0.1, 0.5), |S| of the four schemes at ``scan_hz`` with
    its harmonics marked, e_rms over the sweep, and optionally the certificate checks.

    Parameters
    ----------
    design : Design
        A ``vfd`` design.
    scan_hz : float
        Scan frequency of the sensitivity panel (Li et al. Fig. 6 uses 1100 Hz).
    figsize : tuple of float
        Size of the 2 x 2 panels.
    harmonics : int
        Number of harmonics ``k * scan_hz`` marked on the sensitivity panel.
    certificate : bool, default True
        Add a full-width last row with every certificate check against its bound
        (:func:`synth.plotting.certificate_panel`).

    Returns
    -------
    matplotlib.figure.Figure
        Axes 0-3: magnitude, phase delay, sensitivity, e_rms sweep (Table II; "not
        evaluated (evaluate=False)" without the sweep); 4: the certificate panel.

    Notes
    -----
    The notches of |S| sit at ``k * scan_hz`` when the fractional delay ``F(z, d)`` matches
    the non-integer period ``N = fs_hz / scan_hz`` (Li et al. eq. 8, Fig. 6).
    """
    st: Setup = design.artifacts.get("setup") or Setup(design.problem.spec)
    v = design.values
    fig, ax, cert_ax = task_figure(2, 2, certificate=certificate, figsize=figsize)
    w = np.linspace(1e-3, np.pi, 600)
    q = st.spec.q_taps
    qr = fir_response(q, w, first_index=-(q.size - 1) // 2)
    ax[0, 0].plot(w / np.pi, np.abs(qr), "k", label="q(z)")
    if v.get("G") is not None:
        G = np.asarray(v["G"])
        for d in (0.1, 0.5):
            F = vfd_response(G, v["n1"], w, [d])[:, 0]
            ax[0, 0].plot(w / np.pi, np.abs(F), label=f"F(z, {d})")
            ax[0, 1].plot(w / np.pi, -np.unwrap(np.angle(F)) / w, label=f"F(z, {d})")
    ax[0, 0].set(xlabel="omega / pi", ylabel="|F|", title="magnitude (Fig. 2-3)")
    ax[0, 1].set(xlabel="omega / pi", ylabel="phase delay (samples)", ylim=(-1, 2))
    n_period = st.fs_hz / scan_hz
    f_hz = np.linspace(10.0, st.fs_hz / 2, 4000)
    for name in FRACTIONAL_SCHEMES:
        if name == "FDFRC" and v.get("G") is None:
            continue
        filt = None if name == "PI" else scheme_filter(
            name, n_period, q_taps=q, G=v.get("G"), n1_vfd=v["n1"],
            lagrange_order=st.spec.lagrange_order)
        s = st.plugin_loop(filt).sensitivity(2 * np.pi * f_hz / st.fs_hz)
        ax[1, 0].semilogx(f_hz, 20 * np.log10(np.abs(s) + 1e-300), label=name)
    mark_harmonics(ax[1, 0], scan_hz, st.fs_hz, harmonics)
    ax[1, 0].set(xlabel="Hz", ylabel="|S| (dB)", title=f"sensitivity at {scan_hz:g} Hz (Fig. 6)",
                 ylim=(-100, 20))
    scans = (design.evaluation or {}).get("scans") or []
    if scans:
        f = [s["scan_hz"] for s in scans]
        for name in FRACTIONAL_SCHEMES:
            ax[1, 1].semilogy(f, [s["schemes"][name]["e_rms_pct"] for s in scans], "o-",
                              label=name)
        ax[1, 1].set(xlabel="scan Hz", ylabel="e_rms (%)", title="Table II")
    else:
        ax[1, 1].set(title="Table II (simulated e_rms)")
        mark_not_evaluated(ax[1, 1], design=design)
    for a in ax.ravel():
        if a.lines:
            a.legend(fontsize=8)
        a.grid(True, alpha=0.3)
    if cert_ax is not None:
        certificate_panel(cert_ax, design)
    fig.tight_layout()
    return fig
