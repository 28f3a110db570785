"""Figures of the ``compose`` task: |S| and the small-gain function of every scheme."""

from __future__ import annotations

import numpy as np

from ...harness import small_gain
from ...plotting import certificate_panel, mark_harmonics, mark_not_evaluated

__all__ = ["plot"]


def plot(design, *, scan_hz: float | None = None, harmonics: int = 20,
         tracking: bool = False, certificate: bool = True, **kwargs):
    """Sensitivity magnitude (harmonics of the scan frequency marked) and combined-loop
    small-gain function against its bound 1 at one scan frequency; optionally the simulated
    tracking error and the certificate checks.

    Parameters
    ----------
    design : Design
        A ``compose`` design (its ``artifacts["compositions"]``).
    scan_hz : float, optional
        Default: the first scan frequency.
    harmonics : int
        Number of harmonics ``k * scan_hz`` marked on both panels.
    tracking : bool
        Add a panel of the simulated e_rms per scheme over the scans
        (``evaluation["scans"]``; "not evaluated (evaluate=False)" without them).
    certificate : bool, default True
        Add a last panel with every certificate check against its bound
        (:func:`synth.plotting.certificate_panel`).
    **kwargs
        Passed to :func:`matplotlib.pyplot.subplots`.

    Returns
    -------
    matplotlib.figure.Figure
        Axes 0: |S|; 1: small-gain function (Li et al. [1]_ eq. 21 / C.-X. Li et al. (2015)
        [2]_ eq. 12); then the tracking panel and the certificate panel when asked for.

    Notes
    -----
    The small-gain curve below the dashed line at 1 on the whole grid is the condition the
    certificate checks (on a denser grid); the notches of |S| should sit on the marks.

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
       nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
       delay filter", IEEE/ASME Transactions on Mechatronics.
    .. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
       stage using modified repetitive control", IEEE Transactions on Automation Science and
       Engineering, 2015.
    """
    import matplotlib.pyplot as plt

    comps = design.artifacts["compositions"]
    base = design.artifacts["setup"].baseline
    spec = design.problem.spec
    scan = spec.scan_hz[0] if scan_hz is None else scan_hz
    fs = spec.fs_hz
    w = np.linspace(1e-4, np.pi, 6000)
    f = w * fs / (2 * np.pi)
    n_extra = int(tracking) + int(certificate)
    fig = plt.figure(figsize=(11 if certificate else 8, 6 + 2.5 * n_extra), **kwargs)
    gs = fig.add_gridspec(2 + n_extra, 1, height_ratios=[1, 1] + [0.9] * n_extra)
    ax1 = fig.add_subplot(gs[0])
    ax2 = fig.add_subplot(gs[1], sharex=ax1)
    ax1.semilogx(f, 20 * np.log10(np.abs(base.baseline_sensitivity(w))), "k", lw=0.8,
                 label="PI")
    for name, per in comps.items():
        c = per[scan]
        ax1.semilogx(f, 20 * np.log10(np.abs(c.loop.sensitivity(w)) + 1e-16), lw=0.8,
                     label=name)
        ax2.semilogx(f, small_gain(c.loop, w), lw=0.8, label=name)
    ax2.axhline(1.0, color="r", ls="--", lw=0.8, label="bound 1")
    for ax in (ax1, ax2):
        mark_harmonics(ax, scan, fs, harmonics)
    ax1.set_ylabel("|S| (dB)")
    ax1.set_title(f"{design.problem.name}: {scan:g} Hz (N = {fs / scan:.3f})")
    ax2.set_ylabel("|h - N_f Gamma|")
    ax2.set_xlabel("frequency (Hz)")
    ax1.legend(fontsize=7)
    row = 2
    if tracking:
        _tracking_panel(fig.add_subplot(gs[row]), design)
        row += 1
    if certificate:
        certificate_panel(fig.add_subplot(gs[row]), design)
    fig.tight_layout()
    return fig


def _tracking_panel(ax, design):
    """Simulated steady e_rms (% of range) of every scheme and PI over the scans."""
    scans = (design.evaluation or {}).get("scans") or []
    ax.set(xlabel="scan frequency (Hz)", ylabel="e_rms (%)", title="simulated tracking error")
    if not scans:
        mark_not_evaluated(ax, design=design)
        return
    f = [s["scan_hz"] for s in scans]
    for name in scans[0]["schemes"]:
        ax.semilogy(f, [s["schemes"][name]["e_rms_pct"] for s in scans], "o-", label=name)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
