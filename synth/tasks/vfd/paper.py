"""The paper-vs-synth rows of the README's generated table for this task.

They cover seed 000 (Li, Chen, Aphale, Zhu; docs/references.md): Fig. 6, Table II, and the
wideband F(z,d) beyond it.

:mod:`synth.report` collects ``ROWS`` from every task that has this module; each row pairs
a number the paper publishes with the same quantity from the shipped problem files'
designs, and the tolerance the tests hold it to.
"""

from __future__ import annotations

from ...report import Row, absol, rel, scan_value

__all__ = ["ROWS"]


ROWS: list[Row] = []
for _scheme, _db in (("RC", -22.0), ("LIFRC", -45.0), ("FDFRC", -60.0)):
    ROWS.append(Row(("fractional_rc",), "seed 000 Fig. 6", f"\\|S\\| {_scheme} at 1100 Hz (dB)",
                    _db, scan_value("fractional_rc", 1100.0, _scheme, "sensitivity_db"), "±3 dB",
                    absol(3.0)))
_TABLE2 = {1100: (2.241, 0.444, 0.226), 1200: (1.845, 0.522, 0.350), 1300: (2.709, 0.582, 0.328),
           1400: (1.999, 0.722, 0.510), 1500: (2.375, 0.789, 0.536),
           1538.5: (3.585, 0.815, 0.495), 1587.3: (3.754, 0.847, 0.505)}
for _f, _vals in _TABLE2.items():
    for _scheme, _p in zip(("RC", "LIFRC", "FDFRC"), _vals, strict=True):
        ROWS.append(Row(("fractional_rc",), "seed 000 Table II",
                        f"e_rms {_scheme} at {_f:g} Hz (%)", _p,
                        scan_value("fractional_rc", _f, _scheme, "e_rms_pct"),
                        "±40 % (hardware vs model)", rel(0.40)))
ROWS.append(Row(
    ("fractional_rc", "fractional_rc_wideband"), "seed 000 Table II, beyond",
    "e_rms FDFRC at 1587.3 Hz, wideband F(z,d), L = 6 (%)", 0.505,
    scan_value("fractional_rc_wideband", 1587.3, "FDFRC", "e_rms_pct"),
    "below the paper's F(z,d) on the same model",
    lambda p, o, ds: o < scan_value("fractional_rc", 1587.3, "FDFRC", "e_rms_pct")(ds)))
