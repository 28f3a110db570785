"""What a ``continuous_rc`` design exports: coefficient tables and the RC chain of its DSP."""

from __future__ import annotations

import numpy as np

from ...export.rc_chain import RCChain
from ...filters.thiran import delay_split
from ...lti import ContinuousTF
from .digital import tustin
from .evaluate import scan_loop
from .setup import Setup

__all__ = ["export_tables", "rc_chains"]

#: The notes of the continuous filters' tables (``X_num``, ``X_den``).
_FILTER_NOTES = {"Q": "Q(s), Butterworth of order n_r (seed 003 eq. 11)",
                 "R": "R(s) = W_T^-1 Q (seed 003 eq. 11)",
                 "W_T": "W_T(s), Butterworth with DC gain 1/k_T (seed 003 eq. 11)",
                 "rich_R": "richer R(s): free numerator over the poles of Q (beyond seed 003)"}


def export_tables(setup: Setup, values: dict) -> tuple[dict, dict]:
    """Coefficient tables of ``Q``, ``R``, ``W_T`` (continuous, descending powers of s)
    and the delay offsets; metadata names the law parameters.

    With an ``[evaluation]`` (its ``fs_hz``) the DSP's filters too: the Tustin images of
    ``Q`` and ``R`` at ``fs_hz`` in powers of ``z^-1`` (as the harness runs them).

    Parameters
    ----------
    setup : Setup
        The problem's setup (``[evaluation] fs_hz`` is read from its spec).
    values : dict
        The designed values (plain JSON types).

    Returns
    -------
    (tables, meta)
        ``{name: array}`` and the law parameters with ``note`` and ``table_notes``.
    """
    v = values
    ev = setup.spec.evaluation or {}
    tables = {}
    for name in ("Q", "R", "W_T", "rich_R"):
        if v.get(name):
            tables[f"{name}_num"] = np.asarray(v[name]["num"], dtype=float)
            tables[f"{name}_den"] = np.asarray(v[name]["den"], dtype=float)
    tables["delta_s"] = np.array([[d["f_p_hz"], d["delta_s"]] for d in v["delta_s"]])
    if ev.get("fs_hz") and v.get("Q") and v.get("R"):
        # the DSP's filters: Tustin images at fs, powers of z^-1 (as the harness runs them)
        for name in ("Q", "R"):
            b, a = tustin(ContinuousTF(v[name]["num"], v[name]["den"]), ev["fs_hz"])
            tables[f"{name}d_b"], tables[f"{name}d_a"] = b, a
    meta = {"law": v["law"], "kp": v["kp"], "k_i": v["k_i"],
            "omega_c_rad_s": v["omega_c_rad_s"], "k_T": v["k_T"],
            "omega_T_rad_s": v["omega_T_rad_s"], "fs_hz": ev.get("fs_hz"),
            "note": "X_num/X_den: continuous-time filters in s (seed 003 eq. 11); Xd_b/Xd_a: "
                    "their Tustin images at fs_hz in powers of z^-1; delta_s rows: "
                    "[f_p_hz, delta_s] (Sec. 4.2.2); RC delay tau_p - delta"}
    notes = {
        **{f"{k}_{p}": f"{n}, {'numerator' if p == 'num' else 'denominator'} in descending "
                       "powers of s" for k, n in _FILTER_NOTES.items() for p in ("num", "den")},
        "delta_s": "rows [f_p_hz, delta_s]: the delay offset delta* (seed 003 Sec. 4.2.2, "
                   "Table 4)",
        **{f"{k}d_{p}": f"Tustin image of {k}(s) at fs (seed 003 Sec. 5.2), powers of z^-1"
           for k in ("Q", "R") for p in ("b", "a")}}
    meta["table_notes"] = {k: n for k, n in notes.items() if k in tables}
    return tables, meta


def rc_chains(setup: Setup, values: dict, *, scan_hz: float | None = None,
              n: int | None = None) -> dict:
    """The digital implementation's RC path at ``scan_hz`` (:class:`synth.export.rc_chain.RCChain`).

    The loop of :func:`.evaluate.scan_loop` (what the evaluation simulates, Sec. 5.2):
    ``v = e + z^-D (Q_d A_d) v``, ``u_rc = z^-D (R_d A_d) v`` with the Tustin images
    ``Q_d``, ``R_d`` and the Thiran all-pass ``A_d`` of the fractional delay, at the
    ``[evaluation]`` sampling rate and linear range.  The analog implementation's design
    (``implementation = "analog"``) is exported as this digital implementation too.

    Parameters
    ----------
    setup : Setup
        The problem's setup.
    values : dict
        The designed values (plain JSON types).
    scan_hz : float, optional
        Default: the first ``[evaluation] scan_hz``.
    n : int, optional
        Unused (no gain schedule).

    Returns
    -------
    dict
        ``{"RC": RCChain}``; empty when the design has no ``k_T`` (step 2 failed).
    """
    del n
    v, ev = values, setup.spec.evaluation
    if v.get("k_T") is None:
        return {}
    if ev is None:
        raise ValueError("evaluation: the problem has no [evaluation] section (fs_hz of the "
                         "digital implementation)")
    scan = float(ev["scan_hz"][0] if scan_hz is None else scan_hz)
    loop, delta = scan_loop(setup, v, scan, ev["linear_range_um"])
    big, frac = delay_split((1.0 / scan - delta) * ev["fs_hz"], ev["thiran_order"])
    return {"RC": RCChain(
        scheme="RC", loop=loop, scan_hz=scan, n_tilde=int(big), d=float(frac), m=None,
        notes={("rc", 0): "v = e + z^-D (Q_d A_d) v: Q_d the Tustin Q(s) (seed 003 eq. 5, 11), "
                          f"A_d a Thiran all-pass of order {ev['thiran_order']} for d",
               ("rc", 1): "u_rc = z^-D (R_d A_d) v: R_d the Tustin R(s) (seed 003 eq. 5, 11)"},
        equation=f"Gamma = R e^(-tau s)/(1 - Q e^(-tau s)), tau = 1/f_p - delta*, delta* = "
                 f"{delta:.6g} s (seed 003 eq. 5, Sec. 4.2.2, 5.2)")}
