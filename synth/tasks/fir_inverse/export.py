"""The coefficient tables of task ``fir_inverse`` (``synth export``).

The designed FIR matrix ``F`` as one table per element, ``f_<output>_<input>``: the causal
taps of Omidbeike et al. [1]_ eq. (8)-(16), so that ``u_i(n) = sum_j sum_t f_i_j[t]
r_j(n - t)`` and ``G F ~ I z^-q``.

References
----------
.. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
"""

from __future__ import annotations

import numpy as np

from .setup import Setup

__all__ = ["export_tables"]


def export_tables(st: Setup, values: dict) -> tuple[dict, dict]:
    """Coefficient tables ``f_<output>_<input>`` (causal taps) and their metadata.

    Parameters
    ----------
    st : Setup
        The setup of the design's problem (its rate and channel names).
    values : dict
        The designed values (``taps``, ``delay``, ``taps_count``, ``window``, ``fit``).

    Returns
    -------
    tables : dict
        ``f_i_j``: the taps of element ``(i, j)``, shape ``(taps_count,)``.
    metadata : dict
        ``fs_hz``, ``delay``, ``taps``, ``window``, ``fit``, ``channels`` (which index is
        which channel), ``note`` and ``table_notes``.
    """
    spec = st.spec
    taps = np.asarray(values["taps"], dtype=float)
    outputs, inputs = spec.outputs, spec.inputs
    tables = {}
    for i in range(len(outputs)):
        for j in range(len(inputs)):
            tables[f"f_{i}_{j}"] = taps[i, j]
    meta = {"fs_hz": spec.fs_hz, "delay": values["delay"], "taps": values["taps_count"],
            "window": str(values["window"]), "fit": values["fit"],
            "channels": "f_i_j: " + ", ".join(f"{i}={o}" for i, o in enumerate(outputs))
                        + " <- " + ", ".join(f"{j}={n}" for j, n in enumerate(inputs)),
            "note": "u_i(n) = sum_j sum_t f_i_j[t] r_j(n - t); G F ~ I z^-delay (seed 004 eq. 17)",
            "table_notes": {name: "causal FIR taps of element (i, j) of the inverse F, fitted by "
                                  "seed 004 eq. (8)-(11), windowed by eq. (12)-(16)"
                            for name in tables}}
    return tables, meta
