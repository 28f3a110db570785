"""The paper-vs-synth rows of the README's generated table for this task.

They cover seed 001 (Li, Gu, Yang, Zhu, IEEE T-ASE 2015): the q(z) cutoff and Table I.

:mod:`synth.report` collects ``ROWS`` from every task that has this module; each row pairs
a number the paper publishes with the same quantity from the shipped problem files'
designs, and the tolerance the tests hold it to.
"""

from __future__ import annotations

from ...report import Row, factor, rel

__all__ = ["ROWS"]


def _mrc(scan, scheme, key):
    return lambda ds: ds["mrc_lowpass"]["evaluation"]["tracking"][scan][scheme][key]


ROWS: list[Row] = []
ROWS.append(Row(("mrc_lowpass",), "seed 001 Sec. III-C", "q(z) cutoff (kHz)", 9.1,
                lambda ds: ds["mrc_lowpass"]["design"]["cutoff_hz"] / 1e3,
                "±10 % (Δp, λ, ω_h unpublished)", rel(0.10)))
ROWS.append(Row(("mrc_lowpass",), "seed 001 eq. (21), beyond",
                "general 17-tap zero-phase FIR q cutoff (kHz)", 9.1,
                lambda ds: ds["mrc_lowpass"]["design"]["fir"]["cutoff_hz"] / 1e3,
                ">= the (a z^-1 + b + a z)^i family's best",
                lambda p, o, ds: o * 1e3 >= ds["mrc_lowpass"]["design"]["cutoff_hz"]))
for _scan, _vals in {"50": (98.3, 2.7, 2.1), "500": (610.3, 2.8, 2.8),
                     "1000": (660.8, 7.6, 6.2)}.items():
    for _scheme, _p in zip(("PI", "CRC", "MRC"), _vals, strict=True):
        ROWS.append(Row(("mrc_lowpass",), "seed 001 Table I", f"e_rms {_scheme} at {_scan} Hz (nm)",
                        _p, _mrc(_scan, _scheme, "e_rms_nm"), "×2 (hardware vs model)",
                        factor(2.0)))
