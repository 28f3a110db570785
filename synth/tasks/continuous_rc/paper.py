"""The paper-vs-synth rows of the README's generated table for this task, as data.

They cover Eielsen et al. [1]_: Tables 2-5.

Each row of ``ROWS`` pairs a number the paper publishes with the same quantity from the
shipped problem files' designs, and the tolerance the tests hold it to; :mod:`synth.report`
reads them (:func:`synth.report.row_from_data` documents the keys).  Plain data: this module
imports nothing of synth.

References
----------
.. [1] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning" (docs/references.md).
"""

from __future__ import annotations

__all__ = ["ROWS"]


_TO_HZ = 0.15915494309189535  # 1 / (2 pi): rad/s to Hz


def _tracking(f_p: float, key: str) -> list:
    """``key`` of the designed law's tracking run at ``f_p`` (not the problem file's k_T)."""
    return ["continuous_rc", "evaluation", "tracking", {"f_p_hz": f_p, "k_T_source": "design"},
            key]


ROWS: list[dict] = []
for _stem, _law, _ki, _fc in (("continuous_rc", "PI", 8380.0, 744.0),
                              ("continuous_rc_analog", "I", 11700.0, 495.0)):
    ROWS.append({"needs": [_stem], "source": "seed 003 Table 2", "quantity": f"{_law} law k_i*",
                 "paper": _ki, "synth": [_stem, "design", "k_i"], "tolerance": "±1 %",
                 "within": ["rel", 0.01], "fmt": ".4g"})
    ROWS.append({"needs": [_stem], "source": "seed 003 Table 2",
                 "quantity": f"{_law} law ω_c*/2π (Hz)", "paper": _fc,
                 "synth": {"path": [_stem, "design", "omega_c_rad_s"], "scale": _TO_HZ},
                 "tolerance": "±1 %", "within": ["rel", 0.01], "fmt": ".4g"})
for _stem, _law, _kt, _ft in (("continuous_rc", "PI", 0.41, 580.0),
                              ("continuous_rc_analog", "I", 0.24, 530.0)):
    ROWS.append({"needs": [_stem], "source": "seed 003 Table 3", "quantity": f"{_law} law k_T*",
                 "paper": _kt, "synth": [_stem, "design", "k_T"],
                 "tolerance": "none: depends on the seed's unpublished w_G", "within": None})
    ROWS.append({"needs": [_stem], "source": "seed 003 Table 3",
                 "quantity": f"{_law} law ω_T*/2π (Hz)", "paper": _ft,
                 "synth": {"path": [_stem, "design", "omega_T_rad_s"], "scale": _TO_HZ},
                 "tolerance": "none: depends on the seed's unpublished w_G", "within": None})
    ROWS.append({"needs": [_stem], "source": "seed 003 eq. (22)",
                 "quantity": f"{_law} law J_T* (< 1 required)", "paper": None,
                 "synth": [_stem, "design", "J_T"], "tolerance": "< 1", "within": ["<", 1.0]})
for _f, _d in ((25.0, 307.709), (50.0, 308.076), (100.0, 308.384), (200.0, 308.982),
               (400.0, 309.129)):
    ROWS.append({"needs": ["continuous_rc"], "source": "seed 003 Table 4",
                 "quantity": f"δ* at {_f:g} Hz (µs)", "paper": _d,
                 "synth": {"path": ["continuous_rc", "design", "delta_s", {"f_p_hz": _f},
                                    "delta_s"], "scale": 1e6},
                 "tolerance": "±1.5 %", "within": ["rel", 0.015], "fmt": ".6g"})
ROWS.append({"needs": ["continuous_rc"], "source": "seed 003 Table 5",
             "quantity": "RC relative RMSE at 25 Hz, 27 µm (%)", "paper": 0.013,
             "synth": _tracking(25.0, "rmse_rel_pct"), "tolerance": "< 0.1 %",
             "within": ["<", 0.1]})
for _f, _p, _need in ((25.0, 12 / 0.013, 100.0), (200.0, 110 / 0.55, 10.0)):
    ROWS.append({"needs": ["continuous_rc"], "source": "seed 003 Table 5",
                 "quantity": f"RMSE improvement of RC over PI alone at {_f:g} Hz (×)",
                 "paper": _p, "synth": _tracking(_f, "rmse_improvement"),
                 "tolerance": f">= {_need:g}×", "within": [">=", _need]})
