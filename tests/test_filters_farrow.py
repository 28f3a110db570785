"""The Farrow (LP FIR variable-fractional-delay) filter and its designs (synth.filters.farrow,
synth.filters.farrow_cvxpy).

Sources: Li, Chen, Aphale, Zhu, the fractional RC paper (docs/references.md): ``F(z, d)`` of
eq. (2-5), the WLS problem of eq. (6-16); the paper's own set-up (problems/fractional_rc.toml)
has the WLS optimum E(G) = 1192.4315199 (docs/tasks/vfd.md).  The small specification SMALL
keeps the solver tests quick.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from synth import ProblemError, load_problem
from synth.filters.farrow import (
    VFDFilterSpec,
    filter_sizes,
    g_closed_form,
    g_paper,
    minimax_error,
    parse_filter,
    verification_grids,
    vfd_response,
    vfd_taps,
    wls_error,
)
from synth.filters.farrow_cvxpy import g_cvxpy
from synth.lti import fir_response
from synth.problem.reader import Reader
from synth.solve import SolverInaccurateWarning

ROOT = Path(__file__).resolve().parents[1]
SMALL = VFDFilterSpec(6, -1, 4, 32, 8, (0.3, 0.9), (100.0, 1.0, 25.0), ("unity", "q", "zero"))
#: Evaluating the same polynomial in two orders of summation: rounding only.
ROUND = 1e-12
#: Clarabel against the closed form on SMALL (well scaled, 30 unknowns): measured 1e-15
#: relative on E(G) and 5e-16 on G; 1e-9 leaves room for other platforms' BLAS.
SOLVER_TOL = 1e-9
#: A bound imposed by the active-set refinement holds on the verification grid to its
#: stopping tolerance (1e-7) plus the solver's feasibility tolerance (1e-8).
BOUND_TOL = 1e-6


def test_response_at_d_is_the_fir_of_its_taps():
    rng = np.random.default_rng(0)
    G = rng.standard_normal((6, 5))
    w = np.linspace(0.0, np.pi, 17)
    d = np.array([0.0, 0.25, 0.5, 0.9])
    resp = vfd_response(G, -2, w, d)
    assert resp.shape == (17, 4)
    for j, dj in enumerate(d):
        np.testing.assert_allclose(resp[:, j], fir_response(vfd_taps(G, dj), w, first_index=-2),
                                   rtol=0, atol=ROUND)


def test_linear_interpolator_delays_by_d():
    # n1 = 0, f_0 = 1 - d, f_1 = d: F = (1 - d) + d z^-1, linear interpolation, exact at
    # omega = 0 and of phase delay ~ d at low frequency
    G = np.array([[1.0, -1.0], [0.0, 1.0]])
    w = np.array([1e-3])
    for d in (0.1, 0.5, 0.8):
        r = vfd_response(G, 0, w, [d])[0, 0]
        assert -np.angle(r) / w[0] == pytest.approx(d, rel=1e-6)


def test_paper_setup_closed_form_optimum():
    spec = load_problem(ROOT / "problems" / "fractional_rc.toml").spec.filter
    G = g_closed_form(spec)
    assert G.shape == (6, 11)
    # docs/tasks/vfd.md: E(G) = 1192.4315199 (the closed form, QR of D + lstsq)
    assert wls_error(G, spec) == pytest.approx(1192.4315199, rel=1e-9)
    # eq. (16) with explicit inverses (cond(D^T D) ~ 4.5e14) is no better
    assert wls_error(g_paper(spec), spec) >= wls_error(G, spec) * (1 - 1e-12)


def test_closed_form_equals_cvxpy():
    ref = g_closed_form(SMALL)
    res = g_cvxpy(SMALL)
    assert res.status == "optimal"
    assert res.objective == pytest.approx(wls_error(ref, SMALL), rel=SOLVER_TOL)
    np.testing.assert_allclose(res.G, ref, rtol=0, atol=SOLVER_TOL)


def test_gain_bound_holds_on_the_verification_grid():
    omv, dv = verification_grids(SMALL)
    free = g_closed_form(SMALL)
    assert np.abs(vfd_response(free, SMALL.n1, omv, dv)).max() > 1.01  # the WLS overshoots
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SolverInaccurateWarning)  # |F| <= 1 is degenerate
        res = g_cvxpy(SMALL, bound=lambda w: np.ones_like(w))
    assert res.G is not None and res.iterations >= 1
    assert np.abs(vfd_response(res.G, SMALL.n1, omv, dv)).max() <= 1.0 + BOUND_TOL
    assert res.objective >= wls_error(free, SMALL)  # a constraint costs WLS error


def test_minimax_beats_wls_on_its_own_objective():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SolverInaccurateWarning)
        res = g_cvxpy(SMALL, objective="minimax")
    free = g_closed_form(SMALL)
    # measured 0.2835 vs 0.5602: the Chebyshev optimum halves the WLS optimum's max error
    assert res.objective <= 0.6 * minimax_error(free, SMALL)
    assert wls_error(free, SMALL) <= wls_error(res.G, SMALL)


def test_unknown_objective_is_refused():
    with pytest.raises(ValueError, match="objective: expected 'wls' or 'minimax'"):
        g_cvxpy(SMALL, objective="l1", bound=lambda w: np.ones_like(w))


def _table(**changes):
    t = {"length": 6, "n1": -1, "K": 10, "s_omega": 100, "s_d": 100,
         "band_edges": [0.32, 0.99], "weights": [1e4, 1.0, 2500.0]}
    return Reader({**t, **changes}, "<dict>", "filter")


def test_parse_filter_defaults_and_errors():
    fs = parse_filter(_table())
    assert fs.desired == ("unity", "q", "zero") and fs.objective == "wls"
    assert fs.max_gain is None and fs.small_gain_margin is None and fs.n2 == 4
    with pytest.raises(ProblemError, match=r"filter\.K: expected K < s_d = 100"):
        parse_filter(_table(K=100))
    with pytest.raises(ProblemError, match=r"filter\.desired: item 1"):
        parse_filter(_table(desired=["unity", "cubic", "zero"]))


def test_filter_sizes_count_the_grids():
    design, verify = filter_sizes(SMALL, prefix="scheme[0].delay")
    assert design.bytes == 33 * 9 * 30 * 8      # (S_omega + 1)(S_d + 1) x L (K + 1) float64
    assert verify.bytes == 4 * 257 * 33 * 16    # four complex 8 S_omega + 1 x 4 S_d + 1 grids
    assert design.key.startswith("scheme[0].delay.")
