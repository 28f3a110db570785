"""Per-thread re-use of parametrised CVXPY problems (synth.solve.cache).

Invariants: a re-used problem gives the optimum of a fresh one; a new item
(``begin_item``, where a batch item starts) re-uses the compiled problem with a fresh solver,
which gives a fresh compile's answer to the last bit, so a batch gives the same designs, bit
for bit, with re-use on and off (``SYNTH_PROBLEM_REUSE=0``) and an item's design does not
depend on the items before it in the process; each thread has its own problems.

Within one item a problem re-solved with new parameters keeps the solver cvxpy updated in
place (Clarabel's ``update`` scales the new data with the equilibration of the first data):
the same optimum to 1e-9 (relative), far inside Clarabel's 1e-8 gap, not bit for bit.
"""

from __future__ import annotations

import json
import re
import threading
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from synth import load_problem
from synth.batch.item import design_one
from synth.cli import main
from synth.filters import farrow_cvxpy
from synth.solve import cache as problem_cache
from synth.tasks.mrc_lowpass.family import FamilyLP
from synth.tasks.mrc_lowpass.fir_search import design_fir

ROOT = Path(__file__).resolve().parents[1]
RTOL = 1e-9


def test_switch(monkeypatch):
    built = []

    def build():
        built.append(1)
        return object()

    key = ("test_switch", 1)
    assert problem_cache.cached(key, build) is problem_cache.cached(key, build)
    monkeypatch.setenv(problem_cache.ENV, "0")
    assert problem_cache.cached(key, build) is not problem_cache.cached(key, build)
    assert len(built) == 3


def test_vfd_wls_reused_equals_fresh():
    spec = load_problem(ROOT / "problems" / "fractional_rc.toml").spec.filter
    with problem_cache.disabled():
        fresh = farrow_cvxpy.g_cvxpy(spec)
    farrow_cvxpy.g_cvxpy(spec)
    again = farrow_cvxpy.g_cvxpy(spec)  # the cached problem, re-solved
    assert again.status == fresh.status == "optimal"
    np.testing.assert_allclose(again.G, fresh.G, rtol=RTOL, atol=0)
    # and both are the closed form's optimum (docs/tasks/vfd.md: E(G) = 1192.4315199)
    assert again.objective == pytest.approx(1192.4315199, rel=1e-9)
    problem_cache.begin_item()
    item = farrow_cvxpy.g_cvxpy(spec)  # the cached problem, a fresh solver
    np.testing.assert_array_equal(item.G, fresh.G)   # bit for bit
    assert item.objective == fresh.objective


def test_mrc_family_lp_and_fir_reused_equal_fresh():
    omega = np.linspace(0.0, np.pi, 201)[1:]
    bound = 0.95 + 0.6 * np.cos(omega) ** 2   # any positive bound shape
    lp1 = FamilyLP.reused(omega, 1.2)
    for i, omega_h in ((1, 1.2), (3, 1.0), (2, 1.4)):   # r, roll-off and omega_h all change
        lp = FamilyLP.reused(omega, omega_h)
        assert lp is lp1
        with problem_cache.disabled():
            fresh = FamilyLP.reused(omega, omega_h)
        a_re = lp.solve(bound, i, 0.7, solver="CLARABEL")[1]
        a_fr = fresh.solve(bound, i, 0.7, solver="CLARABEL")[1]
        assert a_re == pytest.approx(a_fr, rel=RTOL)
        problem_cache.begin_item()   # a new item: the same problem, a fresh solver
        lp = FamilyLP.reused(omega, omega_h)
        assert lp is lp1 and lp.solve(bound, i, 0.7, solver="CLARABEL")[1] == a_fr
    kw = dict(m_half=4, lam=0.7, gain=0.707, max_gain=1.0, start=0.0, tol=1e-4,
              solver="CLARABEL")
    for scale, omega_h in ((1.0, 1.2), (0.9, 1.3)):
        design_fir(bound * scale, omega, omega_h=omega_h, **kw)   # builds / re-uses
        re = design_fir(bound * scale, omega, omega_h=omega_h, **kw)
        with problem_cache.disabled():
            fr = design_fir(bound * scale, omega, omega_h=omega_h, **kw)
        # the design's answer is the bisection's cutoff; the taps are whichever feasible
        # point the last feasibility LP (minimise 0) returned, not unique
        assert re["omega_c"] == fr["omega_c"] and re["solves"] == fr["solves"]


def _perturbed(tmp_path, name, line, values):
    text = (ROOT / "problems" / f"{name}.toml").read_text()
    assert line in text
    src = tmp_path / "p"
    src.mkdir()
    for k, v in enumerate(values):
        (src / f"{name}_{k}.toml").write_text(text.replace(line, f"gain = {v!r}", 1))
    return src


def _batch(src, out, monkeypatch, reuse: str):
    monkeypatch.setenv(problem_cache.ENV, reuse)
    problem_cache.clear()
    r = CliRunner().invoke(main, ["batch", str(src), "--out", str(out), "--quiet",
                                  "--no-evaluate"])
    assert r.exit_code == 0, r.output
    return {f.name: json.loads(f.read_text()) for f in sorted(out.glob("*.json"))}


def _numbers(x, path=""):
    if isinstance(x, dict):
        for k, v in sorted(x.items()):
            if not k.endswith("seconds"):
                yield from _numbers(v, f"{path}/{k}")
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from _numbers(v, f"{path}[{i}]")
    elif isinstance(x, float):
        yield path, x


@pytest.mark.parametrize("name, line, values", [
    ("mrc_lowpass", "gain = 0.0094", [0.0094 * s for s in (0.9, 1.0, 1.1)]),
    ("fractional_rc", "gain = -1.3906e-4", [-1.3906e-4 * s for s in (0.9, 1.0, 1.1)]),
])
def test_batch_of_perturbed_plants_same_with_reuse_on_and_off(tmp_path, monkeypatch, name,
                                                              line, values):
    src = _perturbed(tmp_path, name, line, values)
    on = _batch(src, tmp_path / "on", monkeypatch, "1")
    off = _batch(src, tmp_path / "off", monkeypatch, "0")
    assert on.keys() == off.keys() and len(on) == len(values)
    for f in on:
        assert on[f]["status"] == off[f]["status"] == "optimal"
        a = dict(_numbers({k: on[f][k] for k in ("design", "certificate", "objective")}))
        b = dict(_numbers({k: off[f][k] for k in ("design", "certificate", "objective")}))
        assert a.keys() == b.keys()
        # each item starts its re-used problems with fresh solvers: the numbers of a fresh
        # compile, to the last bit
        assert a == b, f


#: The clocks of a stored design (wall and solver time), the only values that differ between
#: two runs of one design.
CLOCKS = re.compile(r'("(?:solve_seconds|solver_seconds)": )[-+0-9.eE]+')


def _design_json(stem: str) -> str:
    out = design_one(ROOT / "problems" / f"{stem}.toml", "cvxpy", "CLARABEL", False,
                     evaluate=False)
    return CLOCKS.sub(r"\1T", out.files[f"{stem}.json"])


def test_item_does_not_depend_on_the_items_before_it():
    """rigid_body_fdfrc re-uses the Farrow WLS problem rigid_body_closed_loop compiled (the
    same structure key); designed after it, its JSON is the one it has designed first, byte
    for byte (before items started with fresh solvers, its worst frequency moved by 7e-9)."""
    problem_cache.clear()
    alone = _design_json("rigid_body_fdfrc")
    problem_cache.clear()
    _design_json("rigid_body_closed_loop")
    wls = [k for k in problem_cache._STATE.entries if k[0] == "farrow.wls"]
    after = _design_json("rigid_body_fdfrc")
    assert [k for k in problem_cache._STATE.entries if k[0] == "farrow.wls"] == wls  # re-used
    assert len(wls) == 1 and after == alone


def test_each_thread_has_its_own_problems():
    key = ("test_threads", 1)
    mine = problem_cache.cached(key, object)
    theirs = []
    t = threading.Thread(target=lambda: theirs.extend(
        [problem_cache.cached(key, object), problem_cache.cached(key, object)]))
    t.start()
    t.join()
    assert theirs[0] is theirs[1] and theirs[0] is not mine
    assert problem_cache.cached(key, object) is mine


def test_threads_designing_at_once_give_the_serial_answer():
    """Four threads each solve the Farrow WLS of fractional_rc.toml five times, re-used per
    thread: every G is the one a fresh problem gives, bit for bit after an item's start."""
    spec = load_problem(ROOT / "problems" / "fractional_rc.toml").spec.filter
    with problem_cache.disabled():
        ref = farrow_cvxpy.g_cvxpy(spec).G
    results, errors = [], []

    def work():
        try:
            for _ in range(5):
                problem_cache.begin_item()
                results.append(farrow_cvxpy.g_cvxpy(spec).G)
        except Exception as exc:  # noqa: BLE001 -- reported by the assertion below
            errors.append(repr(exc))

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == [] and len(results) == 20
    for g in results:
        np.testing.assert_array_equal(g, ref)
