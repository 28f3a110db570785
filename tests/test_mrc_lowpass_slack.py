"""mrc_lowpass: the FIR search's probes always have an optimum, and what a stopped solve leaves.

Invariants (synth/tasks/mrc_lowpass/slack.py): each probe of the FIR cutoff search is the
largest-slack LP, which has a strict interior for every passband size ``k``, so the search
never rests on a feasibility LP at the edge of feasibility; a probe counts as feasible iff
``t* > SLACK_TOL``.  On problems/mrc_lowpass_frd_family.toml (where the feasibility LP at
``omega_c = 1.947787`` ended in Clarabel's ``user_limit``) the design is optimal and
certified, and its cutoff is the one the bisection defines from the integer ``k`` of the
last feasible probe, that ``k`` confirmed by an independent solve (HiGHS,
tests/slack_reference.py).  A solve that still stops (``max_iter = 1``) is named in the
design's status and message, and ``synth batch`` writes the problem's JSON with it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from slack_reference import reference_slack

import synth
from synth.cli import main
from synth.errors import SynthesisError
from synth.filters.lowpass import family_cutoff
from synth.tasks.mrc_lowpass import design as design_module
from synth.tasks.mrc_lowpass import family, pruned, slack
from synth.tasks.mrc_lowpass.family import family_closed_form
from synth.tasks.mrc_lowpass.fir_search import design_fir
from synth.tasks.mrc_lowpass.slack import SLACK_TOL, SlackLP, decided_feasible, merge_frequencies

ROOT = Path(__file__).resolve().parents[1]
FRD_FAMILY = ROOT / "problems" / "mrc_lowpass_frd_family.toml"
MRC = ROOT / "problems" / "mrc_lowpass.toml"
OMEGA = np.linspace(0.0, np.pi, 201)[1:]


@pytest.mark.parametrize("t, feasible", [
    (1e-3, True), (2 * SLACK_TOL, True),
    (SLACK_TOL, False),        # within the tolerance: refused, on every machine alike
    (0.5 * SLACK_TOL, False), (0.0, False), (-1e-9, False), (-1e-3, False), (None, False),
])
def test_decision_rule(t, feasible):
    assert decided_feasible(t) is feasible


def test_a_probe_without_interior_has_an_optimum():
    """A feasible set of one point (no strict interior: the feasibility LP's hard case) gives
    the slack LP an optimum ``t* = 0``, refused as feasible by the rule."""
    lp = SlackLP(OMEGA, 1, np.pi)  # q = 1 - 4 z sin^2(omega/2); |q(pi)| <= 0 forces z = 1/4
    res, t, h = lp.solve(np.ones(OMEGA.size), -np.ones(OMEGA.size), 0.0, solver="CLARABEL",
                         context="one point")
    assert res.status == "optimal"
    assert t == pytest.approx(0.0, abs=1e-8)   # Clarabel's tolerances
    np.testing.assert_allclose(h, [0.5, 0.25], atol=1e-8)
    assert not decided_feasible(t)


def test_slack_lp_equals_the_reference_across_the_edge():
    bound = 0.95 + 0.6 * np.cos(OMEGA) ** 2
    lim = np.minimum(bound, 1.0)
    lp = SlackLP(OMEGA, 4, 2.5)
    ts = []
    for k in range(140, 165, 3):   # across the cutoff of this bound (k = 151)
        lower = np.where(np.arange(OMEGA.size) < k, 0.707, -lim)
        res, t, _ = lp.solve(lim, lower, 0.5, solver="CLARABEL", context=f"k = {k}")
        ref = reference_slack(OMEGA, lim, lower, 4, omega_h=2.5, lam=0.5)[0]
        assert res.status == "optimal"
        assert t == pytest.approx(ref, abs=1e-7)   # Clarabel's 1e-8 gap tolerance, 10x room
        ts.append(t)
    assert ts == sorted(ts, reverse=True) and ts[0] > 0 > ts[-1]   # monotone in k


def test_merge_frequencies_keeps_the_tightest_bounds():
    w, up, lo = merge_frequencies([2.0, 1.0, 2.0, 1.0], [1.0, 0.5, 0.8, 0.6], [0.1, -1.0, 0.2,
                                                                               -0.5])
    assert w.tolist() == [1.0, 2.0] and up.tolist() == [0.5, 0.8] and lo.tolist() == [-0.5, 0.2]


@pytest.fixture(scope="module")
def frd_family():
    """The frd family's design (no evaluation) and the inputs of its FIR search."""
    seen = {}
    real = design_module.design_fir

    def spy(*args, **kwargs):
        seen["args"], seen["kwargs"] = args, kwargs
        seen["out"] = real(*args, **kwargs)
        return seen["out"]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(design_module, "design_fir", spy)
        design = synth.synthesize(FRD_FAMILY, evaluate=False)
    return design, seen


def test_frd_family_is_optimal_and_certified(frd_family):
    design, seen = frd_family
    v = design.values
    assert design.status == "optimal" and design.message == ""
    assert design.certificate.passed
    assert v["fir"]["status"] == "optimal" and v["solver_notes"] == []
    assert v["fir"]["margin"] > 0 and v["fir"]["slack"] > SLACK_TOL


def test_frd_family_cutoffs_are_the_references(frd_family):
    design, seen = frd_family
    v, fs = design.values, 50e3
    bound, omega, m_half = seen["args"]
    kw = seen["kwargs"]
    # the family's cutoff: the closed-form interval end of its best order (module docstring
    # of family.py), to the LP's 1e-8 tolerance in a (1e-6 relative is ample)
    cf = family_closed_form(bound, omega, v["i"], kw["lam"], kw["omega_h"])
    assert v["cutoff_hz"] == pytest.approx(family_cutoff(cf["a"], v["i"]) * fs / (2 * np.pi),
                                           rel=1e-6)
    # the FIR: the last feasible passband size k on the grid merged per frequency (5 members
    # repeat each of 500 frequencies), confirmed by HiGHS on both sides of the edge
    lim = np.minimum(bound, kw["max_gain"])
    w, lim, base = merge_frequencies(omega, lim, np.maximum(-lim, kw["floor"]))
    wc = seen["out"]["omega_c"]
    k = int(np.searchsorted(w, wc, side="right"))
    assert w.size == 500
    assert w[k - 1] * fs / (2 * np.pi) == pytest.approx(15450.0, rel=1e-12)  # 50 Hz grid
    t = {}
    for kk in (k, k + 1):
        lower = np.where(np.arange(w.size) < kk, np.maximum(kw["gain"], base), base)
        t[kk] = reference_slack(w, lim, lower, m_half, omega_h=kw["omega_h"], lam=kw["lam"])[0]
    # t* = 8.25e-5 at 15450 Hz, -1.34e-5 at 15500 Hz: decided 10x away from the rule
    assert t[k] > 10 * SLACK_TOL and t[k + 1] < -10 * SLACK_TOL, t
    assert v["fir"]["slack"] == pytest.approx(t[k], abs=1e-7)   # Clarabel's 1e-8, 10x room
    # omega_c as the bisection defines it (fir_search.design_fir: [start, first lim < gain],
    # halved while wider than tol, kept when the passband has at most k points): exactly
    a, b = kw["start"], float(w[np.flatnonzero(lim < kw["gain"])[0]])
    while b - a > kw["tol"]:
        mid = 0.5 * (a + b)
        a, b = (mid, b) if np.searchsorted(w, mid, side="right") <= k else (a, mid)
    assert wc == a
    assert v["fir"]["bisection_cutoff_hz"] == pytest.approx(15499.970033315178, rel=1e-9)
    # the taps' own cutoff on the dense grid: in the grid cell the passband ends in
    assert 15450.0 < v["fir"]["cutoff_hz"] < 15500.0


# --- a solve that stops ---------------------------------------------------------------------


def test_fir_search_stopped_by_the_solver_names_the_solve():
    """``max_iter = 1``: every LP stops at Clarabel's iteration limit (``user_limit``)."""
    bound = 0.95 + 0.6 * np.cos(OMEGA) ** 2
    got = design_fir(bound, OMEGA, 4, lam=0.5, omega_h=2.5, gain=0.707, max_gain=1.0,
                     start=0.0, tol=1e-4, solver="CLARABEL", solver_options={"max_iter": 1})
    assert got["status"] == "solver_error" and got["half_taps"] is None
    assert "user_limit" in got["message"] and "mrc_lowpass FIR slack LP" in got["message"]
    actions = [n["action"] for n in got["notes"]]   # in the order they were taken
    assert actions == [
        "nothing proven on the subset: the full LP decided",       # the first probe's subset
        "a first probe: skipped, the bisection decided without it",
        "nothing proven on the subset: the full LP decided",       # the bisection's first
        "the search stopped: no FIR"]
    assert all("user_limit" in n["status"] for n in got["notes"])


def _fir_limited(monkeypatch):
    """Every FIR slack LP (full and subset) solved with ``max_iter = 1``."""
    real = slack.solve

    def limited(prob, **kw):
        return real(prob, **{**kw, "solver_options": {**(kw["solver_options"] or {}),
                                                      "max_iter": 1}})

    monkeypatch.setattr(slack, "solve", limited)
    monkeypatch.setattr(pruned, "solve", limited)


def test_design_with_a_stopped_fir_solve_says_which(monkeypatch):
    _fir_limited(monkeypatch)
    d = synth.synthesize(MRC, evaluate=False)
    assert d.status == "solver_error" and not d.success
    assert d.message.startswith("general FIR: the FIR cutoff search stopped: solver CLARABEL "
                                "returned status 'user_limit' (mrc_lowpass FIR slack LP, ")
    assert d.values["fir"]["taps"] is None and d.values["cutoff_hz"] == pytest.approx(
        9663.36, abs=0.05)   # the family's design stands (test_mrc_lowpass.py)
    assert d.values["solver_notes"][-1]["action"] == "the search stopped: no FIR"


def test_a_stopped_family_lp_raises_naming_it():
    with pytest.raises(SynthesisError, match=r"'user_limit' \(mrc_lowpass family LP"):
        synth.synthesize(MRC, evaluate=False, solver_options={"max_iter": 1})


@pytest.mark.parametrize("where", ["fir", "family"])
def test_batch_writes_the_json_of_a_stopped_solve(monkeypatch, tmp_path, where):
    if where == "fir":
        _fir_limited(monkeypatch)
    else:   # the family LP stops: a SynthesisError out of the design
        real = family.solve

        def limited(prob, **kw):
            return real(prob, **{**kw, "solver_options": {"max_iter": 1}})

        monkeypatch.setattr(family, "solve", limited)
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["batch", str(MRC), "--out", str(out), "--quiet",
                                  "--no-evaluate"])
    assert r.exit_code == 1, r.output   # not certified, not a crash
    d = json.loads((out / "mrc_lowpass.json").read_text())
    assert d["status"] == "solver_error" and d["success"] is False
    assert "'user_limit'" in d["message"]
    assert {"synth_version", "problem", "task", "method", "solver", "objective", "design",
            "evaluation", "evaluated", "solve_seconds"} <= set(d)
    if where == "fir":   # the family's design is there, and certified; no FIR to check
        assert "mrc_lowpass FIR slack LP" in d["message"]
        assert d["design"]["solver_notes"][-1]["action"] == "the search stopped: no FIR"
        assert not any(c["name"].startswith("fir_") for c in d["certificate"]["checks"])
    else:                # nothing designed
        assert "mrc_lowpass family LP (binding rows), i = 1" in d["message"]
        assert d["design"] == {} and d["certificate"]["checks"] == []
        assert not d["certificate"]["passed"]
