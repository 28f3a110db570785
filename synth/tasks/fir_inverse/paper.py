"""The paper-vs-synth rows of the README's generated table for this task.

They cover seed 004 (Omidbeike, Eielsen, Yong, Fleming): Fig. 4 and Table I.

:mod:`synth.report` collects ``ROWS`` from every task that has this module; each row pairs
a number the paper publishes with the same quantity from the shipped problem files'
designs, and the tolerance the tests hold it to.
"""

from __future__ import annotations

from ...report import Row, factor

__all__ = ["ROWS"]


ROWS: list[Row] = []
ROWS.append(Row(("mimo_fir_inverse",), "seed 004 Sec. V, Fig. 4",
                "smallest cross-coupling reduction at the first resonance (dB)", 50.0,
                lambda ds: ds["mimo_fir_inverse"]["evaluation"]["cross_coupling_reduction_db"],
                ">= 50 dB (seed: 50-100 dB)", lambda p, o, _: o >= 50.0))
ROWS.append(Row(("mimo_fir_inverse",), "seed 004 Fig. 4", "worst diagonal error in band (dB)",
                None, lambda ds: ds["mimo_fir_inverse"]["evaluation"]["diag_error_db"],
                "<= 1 dB", lambda p, o, _: o <= 1.0))
for _axis, _out, (_ol, _ff) in (("u_z", "z", (4.5, 1.8)), ("u_theta_x", "θ_x", (4.9, 2.8)),
                                ("u_theta_y", "θ_y", (5.5, 3.1))):
    for _kind, _p in (("ol", _ol), ("ff", _ff)):
        ROWS.append(Row(
            ("mimo_fir_inverse",), "seed 004 Table I",
            f"{_out} {'open loop' if _kind == 'ol' else 'feedforward'} e_rms, 20 Hz, "
            "with hysteresis (%)", _p,
            lambda ds, a=_axis, k=_kind: ds["mimo_fir_inverse"]["evaluation"][
                "tracking_hysteresis"][a][f"{k}_e_rms_pct"],
            "×2 (stand-in plant)", factor(2.0)))
