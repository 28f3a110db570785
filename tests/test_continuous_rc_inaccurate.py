"""continuous_rc: inaccurate inner solves of the omega_T scan that shaped the W_T fit (seed 003
eq. 22) are named in the design's status message.

The solve module's result is patched (``synth.tasks.continuous_rc.rcfit.solve`` and the
restricted solve of :mod:`synth.tasks.continuous_rc.jt_active`, which hands an inaccurate
solve back to the full one): chosen ``omega_T`` get ``optimal_inaccurate`` (the solution
itself is the solver's, accurate), so the test knows exactly which solves were inaccurate.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import numpy as np
import pytest

from synth.problem import load_problem
from synth.tasks.continuous_rc import design, grids, jt_active, rcfit, setup

FILE = Path(__file__).resolve().parents[1] / "problems" / "continuous_rc_measured.toml"


@functools.cache
def _setup():
    # small sizes (the logic under test does not depend on them): 200 design points, a 9 x 9
    # J_C grid
    spec = load_problem(FILE).spec
    return setup.setup(dataclasses.replace(spec, design_points=200, tuning_grid=(9, 9)))


def _grid():
    st = _setup()
    # seed 003 Table 2 (PI): the law fixed, so only the fit runs
    return grids.rc_grid(st.spec, 8380.0, 2 * np.pi * 744.0, st.design_omega_rad_s)


def _fit(grid):
    s = _setup().spec
    return rcfit.fit_wt(grid, omega_T_range_hz=s.omega_T_range_hz, k_T_range=s.k_T_range,
                        omega_T_points=s.omega_T_grid, k_T_points=s.k_T_grid)


def _inaccurate_at(monkeypatch, which):
    """Patch the solve so that the inner solves at the omega_T (Hz, 2 decimals, as in the
    solve's context) for which ``which(hz)`` is true report optimal_inaccurate."""
    real = rcfit.solve

    def patched(problem, **kw):
        res = real(problem, **kw)
        hz = float(kw["context"].rsplit("2 pi ", 1)[1])
        return dataclasses.replace(res, status="optimal_inaccurate") if which(hz) else res

    monkeypatch.setattr(rcfit, "solve", patched)
    monkeypatch.setattr(jt_active, "solve", patched)


def test_an_inaccurate_scan_neighbour_is_reported_a_far_one_is_not(monkeypatch):
    grid = _grid()
    ref = _fit(grid)
    assert ref.inaccurate_near_optimum_rad_s == () and ref.n_inaccurate == 0
    axis = ref.omega_T_axis_rad_s / (2 * np.pi)
    i = int(np.nanargmin(ref.J_T_profile))                       # the coarse scan's best
    right, far = axis[i + 1], axis[0]
    assert abs(far - axis[i]) > 2 * (axis[1] - axis[0])        # not adjacent
    _inaccurate_at(monkeypatch, lambda hz: abs(hz - round(right, 2)) < 1e-9
                   or abs(hz - round(far, 2)) < 1e-9)
    fit = _fit(grid)
    assert fit.n_inaccurate == 2                                 # both counted
    assert fit.status == "optimal"                               # the final solve was fine
    assert fit.omega_T_rad_s == ref.omega_T_rad_s                # the same result
    assert fit.inaccurate_near_optimum_rad_s == (2 * np.pi * right,)   # only the neighbour


def test_the_design_message_names_the_chosen_omega_T(monkeypatch):
    ref = design.design(_setup(), method="cvxpy")
    assert ref.message == "" and ref.values["fit"]["inaccurate_near_optimum_hz"] == []
    chosen = ref.values["omega_T_rad_s"] / (2 * np.pi)
    _inaccurate_at(monkeypatch, lambda hz: abs(hz - round(chosen, 2)) < 1e-9)
    sol = design.design(_setup(), method="cvxpy")
    assert sol.status == "optimal_inaccurate"
    assert sol.values["omega_T_rad_s"] == ref.values["omega_T_rad_s"]
    assert f"omega_T = 2 pi {chosen:.2f} rad/s (the chosen omega_T)" in sol.message
    assert "optimal_inaccurate" in sol.message and "CLARABEL" in sol.message
    assert sol.values["fit"]["inaccurate_near_optimum_hz"] == [pytest.approx(chosen, rel=1e-15)]
