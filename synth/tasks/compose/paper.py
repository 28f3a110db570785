"""The paper-vs-synth rows of the README's generated table for this task.

They cover the compose task: seed 000 Table II and seed 001 beyond the papers.

:mod:`synth.report` collects ``ROWS`` from every task that has this module; each row pairs
a number the paper publishes with the same quantity from the shipped problem files'
designs, and the tolerance the tests hold it to.
"""

from __future__ import annotations

from ...report import Row, scan_value

__all__ = ["ROWS"]


ROWS: list[Row] = []
_CF = "compose_fractional_fir_inverse"
_CM = "compose_mrc_fractional"
ROWS.append(Row((_CF,), "seed 000 Table II / beyond the paper",
                "FIR inverse + combined F(z,d), e_rms at 1587.3 Hz (%)", 0.505,
                scan_value(_CF, 1587.3, "FIRinv+F(z,d)", "e_rms_pct"),
                "target <= 0.10 % (folded harmonics above fs/2 bound a one-period RC)",
                lambda p, o, _: o <= 0.10))
ROWS.append(Row((_CF,), "beyond the paper", "same, worst combined-loop small gain", None,
                scan_value(_CF, 1587.3, "FIRinv+F(z,d)", "small_gain_max"), "<= 0.95",
                lambda p, o, _: o <= 0.95))
ROWS.append(Row((_CF,), "seed 000 Table II / beyond the paper",
                "FIR inverse + F(z,d), two-period internal model, e_rms at 1587.3 Hz (%)", 0.505,
                scan_value(_CF, 1587.3, "FIRinv+F(z,d), 2 periods", "e_rms_pct"),
                "target <= 0.10 %",
                lambda p, o, _: o <= 0.10))
ROWS.append(Row((_CM,), "seed 001 at 1100 Hz / beyond the paper",
                "MRC with F(z,d) supplying the fractional delay, e_rms (%)", None,
                scan_value(_CM, 1100.0, "MRC+F(z,d)", "e_rms_pct"), "below MRC with N rounded",
                lambda p, o, ds: o < scan_value(_CM, 1100.0, "MRC rounded", "e_rms_pct")(ds)))
