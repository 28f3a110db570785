"""Task ``compose`` on measured stages: the ``<check>_measured`` twins of every
scheme's small-gain checks, and seed 004's FIR inverse fitted to the measured loop.

Sources: the small-gain function of the combined loop (synth/harness/small_gain.py; seed 000
eq. 21, seed 001 eq. 12), seed 004's FIR inverse (Omidbeike et al., eq. 4-11), the data of
problems/data/ (problems/data/make_data.py: seed 000's model with 11 significant digits, and
the measured-style set with a zeta = 0.01 mode at 19 kHz, a 0.35-sample delay and H1 noise).
"""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import pytest

from synth import ProblemError, load_problem, synthesize
from synth.problem import read_toml

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "problems" / "data"
MEASURED = ROOT / "problems" / "compose_measured.toml"
FRACTIONAL = ROOT / "problems" / "compose_fractional_fir_inverse.toml"


def _checks(design):
    return {c.name: c for c in design.certificate.checks}


def test_every_scheme_has_measured_checks_and_the_mode_fails_the_model_inverse():
    # problems/compose_measured.toml: (1) the FIR inverse of the model's loop is certified on
    # the model (0.61 at 19.7 kHz) and fails on the data at the unmodelled mode (1.44 near
    # 19.1 kHz; the mode is at 19 kHz); (2) the same FIR fitted to the loop closed on the
    # measurement passes on the data (0.92) and on the model (0.996).
    d = synthesize(load_problem(MEASURED), evaluate=False)
    c = _checks(d)
    m1, d1 = c["small_gain[FIRinv(model)@1000Hz]"], c["small_gain[FIRinv(model)@1000Hz]_measured"]
    assert m1.passed and not d1.passed
    assert 18900.0 <= d1.worst_frequency_hz <= 19300.0
    assert d1.where["measured_largest_gap_hz"] == 12.5
    assert d1.where["measured_band_hi_hz"] == 25e3
    assert "nothing claimed between the measured points" in d1.description
    m2 = c["small_gain[FIRinv(measured)@1000Hz]"]
    d2 = c["small_gain[FIRinv(measured)@1000Hz]_measured"]
    assert m2.passed and d2.passed
    # the fit to the measurement uses its 2001 points: the verification grid is 8x that
    assert m2.grid_points == 8 * 2000 + 1
    assert d.values["schemes"][1]["learning"]["info"]["etfe_points"] == 2001
    # the model checks over the continuum: (2) is 0.4 % below the limit on a 16001-point grid
    # and still proven (grid 0.995942, refined 0.995942, between-points bound 0.0021);
    # the measured twins stay sampled (nothing is claimed between measured points)
    for m in (m1, m2):
        assert m.proven is True
        assert m.grid_value <= m.value <= m.grid_value + m.bound_between_points < 1.0
    assert d1.proven is None and d2.proven is None


def test_cli_exits_1_naming_the_measured_check_and_frequency():
    proc = subprocess.run([sys.executable, "-m", "synth.cli", "design", str(MEASURED)],
                          capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    line = next(ln for ln in proc.stdout.splitlines()
                if "small_gain[FIRinv(model)@1000Hz]_measured" in ln)
    assert "FAILED" in line and "worst at 19125.0 Hz" in line


def test_noise_free_measured_checks_equal_the_model():
    # FDFRC (seed 000) of compose_fractional_fir_inverse.toml with seed000_model.csv beside
    # the model: every _measured value (2000 measured points) equals the model check (8193
    # verification points) within 1e-3 (the acceptance tolerance; the maxima of these
    # smooth functions on the two grids differ by ~1e-5).
    raw = read_toml(FRACTIONAL)
    raw.pop("evaluation", None)
    raw["scheme"] = [s for s in raw["scheme"] if s["name"] == "FDFRC (seed 000)"]
    raw["plant"]["measured"] = {"kind": "frd", "file": str(DATA / "seed000_model.csv")}
    d = synthesize(load_problem(raw), evaluate=False)
    c = _checks(d)
    twins = [n for n in c if n.endswith("_measured")]
    assert len(twins) == 2
    for name in twins:
        assert c[name].value == pytest.approx(c[name[:-len("_measured")]].value, abs=1e-3)


def test_fit_to_measurement_needs_a_measured_stage():
    raw = copy.deepcopy(read_toml(MEASURED))
    raw["plant"].pop("measured")
    with pytest.raises(ProblemError, match=r"learning\.data"):
        synthesize(load_problem(raw), evaluate=False)
