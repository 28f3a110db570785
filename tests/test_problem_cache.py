"""Per-process re-use of parametrised CVXPY problems (synth.solve.cache).

Invariants: a re-used problem gives the optimum of a fresh one, and a batch of perturbed
plants gives the same designs with re-use on and off (``SYNTH_PROBLEM_REUSE=0``).  The
tolerance 1e-9 (relative) is far inside Clarabel's 1e-8 gap: the compiled data are the same,
only their origin (cached canonicalisation vs a new one) differs.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from synth import load_problem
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
        for k in a:
            # where a flat maximum lies moves as the square root of a value's change:
            # 1e-9 in the design gives ~3e-5 relative in a worst frequency
            rel = 1e-4 if k.endswith("frequency_hz") or k.endswith("/d") else RTOL
            assert a[k] == pytest.approx(b[k], rel=rel, abs=1e-12), (f, k)
