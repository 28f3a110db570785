"""Figures of a ``continuous_rc`` design (seed 003 Figs. 7/8, 9, 11, 13)."""

from __future__ import annotations

import numpy as np

from ...lti import ContinuousTF
from .core import design_grid, rc_grid
from .rcfit import r_tf

__all__ = ["plot"]


def plot(design, **kwargs):
    """T-bar/S-bar (Fig. 7), eq. (10)/(14) (Fig. 13), J_C surface (Fig. 9), J_T profile (Fig. 11).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    spec = design.problem.spec
    v = design.values
    fig, ax = plt.subplots(2, 2, figsize=kwargs.pop("figsize", (11, 8)))
    w = design_grid(spec)
    f = w / 2 / np.pi
    g = rc_grid(spec, v["k_i"], v["omega_c_rad_s"], w, v["omega_Q_rad_s"])
    db = lambda x: 20 * np.log10(np.maximum(np.abs(x), 1e-12))  # noqa: E731
    a0 = ax[0, 0]
    a0.semilogx(f, db(g.T), label="|T-bar|")
    a0.semilogx(f, db(g.S), label="|S-bar|")
    a0.semilogx(f, db(g.w_G * g.T), "--", label="|w_G T-bar| (eq. 21)")
    a0.set(xlabel="Hz", ylabel="dB", title=f"{spec.law} law (Fig. 7/8, 10)", ylim=(-80, 20))
    a0.legend()
    a1 = ax[0, 1]
    if v.get("k_T") is not None:
        r = r_tf(v["k_T"], v["omega_T_rad_s"], spec.q_order, v["omega_Q_rad_s"]).freqresp(w)
        a, b = g.terms(r)
        a1.semilogx(f, db(a), label="|Q - T R| (eq. 10)")
        a1.semilogx(f, db(a + b), label="eq. (14) left + robust term")
        if v.get("rich_R"):
            rr = ContinuousTF(v["rich_R"]["num"], v["rich_R"]["den"]).freqresp(w)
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
    fig.tight_layout()
    return fig
