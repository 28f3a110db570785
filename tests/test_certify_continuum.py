"""Certificates over the continuum (synth.certify.continuum.continuum_check).

A resonance placed between two points of the verification grid (8x the design grid,
``synth.certify.grid.DENSITY``): the sampled check passes, the continuum check finds the
true peak (within 1e-6 of a dense reference and of python-control 0.10's ``system_norm(p='inf',
method='scipy')``, an eigenvalue bisection at tol 1e-10) and fails.
"""

from __future__ import annotations

import numpy as np
import pytest

from synth.certify.continuum import continuum_check, product_rise_bound
from synth.certify.grid import check_from_values, verification_grid

FS = 10e3


def _resonance(theta: float, r: float, peak: float):
    """``H(z) = g / ((z - p)(z - conj p))``, ``p = r e^{j theta}``, scaled to ``|H| ~ peak``."""
    den = np.real(np.poly([r * np.exp(1j * theta), r * np.exp(-1j * theta)]))
    g = peak * abs(np.polyval(den, np.exp(1j * theta)))
    return np.array([g]), den


def test_resonance_between_grid_points_is_found_and_fails():
    w = verification_grid(257)                       # 2049 points, spacing pi/2048
    theta = 0.5 * (w[700] + w[701])                  # halfway between two grid points
    num, den = _resonance(theta, 1 - 1e-4, 1.5)      # half-power width ~2e-4 << 1.5e-3

    def fun(om):
        z = np.exp(1j * np.asarray(om, float))
        return np.abs(np.polyval(num, z) / np.polyval(den, z))

    sampled = check_from_values("sg", fun(w), bound=1.0, frequency_hz=w * FS / (2 * np.pi))
    assert sampled.passed and sampled.value < 0.3     # where we looked, all is well
    c = continuum_check("sg", fun, bound=1.0, omega=w, fs_hz=FS, factors=[(num, den)])
    dense = np.linspace(w[700], w[701], 400_001)      # spacing 3.8e-9 rad around the peak
    ref = float(fun(dense).max())
    assert abs(c.value - ref) < 1e-6, (c.value, ref)
    assert c.proven is False and not c.passed
    assert c.grid_value == pytest.approx(sampled.value, rel=0, abs=0)
    assert c.value <= c.grid_value + c.bound_between_points      # the bound holds
    assert c.worst_frequency_hz == pytest.approx(theta * FS / (2 * np.pi), abs=1e-3)
    d = c.to_dict()
    assert d["coverage"] == "continuum" and d["proven"] is False and d["passed"] is False

    control = pytest.importorskip("control")
    # linfnorm needs slycot (not installed); system_norm's 'scipy' method is the
    # eigenvalue bisection of python-control 0.10 (control/sysnorm.py)
    gpeak = control.system_norm(control.tf(num, den, 1.0 / FS), p="inf", tol=1e-10,
                                method="scipy")
    assert abs(c.value - gpeak) < 1e-6, (c.value, gpeak)


def test_smooth_function_is_proven_and_bound_holds_on_a_dense_grid():
    num, den = _resonance(1.0, 0.9, 0.8)              # well damped: the grid resolves it
    w = verification_grid(257)
    fun = lambda om: np.abs(np.polyval(num, np.exp(1j * om)) / np.polyval(den, np.exp(1j * om)))  # noqa: E731
    c = continuum_check("sg", fun, bound=1.0, omega=w, fs_hz=FS, factors=[(num, den)])
    assert c.proven and c.passed
    dense = np.linspace(0, np.pi, 2_000_001)
    assert c.grid_value <= c.value <= fun(dense).max() + 1e-9   # dense spacing 1.6e-6 rad
    # between every pair of neighbours the dense maximum stays under the stated bound
    v = fun(w)
    r = product_rise_bound([(num, den)], w)
    idx = np.searchsorted(w, dense, side="right").clip(1, w.size - 1) - 1
    assert np.all(fun(dense) <= np.maximum(v[idx], v[idx + 1]) + r[idx] + 1e-12)


def test_factors_must_reproduce_the_function():
    w = verification_grid(9)
    with pytest.raises(ValueError, match="factors do not reproduce"):
        continuum_check("x", lambda om: np.ones_like(om), bound=2.0, omega=w, fs_hz=FS,
                        factors=[([2.0], [1.0])])
