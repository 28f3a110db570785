"""The paper-vs-synth rows of the README's generated table for this task, as data.

They cover the combinations beyond the papers, against Li et al. [1]_ Table II and
C.-X. Li et al. (2015) [2]_.

Each row of ``ROWS`` pairs a number the paper publishes with the same quantity from the
shipped problem files' designs, and the tolerance the tests hold it to; :mod:`synth.report`
reads them (:func:`synth.report.row_from_data` documents the keys).  Plain data: this module
imports nothing of synth.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
.. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
   stage using modified repetitive control", IEEE Transactions on Automation Science and
   Engineering, 2015.
"""

from __future__ import annotations

__all__ = ["ROWS"]


_CF = "compose_fractional_fir_inverse"
_CM = "compose_mrc_fractional"


def _scan(stem: str, scan_hz: float, scheme: str, key: str) -> list:
    return [stem, "evaluation", "scans", {"nearest": {"scan_hz": scan_hz}}, "schemes", scheme,
            key]


ROWS: list[dict] = [
    {"needs": [_CF], "source": "seed 000 Table II / beyond the paper",
     "quantity": "FIR inverse + combined F(z,d), e_rms at 1587.3 Hz (%)", "paper": 0.505,
     "synth": _scan(_CF, 1587.3, "FIRinv+F(z,d)", "e_rms_pct"),
     "tolerance": "target <= 0.10 % (folded harmonics above fs/2 bound a one-period RC)",
     "within": ["<=", 0.10]},
    {"needs": [_CF], "source": "beyond the paper",
     "quantity": "same, worst combined-loop small gain", "paper": None,
     "synth": _scan(_CF, 1587.3, "FIRinv+F(z,d)", "small_gain_max"), "tolerance": "<= 0.95",
     "within": ["<=", 0.95]},
    {"needs": [_CF], "source": "seed 000 Table II / beyond the paper",
     "quantity": "FIR inverse + F(z,d), two-period internal model, e_rms at 1587.3 Hz (%)",
     "paper": 0.505, "synth": _scan(_CF, 1587.3, "FIRinv+F(z,d), 2 periods", "e_rms_pct"),
     "tolerance": "target <= 0.10 %", "within": ["<=", 0.10]},
    {"needs": [_CM], "source": "seed 001 at 1100 Hz / beyond the paper",
     "quantity": "MRC with F(z,d) supplying the fractional delay, e_rms (%)", "paper": None,
     "synth": _scan(_CM, 1100.0, "MRC+F(z,d)", "e_rms_pct"),
     "tolerance": "below MRC with N rounded",
     "within": ["<", _scan(_CM, 1100.0, "MRC rounded", "e_rms_pct")]},
]
