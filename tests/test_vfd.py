"""Task ``vfd`` (seed 000): F(z,d) designs, the four schemes, Table II, certificates.

Reference values come from seed 000 (Li, Chen, Aphale, Zhu; docs/references.md): Fig. 6,
Table II, eq. 16-25; tolerances say why they are that wide.
"""

from __future__ import annotations

import copy
from pathlib import Path

import cvxpy as cp
import numpy as np
import pytest

from synth import ProblemError, load_problem, synthesize
from synth.filters import farrow, farrow_cvxpy, lagrange
from synth.harness import periodic_steady_state, sample_period, small_gain, triangle
from synth.harness.signals import triangle_harmonics
from synth.problem import read_toml
from synth.tasks import get_task
from synth.tasks.runner import export_tables, recertify
from synth.tasks.vfd import schemes
from synth.tasks.vfd.evaluate import evaluate_scan
from synth.tasks.vfd.setup import Setup, filter_spec_with

vfd = get_task("vfd")

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "problems" / "fractional_rc.toml"
WIDE = ROOT / "problems" / "fractional_rc_wideband.toml"
HIGH = [1100.0, 1200.0, 1300.0, 1400.0, 1500.0, 50e3 / 32.5, 50e3 / 31.5]
# Seed 000 Table II, e_rms (%) of PI+RC, PI+LIFRC, PI+FDFRC (hardware measurements).
TABLE2 = {1100.0: (2.241, 0.444, 0.226), 1200.0: (1.845, 0.522, 0.350),
          1300.0: (2.709, 0.582, 0.328), 1400.0: (1.999, 0.722, 0.510),
          1500.0: (2.375, 0.789, 0.536), 50e3 / 32.5: (3.585, 0.815, 0.495),
          50e3 / 31.5: (3.754, 0.847, 0.505)}


@pytest.fixture(scope="module")
def problem():
    return load_problem(PAPER)


@pytest.fixture(scope="module")
def sweep(problem):
    """The paper design simulated over Table II's fractional-N frequencies."""
    return synthesize(problem, scans=HIGH)


def _by_hz(design):
    return {round(s["scan_hz"], 6): s for s in design.evaluation["scans"]}


# -- the WLS problem: one checker, parametrised by solver --------------------------------------

# Tolerance of each solver's objective against closed_form: Clarabel 1e-6 (our acceptance); SCS and
# OSQP are first-order methods with default eps ~1e-4..1e-5 on a problem scaled to O(1).
SOLVERS = [("CLARABEL", 1e-6), ("SCS", 1e-4), ("OSQP", 1e-4)]


@pytest.mark.parametrize("solver, rtol", SOLVERS)
def test_wls_objective_agrees_with_closed_form(problem, solver, rtol):
    if solver not in cp.installed_solvers():
        pytest.skip(f"{solver} not installed")
    fs = problem.spec.filter
    ref = farrow.wls_error(farrow.g_closed_form(fs), fs)
    res = farrow_cvxpy.g_cvxpy(fs, solver=solver)
    assert res.status == "optimal"
    assert abs(res.objective - ref) <= rtol * ref
    if solver == "CLARABEL":
        # Eq. (16) with explicit inverses (cond(D^T D) ~ 4.5e14) is no better than the optimum.
        assert res.objective <= farrow.wls_error(farrow.g_paper(fs), fs) * (1 + 1e-12)


def test_literal_transcription_is_what_fails(problem):
    # docs/design-notes.md, "VFD: the QR-reduced WLS": the literal sum_squares(R - P G D^T)
    # (cond(D^T D) ~ 4.5e14) is ill-posed for Clarabel, which is why the task solves the
    # QR-reduced form.
    R, I, P, Q, D = farrow.wls_matrices(problem.spec.filter)  # noqa: E741
    assert np.linalg.cond(D.T @ D) > 1e14
    g = cp.Variable((P.shape[1], D.shape[1]))
    pr = cp.Problem(cp.Minimize(cp.sum_squares(R - P @ g @ D.T) + cp.sum_squares(I - Q @ g @ D.T)))
    with pytest.raises(cp.error.SolverError):
        pr.solve(solver="CLARABEL")


def test_design_methods_and_json_keys(problem):
    d = synthesize(problem, evaluate=False)
    v = d.to_dict()["design"]
    assert d.status == "optimal" and d.certificate.passed
    assert len(v["G"]) == 6 and all(len(row) == 11 for row in v["G"])  # L x (K + 1)
    assert v["n1"] == -1 and v["max_gain"] > 1.0  # plain WLS does not ensure |F| <= 1
    for method in ("closed_form", "paper"):
        other = synthesize(problem, method=method, evaluate=False)
        assert other.status == "optimal" and other.certificate.passed
        assert other.objective >= d.objective * (1 - 1e-9)
    assert recertify(vfd, problem, v).passed  # `synth check` on the stored values


def test_vfd_invariants(problem):
    G = farrow.g_closed_form(problem.spec.filter)
    d = np.linspace(0, 1, 11)
    # Unity DC gain (A(0) = 1 with weight 1e4): the WLS passband ripple at DC is 0.41 % at
    # d = 0 (measured); 0.5 % bounds it.
    assert np.max(np.abs(farrow.vfd_response(G, -1, [0.0], d) - 1.0)) < 5e-3
    # Phase delay ~ d at low frequency (eq. 1: H = A e^{-j omega d}); 1e-2 sample at 0.05 pi.
    w = 0.05 * np.pi
    delay = -np.angle(farrow.vfd_response(G, -1, [w], d)[0]) / w
    assert np.max(np.abs(delay - d)) < 1e-2
    # Lagrange interpolation (eq. 25) is exact on a cubic.
    for frac in (1.0, 1.3, 1.5):
        taps = lagrange.lagrange_taps(frac)
        assert np.isclose(taps @ (3.0 - np.arange(4)) ** 3, (3.0 - frac) ** 3)


def test_harness_loop_is_eq_19(problem):
    # The Stage chain must give S = S0 (1 - F z^-N) / (1 - F z^-N (1 - kc B_u B_f / beta^2))
    # (seed 000 eq. 19 with eq. 22), to round-off.
    st = Setup(problem.spec)
    G = farrow.g_closed_form(problem.spec.filter)
    w = np.linspace(0.01, 3.1, 400)
    s0 = st.plugin_loop(None).sensitivity(w)
    for name in ("RC", "LIFRC", "FDFRC"):
        f = schemes.scheme_filter(name, 50e3 / 1100, q_taps=problem.spec.q_taps, G=G)
        x = f.response(w) * np.exp(-1j * w * f.delay)
        ref = s0 * (1 - x) / (1 - x * (1 - st.kc * st.h0(w)))
        assert np.allclose(st.plugin_loop(f).sensitivity(w), ref, rtol=1e-8, atol=1e-12)


# -- Fig. 6 and Table II -----------------------------------------------------------------------

@pytest.mark.parametrize("scheme, db", [("RC", -22.0), ("LIFRC", -45.0), ("FDFRC", -60.0)])
def test_fig6_sensitivity_at_1100_hz(sweep, scheme, db):
    # Seed 000 Fig. 6 / Sec. III-B: |S| at the 1100 Hz fundamental (N = 45.45) is -22, -45 and
    # -60 dB; read off a plot, so 3 dB.
    s = _by_hz(sweep)[1100.0]["schemes"][scheme]["sensitivity_db"]
    assert abs(s - db) <= 3.0


def test_table2_ordering_and_values(sweep):
    # Seed 000 Table II: FDFRC < LIFRC < RC at every fractional-N frequency; each within 40 %
    # of the measured value (hardware with hysteresis and noise vs the linear model).
    rows = _by_hz(sweep)
    for f, ref in TABLE2.items():
        sc = rows[round(f, 6)]["schemes"]
        got = [sc[k]["e_rms_pct"] for k in ("RC", "LIFRC", "FDFRC")]
        assert got[2] < got[1] < got[0]
        for g, r in zip(got, ref, strict=True):
            assert abs(g - r) <= 0.4 * r, (f, got, ref)


def test_simulation_agrees_with_prediction(sweep):
    # design notes: steady-state error = sum over harmonics of |S|^2 |R_k|^2.  The ring-buffer
    # simulation over 10 periods agrees within 2 % (exactly for N = 31.5, 32.5: the window is
    # whole periods of the sampled signal; up to 1.9 % otherwise, from the window).
    for row in sweep.evaluation["scans"]:
        for name, v in row["schemes"].items():
            assert abs(v["e_rms_pct"] / v["e_rms_pct_predicted"] - 1) < 0.02, (row["N"], name)


def test_prediction_is_the_sampled_triangle_through_s(problem):
    # N = 8 (6250 Hz at 50 kHz): the sampled triangle [0, .5, 1, .5, 0, -.5, -1, -.5] (range 2)
    # has two lines, 0.853553 and 0.146447 at w0 and 3 w0 (harness triangle_harmonics,
    # period_samples = 8: 8A/(N^2 sin^2(pi k/N))), so the exact steady state of every scheme is
    # sqrt(sum |S|^2 |c_k|^2 / 2) (seed 000 eq. 28); 1e-10: FFT round-off against e_rms ~ 1e-3
    st = vfd.setup(problem.spec)
    G = farrow.g_closed_form(problem.spec.filter)
    ev = {"range_um": 2.0, "periods": 20, "steady_periods": 10}
    row = evaluate_scan(st, G, 6250.0, ev, simulate_time=False)
    c = triangle_harmonics(2.0, 2, period_samples=8).magnitudes
    assert np.allclose(c, [0.853553, 0.146447], atol=1e-6)
    for name, v in row["schemes"].items():
        filt = None if name == "PI" else schemes.scheme_filter(
            name, 8.0, q_taps=problem.spec.q_taps, G=G, lagrange_order=3)
        s = np.abs(st.plugin_loop(filt).sensitivity(2 * np.pi / 8 * np.array([1.0, 3.0])))
        expected = 100 * np.sqrt(np.sum((s * c) ** 2) / 2) / 2.0
        assert v["e_rms_pct_predicted"] == pytest.approx(expected, rel=1e-10), name
        assert v["e_rms_pct"] == v["e_rms_pct_predicted"] and v["e_max_pct"] is None


def test_prediction_is_periodic_steady_state(sweep, problem):
    # The Table II prediction is harness.periodic_steady_state over the whole sample period
    # (1100 Hz: N = 500/11, p = 500 samples, q = 11 periods), S the scheme loop's sensitivity.
    st = sweep.artifacts["setup"]
    p, q = sample_period(50e3, 1100.0)
    assert (p, q) == (500, 11)
    r = triangle(2.5, 1100.0, 50e3, q)
    filt = schemes.scheme_filter("FDFRC", 50e3 / 1100.0, q_taps=problem.spec.q_taps,
                                 G=sweep.values["G"])
    ss = periodic_steady_state(st.plugin_loop(filt).sensitivity, r, fs_hz=50e3, scan_hz=1100.0,
                               range_=2.5)
    got = _by_hz(sweep)[1100.0]["schemes"]["FDFRC"]["e_rms_pct_predicted"]
    # the sweep evaluates the same steady state vectorised (the baseline in its eigenbasis,
    # the rms by Parseval): equal to rounding
    assert got == pytest.approx(ss.e_rms_pct, rel=1e-12)
    # the exact value (the truncated series of the former prediction gave 0.274419)
    assert got == pytest.approx(0.274422, abs=1e-6)


def test_small_gain_is_the_harness_special_case(sweep, problem):
    # Setup.small_gain = |F| |1 - kc z^m C_i T| (eq. 21) is harness.small_gain of the
    # scheme loop; the per-scan small_gain_max of the sweep is its maximum on 801 points.
    st = sweep.artifacts["setup"]
    w = np.linspace(0, np.pi, 801)
    for name in ("RC", "LIFRC", "FDFRC"):
        filt = schemes.scheme_filter(name, 50e3 / 1100.0, q_taps=problem.spec.q_taps,
                                     G=sweep.values["G"])
        np.testing.assert_allclose(st.small_gain(filt, w), small_gain(st.plugin_loop(filt), w),
                                   rtol=0, atol=1e-9)
        assert _by_hz(sweep)[1100.0]["schemes"][name]["small_gain_max"] == \
            float(np.max(st.small_gain(filt, w)))


# -- constrained and beyond-the-paper designs --------------------------------------------------

def test_max_gain_constraint(problem):
    # Theorem 1 assumes |F| <= 1: with max_gain = 1 the bound holds on the verification grid
    # (801 x 401 points) to 1e-6.
    import warnings

    from synth.solve import SolverInaccurateWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SolverInaccurateWarning)
        d = synthesize(problem, max_gain=1.0, evaluate=False)
    # the active-set refinement solves several times: one warning, only if the point it
    # returns is the inaccurate one (the design's status says the same)
    inaccurate = [c for c in caught if issubclass(c.category, SolverInaccurateWarning)]
    assert len(inaccurate) == (d.status == "optimal_inaccurate")
    assert d.values["max_gain"] <= 1.0 + 1e-6
    assert d.certificate.passed and d.certificate["max_gain"].grid_points == 801 * 401
    # the active-set refinement stops at a violation <= tol = 1e-7 on that grid (measured
    # 1 + 1.0e-8); E(G) = 1275.9548 (+7 %, docs/tasks/vfd.md), to 1e-5: Clarabel's duality
    # gap stalls at 5e-6 relative on this degenerate problem (optimal_inaccurate)
    assert d.values["max_gain"] <= 1.0 + 1e-7
    assert d.objective == pytest.approx(1275.9548, rel=1e-5)
    assert d.objective > farrow.wls_error(farrow.g_closed_form(problem.spec.filter),
                                       problem.spec.filter)


def _maybe_inaccurate():
    """|F| <= 1 (|H| = 1 on the passband) and minimax are degenerate: Clarabel may stop at
    optimal_inaccurate; the bound itself is checked on the verification grid."""
    import warnings
    from contextlib import contextmanager

    from synth.solve import SolverInaccurateWarning

    @contextmanager
    def ctx():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SolverInaccurateWarning)
            yield
    return ctx()


def test_beyond_paper_wideband_lowers_error(sweep):
    # Same L = 6 and the paper design's small-gain margin (0.12): passband to 0.40 pi, weight
    # 1e7.  Simulated e_rms at 1587.3 Hz (N = 31.5): measured 0.403 % vs 0.457 % (-12 %).
    f = round(50e3 / 31.5, 6)
    wide = synthesize(WIDE, scans=[50e3 / 31.5])
    assert wide.status == "optimal" and wide.certificate.passed
    assert wide.certificate["small_gain_margin"].value <= 0.88 + 1e-6
    ours = _by_hz(wide)[f]["schemes"]["FDFRC"]["e_rms_pct"]
    paper = _by_hz(sweep)[f]["schemes"]["FDFRC"]["e_rms_pct"]
    assert ours < 0.92 * paper, (ours, paper)


# -- bad input ---------------------------------------------------------------------------------

def _raw(**filter_changes):
    raw = read_toml(PAPER)
    raw = copy.deepcopy(raw)
    raw["filter"].update(filter_changes)
    return raw


@pytest.mark.parametrize("changes, match", [
    ({"K": 100}, r"filter\.K: expected K < s_d = 100"),
    ({"weights": [1.0, 2.0]}, r"filter\.weights: expected 3 numbers"),
    ({"band_edges": [0.5, 0.3]}, r"filter\.band_edges: expected strictly increasing"),
    ({"band_edges": [0.0, 0.99]}, r"filter\.band_edges: expected fractions of pi"),
    ({"desired": ["unity", "cubic", "zero"]}, r"filter\.desired: item 1"),
    ({"objective": "l1"}, r"filter\.objective: expected one of"),
    ({"colour": "red"}, r"filter\.colour: unknown key"),
])
def test_bad_filter_tables(changes, match):
    with pytest.raises(ProblemError, match=match):
        load_problem(_raw(**changes))


def test_scan_without_a_short_sample_period_loads():
    # a rate whose fs/f has no sample period of at most 2**22 samples is a lab's scan rate,
    # not an error: its steady state is the almost periodic one (tests/test_vfd_scan_rates.py)
    raw = copy.deepcopy(read_toml(PAPER))
    raw["evaluation"]["scan_hz"] = [1100.0, 1234.5678901]
    assert load_problem(raw).spec.evaluation["scan_hz"] == [1100.0, 1234.5678901]


@pytest.mark.parametrize("scan, ok", [(6250.0, True), (6500.0, False)])
def test_scan_too_fast_is_refused_at_load_time(tmp_path, scan, ok):
    # The plug-in path needs N~ + n1 >= m (seed 000 Fig. 1, eq. 18; m = 6 here, eq. 18's
    # n_c + r): LIFRC's N~ = floor(N) - 1 with q's one non-causal tap needs N~ >= 7, i.e.
    # floor(50e3/scan) >= 8: 6250 Hz (N = 8) passes, 6500 Hz (N = 7.69) does not.  It is
    # caught when the file is read (vfd's validate hook), so --no-evaluate refuses it too.
    from click.testing import CliRunner

    from synth.cli import main

    text = PAPER.read_text()
    start = text.index("scan_hz = [")
    end = text.index("]", start) + 1
    f = tmp_path / "fast.toml"
    f.write_text(text[:start] + f"scan_hz = [1100.0, {scan!r}]" + text[end:])
    if ok:
        assert load_problem(f).spec.evaluation["scan_hz"] == [1100.0, scan]
        return
    with pytest.raises(ProblemError, match=r"evaluation\.scan_hz: expected scan rates .* got "
                                           r"6500 Hz \(N = 7\.69231\): LIFRC: .*needs N~ >= 7"):
        load_problem(f)
    r = CliRunner().invoke(main, ["design", str(f), "--no-evaluate", "--json"])
    assert r.exit_code == 2 and "evaluation.scan_hz" in r.output, r.output


def test_bad_options(problem):
    with pytest.raises(TypeError, match="unexpected option"):
        synthesize(problem, evaluate=False, wieght=3)
    with pytest.raises(ValueError, match="need method='cvxpy'"):
        synthesize(problem, method="closed_form", max_gain=1.0, evaluate=False)


@pytest.mark.parametrize("options, match", [
    ({"max_gain": 0.0}, r"max_gain: expected a positive number, got 0\.0"),
    ({"max_gain": "1"}, r"max_gain: expected a positive number"),
    ({"small_gain_margin": 1.0}, r"small_gain_margin: expected a number in \[0, 1\)"),
    ({"objective": "l1"}, r"objective: expected one of \('wls', 'minimax'\)"),
    ({"simulate": "yes"}, r"simulate: expected a bool"),
    ({"scans": []}, r"scans: expected a non-empty list"),
    ({"scans": [30e3]}, r"scans: expected .* in \(0, 25000\) Hz"),
    ({"scans": [-1.0]}, r"scans: expected .* in \(0, 25000\) Hz"),
])
def test_setup_validates_options(problem, options, match):
    # every option is checked before a solve, and the message names it
    with pytest.raises(ValueError, match=match):
        vfd.setup(problem.spec, **options)


def test_setup_applies_options(problem):
    st = vfd.setup(problem.spec, max_gain=1.0, objective="minimax", simulate=False,
                   scans=[1100.0])
    assert st.spec.filter.max_gain == 1.0 and st.spec.filter.objective == "minimax"
    assert st.simulate is False and st.scans == (1100.0,)
    base = vfd.setup(problem.spec)
    assert base.spec.filter == problem.spec.filter and base.simulate is None
    # the baseline check comes from contract.baseline_loop: a pole check, no grid
    assert base.baseline_check.name == "baseline_stability"
    assert base.baseline_check.grid_points == 0 and base.baseline_check.passed


def test_certificate_reads_bounds_from_values(problem):
    # `synth check` builds the setup without options: the bounds a constrained design promised
    # come from its stored values.  The WLS design has max |F| = 1.019 (design notes), so a
    # stored bound of 1.1 passes and one of 1.0 fails.
    v = synthesize(problem, evaluate=False).to_dict()["design"]
    plain = recertify(vfd, problem, v)
    assert "max_gain" not in [c.name for c in plain.checks]
    for bound, passed in ((1.1, True), (1.0, False)):
        cert = recertify(vfd, problem, {**v, "max_gain_bound": bound, "small_gain_margin": 0.1})
        assert cert["max_gain"].passed is passed
        assert cert["max_gain"].bound == pytest.approx(bound + 1e-6, rel=1e-15)
        # eq. (21) of the paper design is 0.880 <= 1 - 0.1
        assert cert["small_gain_margin"].passed


def test_certificate_of_a_failed_design(problem):
    # values without G (a failed solve): the checks that do not need G remain
    v = synthesize(problem, evaluate=False).to_dict()["design"]
    cert = vfd.certificate(vfd.setup(problem.spec), {**v, "G": None, "max_gain_bound": 1.0})
    assert [c.name for c in cert.checks] == ["baseline_stability", "small_gain_LIFRC",
                                             "small_gain_RC", "kc_range"]
    assert cert.passed


def test_unstable_baseline_is_a_problem_error():
    raw = read_toml(PAPER)
    raw["controller"]["ki"] = 6e6   # far past the PI loop's stability limit
    with pytest.raises(ProblemError, match="unstable"):
        synthesize(raw, evaluate=False)


def test_plot_and_export(sweep):
    import matplotlib.pyplot as plt

    fig = sweep.plot()
    # Table II panel drawn from the sweep; the certificate checks follow it
    assert len(fig.axes) == 5 and fig.axes[3].lines
    plt.close(fig)
    tables, meta = export_tables(vfd, sweep.to_dict())
    assert tables["G"].shape == (6, 11) and meta["m"] == 6  # eq. (18): m = n_c + r = 6


def test_minimax_beats_wls_on_its_own_objective(problem):
    # Invariant: the weighted Chebyshev optimum has a max error no larger than the WLS
    # optimum's (measured 1.122 vs 1.657), and the WLS optimum a smaller E(G).
    fs = filter_spec_with(problem.spec.filter, objective="minimax")
    with _maybe_inaccurate():
        res = farrow_cvxpy.g_cvxpy(fs, objective="minimax")
    g_ls = farrow.g_closed_form(fs)
    assert res.objective <= farrow.minimax_error(g_ls, fs) * (1 - 0.1)
    # measured 1.1222125 (docs/tasks/vfd.md); 1e-5 as for max_gain (degenerate, see there)
    assert res.objective == pytest.approx(1.1222125, rel=1e-5)
    assert farrow.wls_error(g_ls, fs) <= farrow.wls_error(res.G, fs)
