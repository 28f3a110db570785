"""Result objects, certificate grids and export formats (invariants)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from synth.certify.grid import (
    check_from_values,
    refine_count,
    verification_grid,
    verification_grid_log,
)
from synth.export.tables import render
from synth.result import Certificate, Check, Design, to_jsonable


def test_check_margin_and_pass():
    c = Check("small_gain", value=0.93, bound=1.0, worst_frequency_hz=1100.0, grid_points=801)
    assert c.margin == pytest.approx(0.07) and c.passed
    assert not Check("x", value=1.0, bound=1.0, worst_frequency_hz=0.0, grid_points=1).passed
    assert not Check("x", value=np.nan, bound=1.0, worst_frequency_hz=0.0, grid_points=1).passed


def test_certificate_needs_every_check():
    ok = Check("a", 0.5, 1.0, 10.0, 5)
    bad = Check("b", 1.5, 1.0, 20.0, 5)
    assert Certificate([ok]).passed
    assert not Certificate([ok, bad]).passed
    assert not Certificate([]).passed  # an empty certificate proves nothing
    assert Certificate([ok, bad]).worst_margin == pytest.approx(-0.5)
    assert Certificate([ok, bad])["b"] is bad
    d = Certificate([ok, bad]).to_dict()
    assert [c["name"] for c in d["checks"]] == ["a", "b"] and d["passed"] is False
    assert set(d["checks"][0]) >= {"name", "value", "bound", "margin", "worst_frequency_hz",
                                   "grid_points"}
    assert Certificate.from_dict(d).checks == (ok, bad)


def test_design_status_vocabulary():
    with pytest.raises(ValueError, match="status"):
        Design("vfd", "cvxpy", "CLARABEL", "solved", 0.0, 0.0, {}, Certificate(), None)


def test_to_jsonable_round_trips_through_json():
    obj = {"a": np.arange(3.0), "b": np.float32(1.5), "c": [np.nan, 1], "z": 1 + 2j}
    out = json.loads(json.dumps(to_jsonable(obj)))
    assert out == {"a": [0.0, 1.0, 2.0], "b": 1.5, "c": [None, 1], "z": {"re": 1.0, "im": 2.0}}


def test_verification_grid_density():
    # design notes, certificate grids: at least 8x denser in omega than any design grid.
    w = verification_grid(101)
    assert w.size == 801 and np.isclose(np.diff(w).max() * 8, np.pi / 100)
    assert refine_count(101, 4) == 401
    g = verification_grid_log(1.0, 1e4, 100)
    assert g.size == 793 and np.isclose(g[0], 1.0) and np.isclose(g[-1], 1e4)
    with pytest.raises(ValueError, match="n_design"):
        refine_count(1)


def test_check_from_values_finds_the_worst_point():
    f = np.linspace(0, 25e3, 11)
    d = np.linspace(0, 1, 5)
    v = np.zeros((11, 5))
    v[7, 3] = 0.97
    c = check_from_values("sg", v, bound=1.0, frequency_hz=f, other_axes={"d": d})
    assert c.value == 0.97 and c.worst_frequency_hz == f[7] and c.where == {"d": 0.75}
    assert c.grid_points == 55
    v[2, 1] = np.nan  # a NaN anywhere is a failure, reported where it is
    c = check_from_values("sg", v, bound=1.0, frequency_hz=f, other_axes={"d": d})
    assert not c.passed and c.worst_frequency_hz == f[2]
    with pytest.raises(ValueError, match="first axis"):
        check_from_values("sg", v, bound=1.0, frequency_hz=f[:3], other_axes={"d": d})


@pytest.mark.parametrize("fmt", ["json", "csv", "c"])
def test_export_formats_carry_every_coefficient(fmt):
    g = np.arange(12.0).reshape(3, 4) / 7
    text = render({"G": g, "q": [0.25, 0.5, 0.25]}, {"fs_hz": 50e3, "delay": 45}, fmt,
                  title="t")
    if fmt == "json":
        d = json.loads(text)
        np.testing.assert_array_equal(d["tables"]["G"], g)
        assert d["metadata"]["delay"] == 45
    elif fmt == "csv":
        rows = [r for r in text.splitlines() if not r.startswith("#")]
        np.testing.assert_array_equal(np.array([r.split(",") for r in rows[:3]], float), g)
    else:
        # symbols carry the design's prefix so that headers coexist (t_G, T_G_ROWS, T_H)
        assert "static const double t_G[T_G_ROWS][T_G_COLS]" in text
        assert "#define T_G_ROWS 3" in text and "#define T_G_COLS 4" in text
        assert "fs_hz = 50000.0" in text
        assert repr(float(g[2, 3])) in text and text.rstrip().endswith("#endif /* T_H */")


def test_export_rejects_bad_names():
    with pytest.raises(ValueError, match="C identifier"):
        render({"1x": [1.0]}, {}, "c")
    with pytest.raises(ValueError, match="format"):
        render({"x": [1.0]}, {}, "xml")
