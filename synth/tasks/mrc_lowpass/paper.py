"""The paper-vs-synth rows of the README's generated table for this task, as data.

They cover C.-X. Li et al. (2015) [1]_ (docs/references.md): the q(z) cutoff and Table I.

Each row of ``ROWS`` pairs a number the paper publishes with the same quantity from the
shipped problem files' designs, and the tolerance the tests hold it to; :mod:`synth.report`
reads them (:func:`synth.report.row_from_data` documents the keys).  Plain data: this module
imports nothing of synth.

References
----------
.. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE Transactions on Automation Science and
   Engineering, 2015.
"""

from __future__ import annotations

__all__ = ["ROWS"]


ROWS: list[dict] = [
    {"needs": ["mrc_lowpass"], "source": "seed 001 Sec. III-C", "quantity": "q(z) cutoff (kHz)",
     "paper": 9.1, "synth": {"path": ["mrc_lowpass", "design", "cutoff_hz"], "scale": 1e-3},
     "tolerance": "±10 % (Δp, λ, ω_h unpublished)", "within": ["rel", 0.10]},
    {"needs": ["mrc_lowpass"], "source": "seed 001 eq. (21), beyond",
     "quantity": "general 17-tap zero-phase FIR q cutoff (kHz)", "paper": 9.1,
     "synth": {"path": ["mrc_lowpass", "design", "fir", "cutoff_hz"], "scale": 1e-3},
     "tolerance": ">= the (a z^-1 + b + a z)^i family's best",
     "within": [">=", {"path": ["mrc_lowpass", "design", "cutoff_hz"], "scale": 1e-3}]},
]
for _scan, _vals in {"50": (98.3, 2.7, 2.1), "500": (610.3, 2.8, 2.8),
                     "1000": (660.8, 7.6, 6.2)}.items():
    for _scheme, _p in zip(("PI", "CRC", "MRC"), _vals, strict=True):
        ROWS.append({"needs": ["mrc_lowpass"], "source": "seed 001 Table I",
                     "quantity": f"e_rms {_scheme} at {_scan} Hz (nm)", "paper": _p,
                     "synth": ["mrc_lowpass", "evaluation", "tracking", _scan, _scheme,
                               "e_rms_nm"],
                     "tolerance": "×2 (hardware vs model)", "within": ["factor", 2.0]})
