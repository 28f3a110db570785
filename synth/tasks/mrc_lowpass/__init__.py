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

In both methods the general FIR is found by bisection on its cutoff over
feasibility LPs (it has no closed form).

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

from .core import certificate, design, setup
from .evaluate import evaluate
from .plot import plot
from .spec import MRCSpec, parse_spec

TASK = "mrc_lowpass"
METHODS = ("cvxpy", "closed_form")
OPTIONS = {"fir": "also design the general zero-phase FIR of length 2M + 1 (default True; "
                  "False skips its bisection)"}

__all__ = ["TASK", "METHODS", "OPTIONS", "MRCSpec", "parse_spec", "setup", "design",
           "certificate", "evaluate", "plot", "export_tables"]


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
            "note": "Q(z) = (1-beta) z^-(N-m-n_q) q_taps(z) / (1 - beta z^-N) (seed 001 eq. 11)"}
    return tables, meta
