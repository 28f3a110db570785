"""Task mrc_lowpass: the closed-loop simulation (seed 001 Sec. IV, Table I, Fig. 11, Fig. 12)."""

from __future__ import annotations

import numpy as np
import pytest
from test_mrc_lowpass import paper_design

from synth.harness import simulate
from synth.harness.metrics import predicted_steady_state_rms
from synth.harness.signals import triangle_from_harmonics, triangle_harmonics
from synth.tasks.mrc_lowpass.evaluate import mrc_loop


@pytest.fixture(scope="module")
def designed():
    return paper_design()  # shared with test_mrc_lowpass: one paper-size design per session


@pytest.mark.parametrize("scheme", ["PI", "CRC", "MRC"])
def test_time_simulation_matches_frequency_prediction(designed, scheme):
    # design notes: the steady error of a triangle is sum_k |S(w_k)|^2 |R_k|^2 / 2 (linear loop,
    # no hysteresis, no noise); 1000 Hz, 150 periods, last 5 measured.  Tolerance 1 %: the
    # remaining transient of MRC's beta = 0.9 memory after the schedule.
    st = designed.artifacts["setup"]
    v = designed.values
    n_per, fs = 50, 50e3
    n = 150 * n_per
    r = triangle_from_harmonics(2.0, 1000.0, fs, 150, 7)
    beta = np.where(np.arange(n) / n_per < 2.5, 0.0, 0.9)
    loop = mrc_loop(st.loop, st.inverse, v["q_taps"], v["n_q"], n_per, scheme, beta)
    e = simulate(loop, r).e[-5 * n_per:]
    h = triangle_harmonics(2.0, 7)
    predicted = predicted_steady_state_rms(loop.sensitivity, h.magnitudes,
                                           omega=h.omega(1000.0, fs))
    assert np.sqrt(np.mean(e**2)) == pytest.approx(predicted, rel=0.01)


def test_table1_ordering(designed):
    t = designed.evaluation["tracking"]
    assert set(t) == {"50", "500", "1000"}
    for scan in t:
        assert set(t[scan]) == {"PI", "CRC", "MRC"}
        # Table I: both RC schemes are an order of magnitude better than PI at every scan rate
        for scheme in ("CRC", "MRC"):
            assert t[scan][scheme]["e_rms_nm"] < 0.1 * t[scan]["PI"]["e_rms_nm"]
            assert t[scan][scheme]["e_max_nm"] < 0.1 * t[scan]["PI"]["e_max_nm"]
    # Table I, 50 Hz under ambient noise: MRC e_rms (2.1 nm) < CRC (2.7 nm), e_max 6.8 < 9.9
    assert t["50"]["MRC"]["e_rms_nm"] < t["50"]["CRC"]["e_rms_nm"]
    assert t["50"]["MRC"]["e_max_nm"] < t["50"]["CRC"]["e_max_nm"]


def test_pi_column_size_matches_table1(designed):
    # Table I PI e_rms: 610.3 nm at 500 Hz, 660.8 nm at 1000 Hz.  The reference amplitude is not
    # published; with the problem file's 1 um the linear loop gives these within 10 %
    # (e_rms ~ |S| times the triangle rms, so the amplitude is the only free scale).
    t = designed.evaluation["tracking"]
    assert t["500"]["PI"]["e_rms_nm"] == pytest.approx(610.3, rel=0.10)
    assert t["1000"]["PI"]["e_rms_nm"] == pytest.approx(660.8, rel=0.10)


def test_nonperiodic_error_fig11(designed):
    # Fig. 11: at 50 Hz MRC's error spectrum lies below CRC's off the harmonics; the mean of
    # |1 - z^-N|^2 is 2 and of |(1 - z^-N)/(1 - 0.9 z^-N)|^2 is 2/1.9, so in the noise band
    # the ratio CRC/MRC approaches sqrt(1.9) = 1.38 where the PI loop passes the noise
    # (tolerance: 0.2 -- the PI sensitivity shapes the 0-800 Hz band unevenly).
    nper = designed.evaluation["nonperiodic_error_rms_nm"]["50"]
    assert nper["CRC"] / nper["MRC"] == pytest.approx(np.sqrt(1.9), abs=0.2)


def test_recovery_after_impulses(designed):
    ev = designed.evaluation
    rec = ev["recovery_periods"]
    assert set(rec) == {"PI", "CRC", "MRC"}
    for scheme in rec:
        assert set(rec[scheme]) == {"input", "output"}
        assert all(isinstance(k, int) and k >= 0 for k in rec[scheme].values())
    # Fig. 12(a): after the input impulse MRC is back at least two periods before CRC
    assert rec["MRC"]["input"] + 2 <= rec["CRC"]["input"]
    # Fig. 12: CRC shows "several large error peaks" after the impulse, MRC does not: the largest
    # per-period e_max after the impulse period is several times smaller with MRC (both kinds)
    peak = ev["recovery_peak_nm"]
    for kind in ("input", "output"):
        assert peak["MRC"][kind] < 0.5 * peak["CRC"][kind]


def test_general_fir_tracks_fast_scans_better(designed):
    # beyond the seed: the FIR (cutoff 17 kHz, q >= q_family below 9.7 kHz) leaves less of the
    # 500 / 1000 Hz harmonics in the error than the seed's family optimum (9.7 kHz)
    fam = designed.evaluation["tracking"]
    fir = designed.evaluation["tracking_fir"]
    for scan in ("500", "1000"):
        assert fir[scan]["MRC"]["e_rms_nm"] < fam[scan]["MRC"]["e_rms_nm"]


def test_hysteresis_operator_width(designed):
    # seed 001 Fig. 8 (open-loop h/H 10-15 % at 1 kHz as we read it): the operator's own
    # loop is 12.5 % (problem file: alpha A = 2, b = 0.707); the model's open-loop y-vs-v loop is
    # wider because eq. (22) lags 34 degrees at 1 kHz -- reported, not matched
    h = designed.evaluation["hysteresis"]
    assert 0.10 <= h["operator_width_ratio"] <= 0.15
    ol = h["open_loop_width_ratio"]
    assert ol["50"] < ol["500"] < ol["1000"]  # Fig. 8: h/H grows with the input frequency


def test_table1_metrics_are_the_last_periods_of_the_traces(designed):
    # seed 001 Table I (seed 000 eq. 27-28 without the range): e_max and e_rms of the recorded
    # error over the last steady_periods periods, recomputed here from the trace
    ev = designed.artifacts["setup"].spec.evaluation
    for scan in ev["scan_hz"]:
        period = int(round(50e3 / scan))
        for scheme in ("PI", "CRC", "MRC"):
            tail = designed.artifacts["traces"][(scan, scheme)][-ev["steady_periods"] * period:]
            got = designed.evaluation["tracking"][f"{scan:g}"][scheme]
            assert got["e_max_nm"] == pytest.approx(np.max(np.abs(tail)) * 1e3, rel=1e-12)
            assert got["e_rms_nm"] == pytest.approx(np.sqrt(np.mean(tail ** 2)) * 1e3, rel=1e-12)
