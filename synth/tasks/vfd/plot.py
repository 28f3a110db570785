"""Figures of the ``vfd`` task: filter responses (seed 000 Fig. 2-3), sensitivity (Fig. 6)
and the e_rms sweep (Table II)."""

from __future__ import annotations

import numpy as np

from .schemes import SCHEMES, LoopSetup, scheme_filter
from .wls import vfd_response

__all__ = ["plot"]


def plot(design, *, scan_hz: float = 1100.0, figsize=(11, 8)):
    """Draw |F| and phase delay (d = 0.1, 0.5), |S| of the four schemes at ``scan_hz``, and
    e_rms over the sweep; returns a matplotlib ``Figure``."""
    import matplotlib.pyplot as plt

    st: LoopSetup = design.artifacts.get("setup") or LoopSetup(design.problem.spec)
    v = design.values
    fig, ax = plt.subplots(2, 2, figsize=figsize)
    w = np.linspace(1e-3, np.pi, 600)
    q = st.spec.q_taps
    qr = np.exp(-1j * np.outer(w, np.arange(-(q.size - 1) // 2, (q.size + 1) // 2))) @ q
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
    for name in SCHEMES:
        if name == "FDFRC" and v.get("G") is None:
            continue
        filt = None if name == "PI" else scheme_filter(
            name, n_period, q_taps=q, G=v.get("G"), n1_vfd=v["n1"],
            lagrange_order=st.spec.lagrange_order)
        s = st.plugin_loop(filt).sensitivity(2 * np.pi * f_hz / st.fs_hz)
        ax[1, 0].semilogx(f_hz, 20 * np.log10(np.abs(s) + 1e-300), label=name)
    ax[1, 0].set(xlabel="Hz", ylabel="|S| (dB)", title=f"sensitivity at {scan_hz:g} Hz (Fig. 6)",
                 ylim=(-100, 20))
    scans = (design.evaluation or {}).get("scans") or []
    if scans:
        f = [s["scan_hz"] for s in scans]
        for name in SCHEMES:
            ax[1, 1].semilogy(f, [s["schemes"][name]["e_rms_pct"] for s in scans], "o-",
                              label=name)
        ax[1, 1].set(xlabel="scan Hz", ylabel="e_rms (%)", title="Table II")
    for a in ax.ravel():
        if a.lines:
            a.legend(fontsize=8)
        a.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig
