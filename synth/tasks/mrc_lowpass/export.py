"""Exports of an MRC low-pass design (Li et al. [1]_): its coefficient tables and the RC
paths of its loops (:class:`synth.export.rc_chain.RCChain`, for the C export).

References
----------
.. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE T-ASE, 2015.
"""

from __future__ import annotations

import numpy as np

from ...export.rc_chain import RCChain
from ...harness.gain_schedule import beta_schedule
from .evaluate import mrc_loop
from .setup import Setup

__all__ = ["export_tables", "rc_chains"]


def export_tables(st: Setup, values: dict):
    """Coefficient tables: ``q_taps`` (causal ``z^-n_q q``), ``fir_taps``, ``p_zpet_b/a``.

    Parameters
    ----------
    st : Setup
        The setup of the design's problem (``fs_hz``).
    values : dict
        The designed values (plain JSON types).

    Returns
    -------
    tables : dict
        ``{name: numpy.ndarray}``.
    meta : dict
        ``fs_hz``, ``m``, ``n_q``, ``beta``, ``fir_delay``, ``note`` and ``table_notes``.
    """
    v = values
    tables = {}
    if v.get("q_taps") is not None:
        tables["q_taps"] = np.asarray(v["q_taps"], dtype=float)
    if (v.get("fir") or {}).get("taps") is not None:
        tables["fir_taps"] = np.asarray(v["fir"]["taps"], dtype=float)
    tables["p_zpet_b"] = np.asarray(v["p_zpet"]["b"], dtype=float)
    tables["p_zpet_a"] = np.asarray(v["p_zpet"]["a"], dtype=float)
    meta = {"fs_hz": st.fs_hz, "m": v["m"], "n_q": v.get("n_q"), "beta": v["beta"],
            "fir_delay": (v.get("fir") or {}).get("half_length"),
            "note": "Q(z) = (1-beta) z^-(N-m-n_q) q_taps(z) / (1 - beta z^-N) (seed 001 eq. 11)",
            "table_notes": {
                "q_taps": "causal z^-n_q q(z), q = (a z^-1 + b + a z)^i (seed 001 eq. 10-11), "
                          "a maximised by eq. (21)",
                "fir_taps": "general zero-phase FIR of length 2M + 1, causal (beyond seed 001; "
                            "bounds eq. 12, 18)",
                "p_zpet_b": "numerator of P_ZPET, the ZPETC of the plant (seed 001 eq. 5), "
                            "powers of z^-1",
                "p_zpet_a": "denominator of P_ZPET (seed 001 eq. 5), powers of z^-1"}}
    return tables, meta


def _scan(st: Setup, scan_hz) -> float:
    """``scan_hz``, by default the problem's first ``[evaluation] scan_hz``."""
    sp = st.spec
    if scan_hz is None:
        if not sp.evaluation or not sp.evaluation.get("scan_hz"):
            raise ValueError("scan_hz: the problem has no [evaluation] scan_hz; pass scan_hz")
        scan_hz = sp.evaluation["scan_hz"][0]
    return float(scan_hz)


def rc_chains(st: Setup, values: dict, *, scan_hz: float | None = None, n: int | None = None):
    """The RC paths of MRC, CRC (and MRC with the general FIR) at ``scan_hz``.

    The loops are :func:`.evaluate.mrc_loop` of the stored design, the ones the evaluation
    simulates (plant-input injection, ``E = P_ZPET``, ``M = z^-m``); MRC's ``beta(k)``
    schedule of Li et al. [1]_ Sec. III-C is handed over as its knots
    (:class:`synth.export.rc_chain.RCChain`), so the exported C ramps ``beta`` from its own sample
    counter.

    Parameters
    ----------
    st : Setup
        The setup of the design's problem.
    values : dict
        The designed values (plain JSON types).
    scan_hz : float, optional
        Default: the first ``[evaluation] scan_hz``.
    n : int, optional
        Build the loops with the ``beta`` schedule over ``n`` samples (as a simulation of
        ``n`` samples needs); default: the final ``beta``.

    Returns
    -------
    dict
        ``{"MRC": RCChain, "CRC": ..., "MRC_FIR": ...}`` (``MRC_FIR`` when the general FIR
        was designed); ``{}`` without a design.
    """
    sp, v = st.spec, values
    if v.get("q_taps") is None:
        return {}
    scan = _scan(st, scan_hz)
    period = int(round(sp.fs_hz / scan))
    m = st.inverse.m
    beta_final = float(sp.beta)
    knots = [sp.schedule_cycles[0] * period, sp.schedule_cycles[1] * period]
    beta = beta_schedule(n, period, sp.beta, sp.schedule_cycles) if n else beta_final
    fir = (v.get("fir") or {})
    variants = [("MRC", v["q_taps"], v["n_q"]), ("CRC", v["q_taps"], v["n_q"])]
    if fir.get("taps") is not None:
        variants.append(("MRC_FIR", fir["taps"], fir["half_length"]))
    common = {("rc_input", 0): "E = P_ZPET, the ZPETC of the plant (seed 001 eq. 5)",
              ("rc_feedback", 0): f"M = z^-m, m = {m} (seed 001 eq. 6)"}
    out = {}
    for name, taps, n_q in variants:
        scheme = "CRC" if name == "CRC" else "MRC"
        loop = mrc_loop(st.loop, st.inverse, taps, n_q, period, scheme, beta)
        notes = dict(common)
        schedules = {}
        if scheme == "MRC":
            notes[("rc", 0)] = ("(1 - beta(k)) z^-(N-m-n_q) q_c, q_c = z^-n_q q (seed 001 eq. "
                                "7, 11)")
            notes[("rc", 1)] = "1/(1 - beta(k) z^-N), beta ramped as Sec. III-C (Fig. 6)"
            schedules = {("rc", 0): (knots, [1.0, 1.0 - beta_final]),
                         ("rc", 1): (knots, [0.0, beta_final])}
            eq = ("u_rc = Q (P_ZPET e + z^-m u_t), Q = (1 - beta) z^-(N-m) q / (1 - beta z^-N) "
                  "(seed 001 eq. 7, 11; Fig. 2)")
        else:
            notes[("rc", 0)] = "z^-(N-m-n_q) q_c: CRC, MRC with beta = 0 (seed 001 eq. 7)"
            eq = "u_rc = z^-(N-m) q (P_ZPET e + z^-m u_t) (seed 001 Fig. 2, beta = 0)"
        out[name] = RCChain(scheme=name, loop=loop, scan_hz=scan, n_tilde=period, d=None, m=m,
                            schedules=schedules, notes=notes, equation=eq)
    return out
