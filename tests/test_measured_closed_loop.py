"""A measured closed loop: the plant recovered as P = T / (C (1 - T)) with the controller that
ran (synth.measured.closed_loop), and the measured checks of a task on it.

Sources: the stage and PI of L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive
control of nanopositioning stages ... low-pass FIR variable fractional delay filter",
IEEE/ASME T-Mech (eq. 26, Table I), as problems/fractional_rc.toml; T sampled noise-free
from that model loop is the independent data.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from synth import ProblemError, load_problem, synthesize
from synth.lti import DiscreteTF, feedback, pi_controller
from synth.measured import MeasuredResponse
from synth.measured.closed_loop import open_loop_from_closed
from synth.problem import read_toml

ROOT = Path(__file__).resolve().parents[1] / "problems"
FS = 50e3
P0 = DiscreteTF([0.5], [1.0, -0.5], FS)
C0 = pi_controller(0.1, 6000.0, FS)
F = np.linspace(0.0, 20e3, 201)
W = 2 * np.pi * F / FS


def test_noise_free_closed_loop_gives_the_plant():
    """T of the model loop on 201 points: P recovered to 1e-12 on the 200 kept; 0 Hz (the
    PI's pole, T = 1) is dropped and named in the source."""
    t = feedback(P0, C0).frequency_response(W)
    m = open_loop_from_closed(MeasuredResponse(F, t, fs_hz=FS, source="t.csv",
                                               loop="closed"), C0)
    assert m.frequency_hz.size == 200 and m.frequency_hz[0] == F[1]
    np.testing.assert_allclose(m.H, P0.frequency_response(m.omega), rtol=1e-12)
    assert "1 of 201 points dropped" in m.source and ": 0 Hz" in m.source
    assert m.loop == "open" and m.radius is None


def test_disc_maps_exactly_onto_the_stated_disc():
    """Points on the boundary of each T disc land on the boundary of the recovered P disc
    (a Moebius map sends circles to circles), to 1e-10 relative."""
    t = feedback(P0, C0).frequency_response(W[1:])
    r = 0.05 * np.abs(1 - t)
    m = open_loop_from_closed(MeasuredResponse(F[1:], t, r, fs_hz=FS, loop="closed"), C0)
    c = C0.frequency_response(W[1:])
    for phi in np.linspace(0, 2 * np.pi, 7):
        tb = t + r * np.exp(1j * phi)
        pb = tb / (c * (1 - tb))
        np.testing.assert_allclose(np.abs(pb - m.H), m.radius, rtol=1e-10)


def test_points_near_one_are_dropped_and_reported():
    """A disc that holds T = 1 leaves P unbounded there: the point is dropped and named;
    fewer than two points left is a ProblemError."""
    t = feedback(P0, C0).frequency_response(W[1:6])
    r = np.full(5, 1e-3)
    r[2] = 2 * abs(1 - t[2])
    m = open_loop_from_closed(MeasuredResponse(F[1:6], t, r, fs_hz=FS, loop="closed"), C0)
    assert m.frequency_hz.tolist() == [F[1], F[2], F[4], F[5]]
    assert f"{F[3]:g} Hz" in m.source
    with pytest.raises(ProblemError, match="only 1 of 2 points"):
        open_loop_from_closed(MeasuredResponse(F[:2], np.array([1.0, t[0]]), fs_hz=FS,
                                               loop="closed"), C0)


def _vfd(measured: dict):
    raw = copy.deepcopy(read_toml(ROOT / "fractional_rc.toml"))
    raw.pop("evaluation")
    raw["plant"]["measured"] = measured
    return synthesize(load_problem(raw), evaluate=False)


def test_closed_loop_measurement_gives_the_open_loop_checks():
    """vfd with eq. (26) and Table I's PI: the measured checks on T (loop = "closed",
    sampled noise-free from the model loop) equal those on P (the open-loop path) to 1e-6."""
    model = load_problem(ROOT / "fractional_rc.toml").spec.plant
    f = np.linspace(0.0, 24e3, 481)
    w = 2 * np.pi * f / FS
    p = model.frequency_response(w)
    t = feedback(model, pi_controller(0.1, 6000.0, FS)).frequency_response(w)
    open_ = _vfd({"kind": "frd", "f_hz": f.tolist(), "re": p.real.tolist(),
                  "im": p.imag.tolist()})
    closed = _vfd({"kind": "frd", "f_hz": f.tolist(), "re": t.real.tolist(),
                   "im": t.imag.tolist(), "loop": "closed"})
    a = {c.name: c for c in open_.certificate.checks if c.name.endswith("_measured")}
    b = {c.name: c for c in closed.certificate.checks if c.name.endswith("_measured")}
    assert a and a.keys() == b.keys()
    for name in a:
        assert b[name].value == pytest.approx(a[name].value, rel=1e-6, abs=1e-9), name
    assert "closed loop T" in next(iter(b.values())).description
