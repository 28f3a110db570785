"""Figures of a ``continuous_rc`` design (Eielsen et al. [1]_ Figs. 7/8, 9, 11, 13).

References
----------
.. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning" (docs/references.md).
"""

from __future__ import annotations

import numpy as np

from ...lti import ContinuousTF
from ...plotting import certificate_panel, mark_harmonics, mark_not_evaluated, task_figure
from .grids import design_grid, rc_grid
from .rcfit import r_tf

__all__ = ["plot"]


def plot(design, *, figsize=(11, 8), harmonics: int = 10):
    """T-bar/S-bar (Fig. 7) with the scan harmonics, eq. (10)/(14) (Fig. 13), J_C surface
    (Fig. 9), J_T profile (Fig. 11), the simulated tracking error (Table 5) and the
    certificate checks against their bounds.

    Parameters
    ----------
    design : Design
        A ``continuous_rc`` design.
    figsize : tuple of float
        Size of the 2 x 2 paper panels; the third row (tracking error, certificate) adds
        60 % of a row.
    harmonics : int
        Number of harmonics of the first scan frequency marked on the T-bar/S-bar panel.

    Returns
    -------
    matplotlib.figure.Figure
        The paper panels; the rmse of PI + RC and PI alone per scan
        (``evaluation["tracking"]``, or "not evaluated (evaluate=False)"); the certificate
        panel (:func:`synth.plotting.certificate_panel`); the J_C colour bar.

    Notes
    -----
    The marked harmonics ``k f_p`` are where the RC internal model ``e^{-s tau_p}``
    (Eielsen et al. [1]_ eq. 3) puts the notches of the sensitivity.
    """
    spec = design.problem.spec
    v = design.values
    fig, grid, _ = task_figure(3, 2, certificate=False, figsize=(figsize[0], figsize[1] * 1.3))
    ax = grid[:2]
    w = design_grid(spec)
    f = w / 2 / np.pi
    g = rc_grid(spec, v["k_i"], v["omega_c_rad_s"], w, v["omega_Q_rad_s"])
    db = lambda x: 20 * np.log10(np.maximum(np.abs(x), 1e-12))  # noqa: E731
    a0 = ax[0, 0]
    a0.semilogx(f, db(g.T), label="|T-bar|")
    a0.semilogx(f, db(g.S), label="|S-bar|")
    a0.semilogx(f, db(g.w_G * g.T), "--", label="|w_G T-bar| (eq. 21)")
    scans = tuple(spec.evaluation["scan_hz"]) if spec.evaluation else tuple(spec.delay_scan_hz)
    if scans:
        fs_hz = spec.evaluation["fs_hz"] if spec.evaluation else 2 * f[-1]
        mark_harmonics(a0, scans[0], min(fs_hz, 2 * f[-1]), harmonics)
    a0.set(xlabel="Hz", ylabel="dB", title=f"{spec.law} law (Fig. 7/8, 10)", ylim=(-80, 20))
    a0.legend()
    a1 = ax[0, 1]
    if v.get("k_T") is not None:
        r_sys = r_tf(v["k_T"], v["omega_T_rad_s"], spec.q_order, v["omega_Q_rad_s"])
        r = r_sys.frequency_response(w)
        a, b = g.terms(r)
        a1.semilogx(f, db(a), label="|Q - T R| (eq. 10)")
        a1.semilogx(f, db(a + b), label="eq. (14) left + robust term")
        if v.get("rich_R"):
            rr = ContinuousTF(v["rich_R"]["num"], v["rich_R"]["den"]).frequency_response(w)
            a2, b2 = g.terms(rr)
            a1.semilogx(f, db(a2 + b2), ":", label="eq. (14), rich R")
    a1.axhline(0.0, color="k", lw=0.5)
    a1.set(xlabel="Hz", ylabel="dB", title="RC stability (Fig. 13)", ylim=(-60, 10))
    a1.legend()
    tun = design.artifacts.get("tuning")
    if tun is not None:
        s = np.where(np.isfinite(tun.surface), tun.surface, np.nan)
        cs = ax[1, 0].contourf(tun.omega_c_axis_rad_s / 2 / np.pi, tun.ki_axis, s, 30)
        fig.colorbar(cs, ax=ax[1, 0])
        ax[1, 0].plot(v["omega_c_rad_s"] / 2 / np.pi, v["k_i"], "r+", ms=12)
    ax[1, 0].set(xlabel="omega_c / 2 pi (Hz)", ylabel="k_i", title="J_C (Fig. 9)")
    fit = design.artifacts.get("fit")
    if fit is not None:
        ax[1, 1].plot(fit.omega_T_axis_rad_s / 2 / np.pi, fit.J_T_profile, "o-",
                      label="min over k_T")
        if fit.omega_T_rad_s is not None:
            ax[1, 1].plot(fit.omega_T_rad_s / 2 / np.pi, fit.J_T, "r*", ms=12, label="optimum")
        ax[1, 1].legend()
    ax[1, 1].set(xlabel="omega_T / 2 pi (Hz)", ylabel="J_T", title="J_T (Fig. 11)")
    _tracking_panel(grid[2, 0], design)
    certificate_panel(grid[2, 1], design)
    fig.tight_layout()
    return fig


def _tracking_panel(ax, design):
    """RMSE of PI + RC and PI alone over the scans at the designed ``k_T`` (Table 5)."""
    rows = [t for t in (design.evaluation or {}).get("tracking", [])
            if t.get("k_T_source") == "design"]
    ax.set(xlabel="scan frequency f_p (Hz)", ylabel="steady rmse (um)",
           title="simulated tracking error (Table 5)")
    if not rows:
        mark_not_evaluated(ax, design=design)
        return
    f = [t["f_p_hz"] for t in rows]
    nan = float("nan")
    ax.loglog(f, [t["pi_only"]["rmse_um"] or nan for t in rows], "s--", label="PI alone")
    ax.loglog(f, [t["rmse_um"] or nan for t in rows], "o-", label="PI + RC")
    ax.set_xticks(f, [f"{x:g}" for x in f], minor=False)
    ax.xaxis.set_minor_formatter("")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
