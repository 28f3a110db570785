"""Task ``fir_inverse``: model-less MIMO FIR inverse feedforward (seed 004).

Omidbeike, Eielsen, Yong, Fleming, "Multivariable model-less feedforward control
of a monolithic nanopositioning stage with FIR filter inversion".  The pipeline:

1. identification (Sec. IV, :func:`setup`): one white-noise experiment per input
   simulated on the documented 3x3 stand-in plant (:mod:`.plant`, :mod:`.experiment`;
   the seed publishes no model) or measured records, ETFE with Welch averaging on 4001
   frequency samples (eq. 4-6, :func:`synth.measured.identify.etfe`, which reads records only);
2. per-frequency inverse ``H(k) = G_hat(k)^-1`` (eq. 7) with condition numbers,
   regularised above ``identification.cond_max`` (with a warning);
3. the least-squares FIR fit of each element, ``p`` taps, delay ``q`` by eq. (9),
   ``W(k) = 1`` (eq. 8-11), or -- beyond the seed -- the joint fit of the product
   ``sum_k ||G_hat(k) F(k) - I e^{-j w_k q}||_F^2``; optional tap-energy regulariser
   and piecewise-constant weights ``W(k)`` (``filter.weight_bands``);
4. windowing (eq. 12-16): Hann by default, ``"none"``, or any scipy window;
5. evaluation on the true stand-in plant: diagonal error and cross-coupling
   reduction of ``G F``, and 20 Hz triangle tracking open loop vs feedforward
   (Table I, Fig. 6).

Methods
-------
``"cvxpy"``
    The least squares as a (QR-/Cholesky-compressed) CVXPY problem, solved through
    :func:`synth.solve.solve` (Clarabel by default).
``"closed_form"``
    Householder QR of the stacked system (element-wise), or Cholesky with one
    refinement step on the true residual (joint).

Options (:data:`OPTIONS`, keyword-only, passed to :func:`setup`)
---------------------------------------------------------------
``fit`` (``"elementwise"`` | ``"joint"``), ``window`` (``"none"`` or a scipy window),
``taps`` (``p``; the delay follows eq. 9), ``tap_energy`` (float >= 0) override
``[filter]``; ``estimate`` (an :class:`~synth.measured.identify.Estimate` to reuse, e.g.
``design.artifacts["estimate"]``) skips the identification.

The design (steps 2-4) reads the estimate only, never the stand-in's polynomials; the
certificate and the evaluation (step 5) read the stand-in through the plant interface
of :mod:`synth.plant` (its frequency response; its ``model`` for the time simulation).
"""

from __future__ import annotations

import numpy as np

from ...measured.identify import Estimate, IllConditionedWarning
from .core import OPTIONS, FIRSetup, certificate, design, evaluate, setup
from .inputs import sizes as sizes
from .plot import plot
from .spec import FIRSpec, parse_spec

TASK = "fir_inverse"
METHODS = ("cvxpy", "closed_form")

__all__ = ["TASK", "METHODS", "OPTIONS", "Estimate", "FIRSetup", "FIRSpec",
           "IllConditionedWarning", "parse_spec", "setup", "design", "certificate", "evaluate",
           "plot", "export_tables"]


def export_tables(design_dict: dict):
    """Coefficient tables ``f_<output>_<input>`` (causal taps) and their metadata."""
    v = design_dict["design"]
    taps = np.asarray(v["taps"], dtype=float)
    tables = {}
    for i in range(len(v["outputs"])):
        for j in range(len(v["inputs"])):
            tables[f"f_{i}_{j}"] = taps[i, j]
    meta = {"fs_hz": v["fs_hz"], "delay": v["delay"], "taps": v["taps_count"],
            "window": str(v["window"]), "fit": v["fit"],
            "channels": "f_i_j: " + ", ".join(f"{i}={o}" for i, o in enumerate(v["outputs"]))
                        + " <- " + ", ".join(f"{j}={n}" for j, n in enumerate(v["inputs"])),
            "note": "u_i(n) = sum_j sum_t f_i_j[t] r_j(n - t); G F ~ I z^-delay (seed 004 eq. 17)",
            "table_notes": {name: "causal FIR taps of element (i, j) of the inverse F, fitted by "
                                  "seed 004 eq. (8)-(11), windowed by eq. (12)-(16)"
                            for name in tables}}
    return tables, meta

