"""vfd at any scan rate: a sweep of ``numpy.geomspace(100, 1587.3, 100)`` (rates whose fs/f has
no short sample period) runs, and each predicted steady-state e_rms (the almost periodic
series of synth.harness.almost_periodic, or the exact periodic steady state where a sample
period of at most 2**22 samples exists) agrees with a long time simulation of the same loop
to 1e-3 relative.

Source of the loop: L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
nanopositioning stages for high-speed scanning using low-pass FIR variable fractional delay
filter", IEEE/ASME Transactions on Mechatronics (Fig. 1, Table I, eq. 27-28), as in
problems/fractional_rc.toml.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from synth import load_problem, synthesize
from synth.harness.steady_state import sample_period
from synth.problem import read_toml
from synth.tasks.vfd.evaluate import evaluate_scan

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "problems" / "fractional_rc.toml"
FS = 50e3
RATES = [float(f) for f in np.geomspace(100, 1587.3, 100)]
RTOL = 1e-3
#: Scan periods the simulation's steady window holds at least, after TRANSIENT periods.
WINDOW, TRANSIENT = 4000, 400


def beat_periods(scan_hz: float, max_den: int = 2000) -> float:
    """The slowest beat between nearly coinciding aliases, in scan periods.

    Where ``f/fs`` is close to ``a/b`` (``b <= max_den``), harmonics whose orders sum to a
    multiple of ``b`` land close together and beat with a period of ``1/|b f/fs - a|``
    samples: a window of whole beats averages them out, a window of a fraction of a beat
    sees part of one (what a finite simulation measures against the infinite-time mean).
    """
    x = scan_hz / FS
    den = np.arange(1, max_den + 1)
    dist = np.abs(den * x - np.round(den * x))
    dist[dist == 0] = np.inf
    return float(x / dist.min())


@pytest.fixture(scope="module")
def designed():
    d = synthesize(load_problem(PAPER), evaluate=False)
    return d.artifacts["setup"], np.asarray(d.values["G"], dtype=float)


def test_the_sweep_runs_at_every_rate():
    """All 100 rates are evaluated from one problem file.  Eleven have a sample period of at
    most 2**22 samples (100 Hz: 500, 1587.3 Hz: 500000, and nine floats within 1e-12 of a
    fraction p/q with p > 1.5e6) and get the exact periodic steady state; the other 89 carry
    the series' record, converged, with a tail bound within 1e-4 of the value."""
    raw = copy.deepcopy(read_toml(PAPER))
    raw["evaluation"].update(scan_hz=RATES, simulate=False)
    rows = synthesize(load_problem(raw)).evaluation["scans"]
    assert [r["scan_hz"] for r in rows] == RATES
    periodic = []
    for r in rows:
        try:
            sample_period(FS, r["scan_hz"])
        except ValueError:
            st = r["steady_state"]
            assert st["kind"] == "almost periodic" and st["converged"]
            for name, row in r["schemes"].items():
                assert 0 <= st["tail_bound_pct"][name] <= 1e-4 * row["e_rms_pct_predicted"]
        else:
            periodic.append(r["scan_hz"])
            assert "steady_state" not in r
    assert len(periodic) == 11 and periodic[0] == RATES[0] and periodic[-1] == RATES[-1]


@pytest.mark.parametrize("index", range(len(RATES)))
def test_prediction_agrees_with_a_long_simulation(designed, index):
    """Every scheme's ``e_rms_pct_predicted`` against the simulated ``e_rms_pct`` over a
    window of at least 4000 periods holding whole beats (:func:`beat_periods`), to 1e-3
    relative (measured worst over the sweep: 2.5e-4)."""
    st, G = designed
    f = RATES[index]
    beat = beat_periods(f)
    window = beat * np.ceil(WINDOW / beat) if beat < 1e5 else float(WINDOW)
    ev = {"range_um": 2.5, "periods": int(np.ceil(window)) + TRANSIENT,
          "steady_periods": window}
    row = evaluate_scan(st, G, f, ev)
    for name, r in row["schemes"].items():
        assert r["e_rms_pct"] == pytest.approx(r["e_rms_pct_predicted"], rel=RTOL), name
