"""``[plant.fit]``: the rational fit of a plant known only by its data, set from the file.

A stage known only by its data gets a rational model fitted where a design needs
polynomials (:func:`synth.plant.design_model` -> :func:`synth.measured.fit.fit_model`);
``[plant.fit]`` (:func:`synth.problem.sections.parse_fit`) pins or bounds that fit: order, delay,
band, weights, tolerance.  Reference numbers: problems/mrc_lowpass_frd_family.toml, whose
selected fit of member 1 is of order 4 with one sample of delay (the structure of seed 001
eq. 22; tests/test_measurement_family.py asserts it).
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from synth import load_problem, synthesize
from synth.errors import ProblemError
from synth.lti import DiscreteTF
from synth.measured import MeasuredResponse
from synth.plant import design_model
from synth.problem import read_toml

ROOT = Path(__file__).resolve().parents[1]
FRD = ROOT / "problems" / "mrc_lowpass_frd_family.toml"
CONT = ROOT / "problems" / "continuous_rc_frd.toml"


def _with_fit(path: Path, fit, table=("plant",)):
    raw = copy.deepcopy(read_toml(path))
    t = raw
    for name in table:
        t = t[name]
    t["fit"] = fit
    return load_problem(raw, source=str(path))


def _design(problem):
    return synthesize(problem, evaluate=False, fir=False)


def test_a_pinned_fit_gives_the_selected_fit_and_design_without_the_search():
    selected = _design(load_problem(FRD))
    pinned_problem = _with_fit(FRD, {"order": 4, "delay": 1})
    assert pinned_problem.spec.plant.fit_options == {"order": 4, "delay": 1}
    assert pinned_problem.digest != load_problem(FRD).digest  # the table is problem content
    pinned = _design(pinned_problem)
    a, b = selected.values["model_fit"], pinned.values["model_fit"]
    assert (a["order"], a["delay"]) == (b["order"], b["delay"]) == (4, 1)
    assert a["criterion"] == "bic" and b["criterion"] == "given"
    # the search fitted 21 (order, delay) structures; the pinned fit one
    assert len(b["candidates"]) == 1 < len(a["candidates"])
    for k in ("max", "rms"):
        assert b["fit_error"][k] == pytest.approx(a["fit_error"][k], rel=1e-9, abs=0)
    assert np.allclose(b["den"], a["den"], rtol=1e-9, atol=0)
    assert np.allclose(b["num"], a["num"], rtol=1e-9, atol=0)
    assert pinned.certificate.passed
    assert pinned.values["cutoff_hz"] == pytest.approx(selected.values["cutoff_hz"], rel=1e-9)
    for ca, cb in zip(selected.certificate.checks, pinned.certificate.checks, strict=True):
        assert ca.name == cb.name
        assert cb.value == pytest.approx(ca.value, rel=1e-9, abs=1e-12)
        assert cb.margin == pytest.approx(ca.margin, rel=1e-9, abs=1e-12)


def test_band_hz_restricts_the_fit_to_the_points_in_the_band():
    # 0.9 fs/2 = 22.5 kHz: the points above it (50 Hz apart, 0..25 kHz) are left out
    d = _design(_with_fit(FRD, {"band_hz": [0.0, 22500.0], "order": 4, "delay": 1}))
    fit = d.values["model_fit"]
    lo, hi = fit["band_hz"]
    assert 0.0 <= lo and hi <= 22500.0
    assert fit["points"] == 451  # 0, 50, ..., 22500 Hz of member 1's 501
    assert (fit["order"], fit["delay"], fit["criterion"]) == (4, 1, "given")
    assert d.certificate.passed  # certified on every member's data, whatever was fitted


def test_design_model_arguments_win_over_the_plants_fit_options():
    g = DiscreteTF([0.2, 0.1], [1.0, -0.9, 0.5, 0.0], 1000.0)  # z^-1 (0.2 z + 0.1) / (...)
    f = np.linspace(0.0, 500.0, 101)
    m = MeasuredResponse(f, g.frequency_response(2 * np.pi * f / 1000.0), fs_hz=1000.0,
                         fit_options={"order": 1, "delay": 1, "band_hz": (0.0, 250.0)})
    _, info = design_model(m, needed_for="a ZPETC inverse")
    assert (info["order"], info["criterion"], info["band_hz"]) == (1, "given", [0.0, 250.0])
    _, info = design_model(m, needed_for="a ZPETC inverse", order=2)
    # order from the caller, delay and band from the plant: the plant's own structure back
    assert (info["order"], info["delay"], info["band_hz"]) == (2, 1, [0.0, 250.0])
    assert info["fit_error"]["max"] < 1e-9
    _, info = design_model(m, needed_for="a ZPETC inverse", order=2, band_hz=None)
    assert info["points"] == 101


def test_a_single_measurement_carries_its_fit_options():
    p = _with_fit(CONT, {"order": 2, "tol": 1e-2, "weight": "uniform"})
    assert p.spec.plant.fit_options == {"order": 2, "tol": 1e-2, "weight": "uniform"}
    _, info = design_model(p.spec.plant, needed_for="the time simulation")
    assert (info["order"], info["criterion"], info["tol"]) == (2, "given", 1e-2)


@pytest.mark.parametrize("fit, key, message", [
    ({"order": 0}, "plant.fit.order", "expected an integer >= 1, got 0"),
    ({"order": 2.5}, "plant.fit.order", "expected an integer, got the number 2.5"),
    ({"max_order": 41}, "plant.fit.max_order", "expected an integer <= 40, got 41"),
    ({"order": 4, "max_order": 8}, "plant.fit.max_order", "order .* or max_order"),
    ({"delay": 0}, "plant.fit.delay", ">= 1 for a strictly proper fit"),
    ({"max_delay": -1}, "plant.fit.max_delay", ">= 0, got -1"),
    ({"band_hz": [20000.0, 100.0]}, "plant.fit.band_hz", "lo < hi, got \\[20000, 100\\]"),
    ({"band_hz": [30000.0, 40000.0]}, "plant.fit.band_hz",
     "overlapping the measured band 0 .. 25000 Hz of .*seed001_family_1.csv, got "
     "\\[30000, 40000\\]"),
    ({"band_hz": [100.0, 120.0], "order": 4}, "plant.fit.band_hz",
     "at least 5 measured points .* got 1"),
    ({"band_hz": [-1.0, 100.0]}, "plant.fit.band_hz", "non-negative"),
    ({"tol": 0.0}, "plant.fit.tol", "positive"),
    ({"weight": "foo"}, "plant.fit.weight", "one of 'relative', 'uniform', got 'foo'"),
    ({"strictly_proper": 1}, "plant.fit.strictly_proper", "true or false"),
    ({"orders": 4}, "plant.fit.orders", "unknown key \\(allowed here: band_hz, delay"),
    (4, "plant.fit", "expected a table"),
])
def test_bad_fit_values_name_the_key(fit, key, message):
    with pytest.raises(ProblemError, match=message) as exc:
        _with_fit(FRD, fit)
    assert exc.value.key == key


def test_a_delay_is_refused_for_continuous_data():
    with pytest.raises(ProblemError, match="without a delay") as exc:
        _with_fit(CONT, {"delay": 1})
    assert exc.value.key == "plant.fit.delay"


@pytest.mark.parametrize("problem, table, key, message", [
    ("mrc_lowpass.toml", ("plant",), "plant.fit", "model plant .*nothing is fitted"),
    ("mrc_lowpass_measured.toml", ("plant",), "plant.fit", "model plant .*nothing is fitted"),
    ("mrc_lowpass_measured.toml", ("plant", "measured"), "plant.measured.fit",
     "nothing is fitted to this measurement"),
    ("mrc_lowpass_family.toml", ("plant", "measured"), "plant.measured.fit",
     "nothing is fitted to this measurement"),
    ("mimo_fir_inverse_measured.toml", ("plant",), "plant.fit",
     "nothing is fitted to this measurement"),  # fir_inverse designs from the data directly
])
def test_a_fit_table_where_nothing_is_fitted_is_refused(problem, table, key, message):
    with pytest.raises(ProblemError, match=message) as exc:
        _with_fit(ROOT / "problems" / problem, {"order": 4}, table)
    assert exc.value.key == key
