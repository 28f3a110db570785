"""The paper-vs-synth rows of the README's generated table for this task, as data.

They cover Omidbeike et al. [1]_ (docs/references.md): Sec. V, Fig. 4 and Table I.

Each row of ``ROWS`` pairs a number the paper publishes with the same quantity from the
shipped problem files' designs, and the tolerance the tests hold it to; :mod:`synth.report`
reads them (:func:`synth.report.row_from_data` documents the keys).  Plain data: this module
imports nothing of synth.

References
----------
.. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
"""

from __future__ import annotations

__all__ = ["ROWS"]


ROWS: list[dict] = [
    {"needs": ["mimo_fir_inverse"], "source": "seed 004 Sec. V, Fig. 4",
     "quantity": "smallest cross-coupling reduction at the first resonance (dB)", "paper": 50.0,
     "synth": ["mimo_fir_inverse", "evaluation", "cross_coupling_reduction_db"],
     "tolerance": ">= 50 dB (seed: 50-100 dB)", "within": [">=", 50.0]},
    {"needs": ["mimo_fir_inverse"], "source": "seed 004 Fig. 4",
     "quantity": "worst diagonal error in band (dB)", "paper": None,
     "synth": ["mimo_fir_inverse", "evaluation", "diag_error_db"], "tolerance": "<= 1 dB",
     "within": ["<=", 1.0]},
]
for _axis, _out, (_ol, _ff) in (("u_z", "z", (4.5, 1.8)), ("u_theta_x", "θ_x", (4.9, 2.8)),
                                ("u_theta_y", "θ_y", (5.5, 3.1))):
    for _kind, _p in (("ol", _ol), ("ff", _ff)):
        ROWS.append({"needs": ["mimo_fir_inverse"], "source": "seed 004 Table I",
                     "quantity": f"{_out} {'open loop' if _kind == 'ol' else 'feedforward'} "
                                 "e_rms, 20 Hz, with hysteresis (%)", "paper": _p,
                     "synth": ["mimo_fir_inverse", "evaluation", "tracking_hysteresis", _axis,
                               f"{_kind}_e_rms_pct"],
                     "tolerance": "×2 (stand-in plant)", "within": ["factor", 2.0]})
