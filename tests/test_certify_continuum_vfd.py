"""vfd's eq. (21) over the continuum of omega and d (synth.certify.continuum_fd.fd_continuum_check).

Sources: seed 000 eq. (4) (F(z, d)) and eq. (21) (the small-gain condition); the grids are
``synth.filters.farrow.verification_grids`` (8x S_omega, 4x S_d).  Tolerances: the continuum
value is >= the grid value exactly (the refinement keeps the grid maximum) and at most
``grid_value + bound_between_points`` (the stated bound, plus 1e-12 of rounding); the peak
placed between two d points is found within 1e-6 of a dense reference (spacing 1e-6 in d).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from synth import synthesize
from synth.certify.continuum_fd import fd_continuum_check, fd_response
from synth.certify.grid import check_from_values
from synth.tasks.vfd.certify import loop_factor_polynomial

ROOT = Path(__file__).resolve().parents[1]
CHECKS = ("small_gain_FDFRC", "small_gain_LIFRC", "small_gain_RC")


@pytest.mark.parametrize("name, method", [("fractional_rc", "closed_form"),
                                          ("fractional_rc_wideband", "cvxpy"),
                                          ("fractional_rc_measured", "cvxpy")])
def test_shipped_problems_continuum_value_within_bound(name, method):
    d = synthesize(ROOT / "problems" / f"{name}.toml", method=method, evaluate=False)
    for check in CHECKS:
        c = d.certificate[check]
        assert c.coverage == "continuum" and c.proven, (name, check)
        assert c.value >= c.grid_value, (name, check)
        assert c.value <= c.grid_value + c.bound_between_points + 1e-12, (name, check)
        assert c.passed
    st = d.artifacts["setup"]
    w = np.linspace(0, np.pi, 7)
    assert np.allclose(np.abs(np.polyval(loop_factor_polynomial(st), np.exp(1j * w))),
                       st.loop_factor(w), rtol=1e-12, atol=1e-14)


def _peak_in_d(m: int = 10):
    """``F(z, d) = 0.3 + 0.7 (4 d (1 - d))^m``: one tap whose gain peaks at ``d = 0.5``
    (value 1; half width at half maximum ~0.13 for m = 10), as ``G[0, k]`` in powers of d."""
    p = np.polynomial.polynomial.polypow([0.0, 4.0, -4.0], m)
    g = np.zeros((1, p.size))
    g[0] = 0.7 * p
    g[0, 0] += 0.3
    return g


def test_narrow_peak_in_d_between_grid_points_is_caught():
    w = np.linspace(0, np.pi, 33)
    dv = np.linspace(0, 1, 4)                         # d = 0, 1/3, 2/3, 1: the peak between
    G = _peak_in_d()
    fun = lambda om, dd: np.abs(fd_response(G, 0, om, dd))  # noqa: E731
    sampled = check_from_values("max_gain", fun(w, dv), bound=0.9, frequency_hz=w,
                                other_axes={"d": dv})
    dense_d = np.linspace(dv[1], dv[2], 333_334)      # spacing 1e-6
    ref = float(fun([0.0], dense_d).max())
    assert sampled.passed and sampled.value < 0.6     # where we looked, all is well
    assert ref == pytest.approx(1.0, abs=1e-9)
    c = fd_continuum_check("max_gain", G, 0, bound=0.9, omega=w, d=dv, fs_hz=2 * np.pi)
    assert not c.passed and c.proven is False
    assert c.grid_value == sampled.value
    assert abs(c.value - ref) < 1e-6, (c.value, ref)
    assert c.where["d"] == pytest.approx(0.5, abs=1e-3)
    assert c.value <= c.grid_value + c.bound_between_points + 1e-12


def test_cell_bound_holds_on_a_dense_grid():
    rng = np.random.default_rng(0)
    G = rng.normal(size=(6, 4)) / 4
    w, dv = np.linspace(0, np.pi, 65), np.linspace(0, 1, 17)
    factors = [([1.0, -0.5], [1.0, 0.3])]
    c = fd_continuum_check("x", G, -2, bound=100.0, omega=w, d=dv, fs_hz=1.0, factors=factors)
    wd, dd = np.linspace(0, np.pi, 2049), np.linspace(0, 1, 513)
    z = np.exp(1j * wd)
    dense = np.abs(fd_response(G, -2, wd, dd)) * np.abs((z - 0.5) / (z + 0.3))[:, None]
    # the dense grid (spacing 1.5e-3 rad, 2e-3 in d) misses the smooth peak by ~curvature
    # h^2/8 < 1e-5; the refined value lies within that of it
    assert c.grid_value <= c.value <= dense.max() + 1e-5
    assert dense.max() <= c.grid_value + c.bound_between_points


def test_a_value_above_the_bound_is_not_subdivided(monkeypatch):
    """``rc.kc = 1e300`` in fractional_rc.toml made every cell of the small-gain check split
    to the cap at every level (43 s of `synth design`, > 120 s under load): a value attained
    at a point already fails the check, so no subdivision is tried (4.5 s now)."""
    from synth.certify import continuum_fd

    def no_split(*args, **kwargs):
        raise AssertionError("subdivided a check that a point already fails")

    monkeypatch.setattr(continuum_fd, "_subdivide", no_split)
    rng = np.random.default_rng(0)
    G = 1e300 * rng.normal(size=(6, 4))
    w, dv = np.linspace(0, np.pi, 65), np.linspace(0, 1, 17)
    c = fd_continuum_check("x", G, -2, bound=1.0, omega=w, d=dv, fs_hz=1.0)
    assert not c.passed and c.proven is False and c.value > 1e299
    # the unsplit cell bounds still bound every value
    assert c.grid_value <= c.value <= c.grid_value + c.bound_between_points
