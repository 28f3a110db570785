"""The paper-vs-synth rows of the README's generated table for this task.

They cover seed 003 (Eielsen, Gravdahl, Leang): Tables 2-5.

:mod:`synth.report` collects ``ROWS`` from every task that has this module; each row pairs
a number the paper publishes with the same quantity from the shipped problem files'
designs, and the tolerance the tests hold it to.
"""

from __future__ import annotations

import math

from ...report import Row, rel

__all__ = ["ROWS"]


def _crc(stem, f_p):
    def rows(ds):
        return [t for t in ds[stem]["evaluation"]["tracking"]
                if t["f_p_hz"] == f_p and t.get("k_T_source", "design") == "design"]
    return rows


ROWS: list[Row] = []
for _stem, _law, _ki, _fc in (("continuous_rc", "PI", 8380.0, 744.0),
                              ("continuous_rc_analog", "I", 11700.0, 495.0)):
    ROWS.append(Row((_stem,), "seed 003 Table 2", f"{_law} law k_i*", _ki,
                    lambda ds, s=_stem: ds[s]["design"]["k_i"], "±1 %", rel(0.01), ".4g"))
    ROWS.append(Row((_stem,), "seed 003 Table 2", f"{_law} law ω_c*/2π (Hz)", _fc,
                    lambda ds, s=_stem: ds[s]["design"]["omega_c_rad_s"] / (2 * math.pi),
                    "±1 %", rel(0.01), ".4g"))
for _stem, _law, _kt, _ft in (("continuous_rc", "PI", 0.41, 580.0),
                              ("continuous_rc_analog", "I", 0.24, 530.0)):
    ROWS.append(Row((_stem,), "seed 003 Table 3", f"{_law} law k_T*", _kt,
                    lambda ds, s=_stem: ds[s]["design"]["k_T"],
                    "none: depends on the seed's unpublished w_G", None))
    ROWS.append(Row((_stem,), "seed 003 Table 3", f"{_law} law ω_T*/2π (Hz)", _ft,
                    lambda ds, s=_stem: ds[s]["design"]["omega_T_rad_s"] / (2 * math.pi),
                    "none: depends on the seed's unpublished w_G", None))
    ROWS.append(Row((_stem,), "seed 003 eq. (22)", f"{_law} law J_T* (< 1 required)", None,
                    lambda ds, s=_stem: ds[s]["design"]["J_T"], "< 1",
                    lambda p, o, _: o < 1.0))
for _f, _d in ((25.0, 307.709), (50.0, 308.076), (100.0, 308.384), (200.0, 308.982),
               (400.0, 309.129)):
    ROWS.append(Row(("continuous_rc",), "seed 003 Table 4", f"δ* at {_f:g} Hz (µs)", _d,
                    lambda ds, f=_f: 1e6 * next(x["delta_s"] for x in
                                                ds["continuous_rc"]["design"]["delta_s"]
                                                if x["f_p_hz"] == f),
                    "±1.5 %", rel(0.015), ".6g"))
ROWS.append(Row(("continuous_rc",), "seed 003 Table 5", "RC relative RMSE at 25 Hz, 27 µm (%)",
                0.013, lambda ds: _crc("continuous_rc", 25.0)(ds)[0]["rmse_rel_pct"],
                "< 0.1 %", lambda p, o, _: o < 0.1))
for _f, _p, _need in ((25.0, 12 / 0.013, 100.0), (200.0, 110 / 0.55, 10.0)):
    ROWS.append(Row(("continuous_rc",), "seed 003 Table 5",
                    f"RMSE improvement of RC over PI alone at {_f:g} Hz (×)", _p,
                    lambda ds, f=_f: _crc("continuous_rc", f)(ds)[0]["rmse_improvement"],
                    f">= {_need:g}×", lambda p, o, _, n=_need: o >= n))
