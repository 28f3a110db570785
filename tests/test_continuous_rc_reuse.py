"""continuous_rc: what is computed once and re-used gives the numbers computed afresh, bit for bit.

Invariants (no tolerance: the fast paths repeat the same floating-point operations):

* the J_C surface (seed 003 eq. 20) of the batched grid (one eigenvalue call for every law's
  poles, the responses a k_i row at a time) equals ``jc_cost`` point by point, ``inf`` where
  the closed loop is unstable;
* the local searches of the continuum certificate evaluate the checked function at one
  point in Python arithmetic: equal to the numpy evaluation of
  :func:`synth.certify.continuum_s.terms_response`;
* an inner J_T solve (eq. 22) on a re-used compiled problem does not depend on what the
  process solved before (``warm_start = False``): a W_T fit repeated after a fit of another
  loop gives the same ``k_T``, ``omega_T``, ``J_T`` and scan.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import numpy as np

from synth.certify.continuum_s import _point_response, _response, _scaled
from synth.lti import butterworth
from synth.problem import load_problem
from synth.tasks.continuous_rc import damping, grids, rcfit, setup
from synth.tasks.continuous_rc.rational import eq14_terms, loop_polynomials

ROOT = Path(__file__).resolve().parents[1] / "problems"


@functools.cache
def _spec():
    # small sizes (what is tested does not depend on them): 200 design points, a 9 x 9 grid
    spec = load_problem(ROOT / "continuous_rc.toml").spec
    return dataclasses.replace(spec, design_points=200, tuning_grid=(9, 9), l2_points=800)


def test_jc_surface_equals_jc_cost_point_by_point():
    s = _spec()
    w = np.linspace(0.0, 2 * np.pi * s.l2_max_hz, s.l2_points)[1:]
    kis = np.linspace(*s.ki_range, 9)
    wcs = 2 * np.pi * np.linspace(*s.cutoff_range_hz, 9)
    surf = damping._JC(s.plant, s.law, s.kp, s.filter_order, w).surface(kis, wcs)
    ref = np.array([[damping.jc_cost(s.plant, s.law, s.kp, k, s.filter_order, c, w)
                     for c in wcs] for k in kis])
    assert np.isinf(ref).any() and np.isfinite(ref).any()   # both sides of eq. (20)'s constraint
    np.testing.assert_array_equal(surf, ref)


def test_point_response_equals_numpy_evaluation():
    s = _spec()
    loop = loop_polynomials(s, 8380.0, 2 * np.pi * 744.0)    # seed 003 Table 2 (PI)
    q = butterworth(6, 2 * np.pi * 2000.0)
    r = rcfit.r_tf(0.45, 2 * np.pi * 560.0, 6, 2 * np.pi * 2000.0)
    terms = eq14_terms(loop, q, r, s.uncertainty.transfer_function())
    w_ref = 2 * np.pi * 70.0
    xt = [[(_scaled(n, w_ref), _scaled(d, w_ref)) for n, d in term] for term in terms]
    x = np.geomspace(1e-4, 1e4, 997)
    for direction in (1j, -1j):                 # the band and the tail's variable
        point = _point_response(xt, direction)
        got = np.array([point(v) for v in x])
        want = np.array([_response(xt, np.array([direction * v]))[0] for v in x])
        np.testing.assert_array_equal(got, want)
    # a vanishing denominator takes numpy's path (inf, as _response gives)
    assert _point_response([[([1.0], [1.0, 0.0])]], 1j)(0.0) == np.inf


def _fit(grid):
    s = _spec()
    return rcfit.fit_wt(grid, omega_T_range_hz=s.omega_T_range_hz, k_T_range=s.k_T_range,
                        omega_T_points=s.omega_T_grid, k_T_points=s.k_T_grid)


def test_inner_solves_do_not_depend_on_the_solves_before():
    st = setup.setup(_spec())
    grid = grids.rc_grid(st.spec, 8380.0, 2 * np.pi * 744.0, st.design_omega_rad_s)
    other = grids.rc_grid(st.spec, 12000.0, 2 * np.pi * 900.0, st.design_omega_rad_s)
    first = _fit(grid)
    _fit(other)                                  # the same compiled problems, other data
    again = _fit(grid)
    assert (again.k_T, again.omega_T_rad_s, again.J_T) == (first.k_T, first.omega_T_rad_s,
                                                           first.J_T)
    np.testing.assert_array_equal(again.J_T_profile, first.J_T_profile)
    np.testing.assert_array_equal(again.k_T_profile, first.k_T_profile)
