"""The paper-vs-synth rows of the README's generated table for this task, as data.

They cover Li et al. [1]_ (docs/references.md): Fig. 6, Table II, and the wideband F(z,d)
beyond it.

Each row of ``ROWS`` pairs a number the paper publishes with the same quantity from the
shipped problem files' designs, and the tolerance the tests hold it to; :mod:`synth.report`
reads them (:func:`synth.report.row_from_data` documents the keys).  Plain data: this module
imports nothing of synth.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Transactions on Mechatronics.
"""

from __future__ import annotations

__all__ = ["ROWS"]


def _scan(stem: str, scan_hz: float, scheme: str, key: str) -> list:
    return [stem, "evaluation", "scans", {"nearest": {"scan_hz": scan_hz}}, "schemes", scheme,
            key]


ROWS: list[dict] = []
for _scheme, _db in (("RC", -22.0), ("LIFRC", -45.0), ("FDFRC", -60.0)):
    ROWS.append({"needs": ["fractional_rc"], "source": "seed 000 Fig. 6",
                 "quantity": f"\\|S\\| {_scheme} at 1100 Hz (dB)", "paper": _db,
                 "synth": _scan("fractional_rc", 1100.0, _scheme, "sensitivity_db"),
                 "tolerance": "±3 dB", "within": ["abs", 3.0]})
_TABLE2 = {1100: (2.241, 0.444, 0.226), 1200: (1.845, 0.522, 0.350), 1300: (2.709, 0.582, 0.328),
           1400: (1.999, 0.722, 0.510), 1500: (2.375, 0.789, 0.536),
           1538.5: (3.585, 0.815, 0.495), 1587.3: (3.754, 0.847, 0.505)}
for _f, _vals in _TABLE2.items():
    for _scheme, _p in zip(("RC", "LIFRC", "FDFRC"), _vals, strict=True):
        ROWS.append({"needs": ["fractional_rc"], "source": "seed 000 Table II",
                     "quantity": f"e_rms {_scheme} at {_f:g} Hz (%)", "paper": _p,
                     "synth": _scan("fractional_rc", _f, _scheme, "e_rms_pct"),
                     "tolerance": "±40 % (hardware vs model)", "within": ["rel", 0.40]})
ROWS.append({"needs": ["fractional_rc", "fractional_rc_wideband"],
             "source": "seed 000 Table II, beyond",
             "quantity": "e_rms FDFRC at 1587.3 Hz, wideband F(z,d), L = 6 (%)", "paper": 0.505,
             "synth": _scan("fractional_rc_wideband", 1587.3, "FDFRC", "e_rms_pct"),
             "tolerance": "below the paper's F(z,d) on the same model",
             "within": ["<", _scan("fractional_rc", 1587.3, "FDFRC", "e_rms_pct")]})
