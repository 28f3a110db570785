"""Checks proven over the continuum by disc arithmetic (synth.certify.discs,
synth.certify.enclosure), and seed 001's eq. (12) and (18) proven between grid points with it
(synth.tasks.mrc_lowpass.continuum).

The disc operations must enclose (random members of random discs, an invariant); a resonance
placed halfway between two points of the verification grid is found (within 1e-6 of python-
control 0.10's ``system_norm(p='inf', method='scipy')``) and fails although the sampled check
passes; on the shipped seed 001 problems every eq. (12)/(18) check is proven, its continuum
value at or above the grid value and within the stated bound of it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import synth
from synth.certify.discs import Disc, SBlock, ZBlock
from synth.certify.enclosure import enclosure_check
from synth.certify.grid import check_from_values, verification_grid
from synth.tasks.mrc_lowpass import continuum as mc

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
FS = 10e3
RNG = np.random.default_rng(20261216)


def _random_disc(n):
    c = RNG.normal(size=n) + 1j * RNG.normal(size=n)
    return Disc(c, RNG.uniform(0.0, 0.5, n))


def _member(d: Disc):
    """A random point of each disc."""
    u = RNG.uniform(0, 1, d.c.size) ** 0.5 * np.exp(2j * np.pi * RNG.uniform(0, 1, d.c.size))
    return d.c + d.r * u


def _inside(x, d: Disc):
    return np.all(np.abs(x - d.c) <= d.r * (1 + 1e-12) + 1e-12)


@pytest.mark.parametrize("op", ["add", "sub", "mul", "div", "abs", "conj", "pow"])
def test_disc_operations_enclose_their_members(op):
    a, b = _random_disc(4000), _random_disc(4000)
    b = Disc(b.c * 3, b.r)  # most divisors keep 0 outside
    for _ in range(5):
        x, y = _member(a), _member(b)
        got, want = {
            "add": (a + b, x + y), "sub": (a - b, x - y), "mul": (a * b, x * y),
            "div": (a / b, x / y), "abs": (abs(a), np.abs(x)), "conj": (a.conj(), np.conj(x)),
            "pow": (a ** 3, x ** 3)}[op]
        finite = np.isfinite(got.r)
        assert finite.mean() > 0.5
        assert _inside(want[finite], Disc(got.c[finite], got.r[finite]))


def test_zblock_and_sblock_cells_contain_the_function_on_the_cell():
    num, den = np.array([0.3, 0.1]), np.array([1.0, -1.2, 0.6])
    blocks = [ZBlock(num, den, shift=-3), SBlock(np.array([2e-4, 0.1]), np.array([1e-4, 1.0]),
                                                 5e4)]
    a = np.sort(RNG.uniform(0, np.pi, 300))
    b = a + RNG.uniform(0, 0.05, a.size)
    for blk in blocks:
        cells = blk.cells(a, b)
        for t in np.linspace(0, 1, 11):
            assert _inside(blk.values(a + t * (b - a)), cells)


def _resonance(theta: float, r: float, peak: float):
    den = np.real(np.poly([r * np.exp(1j * theta), r * np.exp(-1j * theta)]))
    g = peak * abs(np.polyval(den, np.exp(1j * theta)))
    return np.array([g, 0.0, 0.0]), den


def test_resonance_between_grid_points_is_found_and_fails():
    w = verification_grid(257)                       # 2049 points, spacing pi/2048
    theta = 0.5 * (w[700] + w[701])                  # halfway between two grid points
    num, den = _resonance(theta, 1 - 1e-4, 1.5)      # half-power width ~2e-4 << 1.5e-3
    blk = ZBlock(num, den)
    values = np.abs(blk.values(w))
    sampled = check_from_values("sg", values, bound=1.0, frequency_hz=w * FS / (2 * np.pi))
    assert sampled.passed and sampled.value < 0.3     # where we looked, all is well
    c = enclosure_check("sg", lambda h: abs(h), [blk], bound=1.0, omega=w, fs_hz=FS)
    assert c.proven is False and not c.passed
    assert c.grid_value == sampled.value
    control = pytest.importorskip("control")
    gpeak = control.system_norm(control.tf(num, den, 1.0 / FS), p="inf", tol=1e-10,
                                method="scipy")
    assert abs(c.value - gpeak) < 1e-6, (c.value, gpeak)
    # the refined value already fails: no cell is split (the enclosure of the cell holding
    # the pole pair is unbounded)
    assert c.bound_between_points is None
    # with a bound above the true peak the same check is proven, the peak under the bound
    ok = enclosure_check("sg", lambda h: abs(h), [blk], bound=1.6, omega=w, fs_hz=FS)
    assert ok.proven and ok.passed
    assert ok.value == c.value <= ok.grid_value + ok.bound_between_points < 1.6


def test_band_beyond_the_grid_is_covered():
    # |1/(1 - 0.5 z^-1)| peaks at 2 at DC, which the grid (from 0.1 rad) misses
    blk = ZBlock(np.array([1.0, 0.0]), np.array([1.0, -0.5]))
    w = np.linspace(0.1, np.pi, 200)
    narrow = enclosure_check("g", lambda h: abs(h), [blk], bound=1.99, omega=w, fs_hz=1.0)
    wide = enclosure_check("g", lambda h: abs(h), [blk], bound=1.99, omega=w, fs_hz=1.0,
                           band=(0.0, np.pi))
    assert narrow.proven and wide.proven is False


# --- seed 001 eq. (12) and (18) --------------------------------------------------------------

@pytest.fixture(scope="module")
def mrc():
    d = synth.synthesize(PROBLEMS / "mrc_lowpass.toml", evaluate=False)
    return d, d.artifacts["setup"]


def test_eq18_enclosure_contains_the_sup_over_every_period(mrc):
    # brute force: sup over the phase of z^-N of |Delta_p T| at points inside each cell
    d, st = mrc
    b = mc.blocks(st, d.values["q_taps"], d.values["n_q"])
    order = ["dp", "t0", "s0", "g", "q"]
    a = np.linspace(1e-3, np.pi - 0.01, 400)
    e = a + 0.004
    upper = abs(mc.eq18(*[b[k].cells(a, e) for k in order])).upper
    phi = np.exp(1j * np.linspace(0, 2 * np.pi, 721))[None, :]
    for t in (0.0, 0.37, 1.0):
        om = a + t * (e - a)
        dp, t0, s0, g, q = (b[k].values(om)[:, None] for k in order)
        T = (t0 + g * q * s0 * phi) / (1 + (g - 1) * q * s0 * phi)
        assert np.all(np.abs(dp[:, 0]) * np.abs(T).max(axis=1) <= upper + 1e-12)


@pytest.mark.parametrize("stem", ["mrc_lowpass", "mrc_lowpass_family"])
def test_shipped_mrc_checks_are_proven_within_their_bound(stem, mrc):
    d = mrc[0] if stem == "mrc_lowpass" else synth.synthesize(PROBLEMS / f"{stem}.toml",
                                                              evaluate=False)
    for label in ("", "fir_"):
        for name in ("stability_eq12", "robust_stability_eq18"):
            c = d.certificate[label + name]
            assert c.proven and c.coverage == "continuum"
            assert c.grid_value <= c.value <= c.grid_value + c.bound_between_points < c.bound
    # seed 001 problem: the general FIR's eq. (18) has the smallest margin (1.2e-3, design
    # margin 1e-3 of [lowpass]); refinement moves the grid value by less than 1e-6
    if stem == "mrc_lowpass":
        c = d.certificate["fir_robust_stability_eq18"]
        assert 0 < c.value - c.grid_value < 1e-6 and c.margin > 1e-3
