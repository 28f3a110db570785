"""Task ``mrc_lowpass``: modified repetitive control with a cutoff-maximised low-pass q(z).

Seed 001 (Li, Gu, Yang, Zhu, "High-speed tracking of a nanopositioning stage
using modified repetitive control", IEEE T-ASE 2015).  The design is eq. (21):
maximise the cutoff of ``q = (a z^-1 + b + a z)^i`` (eq. 10) under the stability
bound (12), the robust-stability bound (18) and a roll-off, for ``i = 1..i_max``;
beyond the seed, a general zero-phase FIR of length ``2M + 1`` under the same
bounds.  Evaluation: PI, CRC and MRC tracking triangles with hysteresis and
ambient noise (Table I, Fig. 11) and recovering from impulses (Fig. 12).

Methods
-------
``"cvxpy"``
    One LP in ``a`` per ``i`` (Clarabel by default), through :func:`synth.solve.solve`.
``"closed_form"``
    The LP's solution as an interval end, ``a = max_omega (1 - B^{1/i})/(2(1 - cos omega))``.

In both methods the general FIR is found by bisection on its cutoff, each step a
largest-slack LP (:mod:`.slack`: never a feasibility LP at the edge of feasibility; it has no
closed form).

Options
-------
``fir`` (bool, default True) -- also design the general FIR (``fir=False`` skips its
bisection; ``design.fir`` then holds ``taps = None`` and ``status = "skipped"``).
``synthesize(..., evaluate=False)`` skips the simulations.

The flow (:mod:`synth.tasks.contract`): :func:`setup` (PI baseline loop and its stability
check, ``P_ZPET``), :func:`design` (a :class:`~synth.tasks.contract.Solution`),
:func:`certificate` (eq. 12, 18, roll-off, closed-loop poles; from stored values too),
:func:`evaluate` (Table I, Fig. 11, Fig. 12).
"""

from __future__ import annotations

import numpy as np

from .certify import certificate
from .core import design, setup
from .evaluate import evaluate
from .inputs import sizes as sizes
from .inputs import validate as validate
from .plot import plot
from .spec import MRCSpec, parse_spec

TASK = "mrc_lowpass"
METHODS = ("cvxpy", "closed_form")
OPTIONS = {"fir": "also design the general zero-phase FIR of length 2M + 1 (default True; "
                  "False skips its bisection)"}

__all__ = ["TASK", "METHODS", "OPTIONS", "MRCSpec", "parse_spec", "setup", "design",
           "certificate", "evaluate", "plot", "export_tables", "rc_chains"]


def export_tables(design_dict: dict):
    """Coefficient tables: ``q_taps`` (causal ``z^-n_q q``), ``fir_taps``, ``p_zpet_b/a``."""
    v = design_dict["design"]
    fs = design_dict["problem"]["raw"]["plant"]["fs_hz"]
    tables = {}
    if v.get("q_taps") is not None:
        tables["q_taps"] = np.asarray(v["q_taps"], dtype=float)
    if (v.get("fir") or {}).get("taps") is not None:
        tables["fir_taps"] = np.asarray(v["fir"]["taps"], dtype=float)
    tables["p_zpet_b"] = np.asarray(v["p_zpet"]["b"], dtype=float)
    tables["p_zpet_a"] = np.asarray(v["p_zpet"]["a"], dtype=float)
    meta = {"fs_hz": fs, "m": v["m"], "n_q": v.get("n_q"), "beta": v["beta"],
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


def rc_chains(design_dict: dict, *, scan_hz: float | None = None, n: int | None = None):
    """The RC paths of MRC, CRC (and MRC with the general FIR) at ``scan_hz``.

    The loops are :func:`.evaluate.mrc_loop` of the stored design, the ones the evaluation
    simulates (plant-input injection, ``E = P_ZPET``, ``M = z^-m``); MRC's ``beta(k)``
    schedule of Sec. III-C is handed over as its knots (:class:`synth.rc_chain.RCChain`),
    so the exported C ramps ``beta`` from its own sample counter.

    Parameters
    ----------
    design_dict : dict
        ``Design.to_dict()`` (read back from JSON).
    scan_hz : float, optional
        Default: the first ``[evaluation] scan_hz``.
    n : int, optional
        Build the loops with the ``beta`` schedule over ``n`` samples (as a simulation of
        ``n`` samples needs); default: the final ``beta``.

    Returns
    -------
    dict
        ``{"MRC": RCChain, "CRC": ..., "MRC_FIR": ...}`` (``MRC_FIR`` when the general FIR
        was designed).
    """
    from ...problem import load_problem
    from ...rc_chain import RCChain
    from .evaluate import mrc_loop
    from .spec import beta_schedule

    p = load_problem(design_dict["problem"]["raw"],
                     source=design_dict["problem"].get("source"))
    st = setup(p.spec, fir=False)
    sp, v = st.spec, design_dict["design"]
    if v.get("q_taps") is None:
        return {}
    if scan_hz is None:
        if not sp.evaluation or not sp.evaluation.get("scan_hz"):
            raise ValueError("scan_hz: the problem has no [evaluation] scan_hz; pass scan_hz")
        scan_hz = sp.evaluation["scan_hz"][0]
    scan = float(scan_hz)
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
