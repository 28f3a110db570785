"""Figures of the ``compose`` task: |S| and the small-gain function of every scheme."""

from __future__ import annotations

import numpy as np

from .certify import small_gain

__all__ = ["plot"]


def plot(design, *, scan_hz: float | None = None, **kwargs):
    """Sensitivity magnitude and combined-loop small-gain function at one scan frequency.

    Parameters
    ----------
    design : Design
        A ``compose`` design (its ``artifacts["compositions"]``).
    scan_hz : float, optional
        Default: the first scan frequency.
    """
    import matplotlib.pyplot as plt

    comps = design.artifacts["compositions"]
    base = design.artifacts["baseline"]
    spec = design.problem.spec
    scan = spec.scan_hz[0] if scan_hz is None else scan_hz
    fs = spec.fs_hz
    w = np.linspace(1e-4, np.pi, 6000)
    f = w * fs / (2 * np.pi)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, **kwargs)
    ax1.semilogx(f, 20 * np.log10(np.abs(base.baseline_sensitivity(w))), "k", lw=0.8,
                 label="PI")
    for name, per in comps.items():
        c = per[scan]
        ax1.semilogx(f, 20 * np.log10(np.abs(c.loop.sensitivity(w)) + 1e-16), lw=0.8,
                     label=name)
        ax2.semilogx(f, small_gain(c.loop, w), lw=0.8, label=name)
    ax2.axhline(1.0, color="r", ls="--", lw=0.8)
    ax1.set_ylabel("|S| (dB)")
    ax1.set_title(f"{design.problem.name}: {scan:g} Hz (N = {fs / scan:.3f})")
    ax2.set_ylabel("|h - N_f Gamma|")
    ax2.set_xlabel("frequency (Hz)")
    ax1.legend(fontsize=7)
    fig.tight_layout()
    return fig
