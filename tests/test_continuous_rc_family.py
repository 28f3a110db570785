"""continuous_rc for a family of measurements (``[plant.measured] files = [...]``, seed 003).

Source: problems/continuous_rc_family.toml with problems/data/seed003_family_<k>.csv
(problems/data/make_data.py, ``build_families``: seed 003's stage with gain x {1, 1.1, 1.1,
0.9, 0.9} and its resonance x {1, 0.97, 1.03, 0.97, 1.03}, H1 noise with its std, 3-std
discs).  J_C (eq. 20) is the worst over the model and the members; the J_T fit (eq. 22) has
a constraint per member and measured point, worst over each disc.  Acceptance: one design
certified for all five; designed without the binding member (5: gain x 0.9, resonance
x 1.03, active at ~650 Hz) that member fails and is named.  The closed-form inner method
(the dense k_T search; it agrees with the SOCP to ~1e-4 in k_T on this family) keeps the
suite cheap.

The same five files as a family known only by its data (``[plant] kind = "frd"``, ``files =
[...]``, no model; ``rc.design_points = 501``, the members' points in the band): J_C is the
worst over the members on their measured points, the J_T fit a constraint per member and
point.  Measured: k_i = 8076.5, omega_c = 2 pi 722.4 rad/s, k_T = 0.3599, omega_T = 2 pi
552.6 rad/s, J_T* = 0.93955 (members 4 and 5 tie); the family under its model: 8397.9,
2 pi 745.0, 0.3742, 2 pi 559.6, 0.93518.  The difference is the law's alone: the model's
J_C (eq. 20, uniform 4000-point L2 grid, 240.07) binds in the family under its model,
above every member's (238.1-239.2 on their 501 log points); at that law the data-only fit
gives the family's k_T, omega_T, J_T exactly (the model's 800-point grid binds nowhere).
"""

from __future__ import annotations

import copy
import functools
from pathlib import Path

import pytest

from synth import load_problem, synthesize
from synth.errors import ProblemError
from synth.problem import read_toml
from synth.tasks import get_task
from synth.tasks.continuous_rc.grids import fit_grid
from synth.tasks.continuous_rc.rcfit import fit_wt
from synth.tasks.continuous_rc.setup import setup
from synth.tasks.runner import recertify

FILE = Path(__file__).resolve().parents[1] / "problems" / "continuous_rc_family.toml"


@functools.cache
def _design(without: int | None = None):
    raw = copy.deepcopy(read_toml(FILE))
    if without is not None:
        raw["plant"]["measured"]["files"].pop(without - 1)
    return synthesize(load_problem(raw, source=str(FILE)), method="closed_form",
                      evaluate=False)


def _measured(cert):
    return {c.name: c for c in cert.checks if c.name.endswith("_measured")}


def _every_member_passes(cert):
    """The four ``_measured`` checks, each passed by all five members and reported as the
    worst member's (``where.member`` and its margin)."""
    checks = _measured(cert)
    assert set(checks) == {"damping_nyquist_measured", "damping_robust_stability_measured",
                           "rc_stability_measured", "rc_robust_stability_measured"}
    for c in checks.values():
        members = c.where["members"]
        assert len(members) == 5 and all(m["margin"] > 0 for m in members), c.name
        worst = min(members, key=lambda m: m["margin"])
        assert c.where["member"] == worst["source"] and c.margin == worst["margin"]
    return checks


def test_one_design_is_certified_for_every_member():
    d = _design()
    assert d.status == "optimal" and d.certificate.passed
    assert len(d.values["designed_on_members"]["members"]) == 5
    checks = _every_member_passes(d.certificate)
    rob = checks["rc_robust_stability_measured"]
    # the fit minimises exactly the certified eq. (14) over the discs: J_T* is the worst
    # member's value (members 4 and 5, gain x 0.9, tie: 0.9352)
    assert rob.value == pytest.approx(d.values["J_T"], abs=1e-9)
    assert Path(rob.where["member"]).name in ("seed003_family_4.csv", "seed003_family_5.csv")
    assert 0 < rob.margin < 0.1                                    # 0.0648 on this data
    # the model's checks stay, proven over the continuum
    assert d.certificate["rc_robust_stability"].proven is True


def test_without_the_binding_member_that_member_fails():
    task = get_task("continuous_rc")
    full = load_problem(FILE)
    d5 = _design(without=5)
    assert d5.certificate.passed                       # certified on its four members
    rob = _measured(recertify(task, full, d5.values))["rc_robust_stability_measured"]
    assert not rob.passed
    assert Path(rob.where["member"]).name == "seed003_family_5.csv"
    assert rob.where["members"][4]["margin"] < -5e-3   # -0.0149 on this data
    assert all(m["margin"] > 0 for k, m in enumerate(rob.where["members"]) if k != 4)
    # with member 5 in the design its value is the family's J_T* < 1
    assert _design().values["J_T"] < rob.value


def _data_only(without: int | None = None) -> dict:
    """The five files as ``[plant] kind = "frd"; files = [...]`` (no model)."""
    raw = copy.deepcopy(read_toml(FILE))
    raw["plant"] = raw["plant"].pop("measured")
    raw["rc"]["design_points"] = 501      # at most the 501 measured points in band_hz
    if without is not None:
        raw["plant"]["files"].pop(without - 1)
    return raw


@functools.cache
def _design_data_only(without: int | None = None):
    return synthesize(load_problem(_data_only(without), source=str(FILE)),
                      method="closed_form", evaluate=False)


def test_data_only_family_is_certified_for_every_member():
    d = _design_data_only()
    assert d.status == "optimal" and d.certificate.passed
    on = d.values["designed_on_members"]
    assert len(on["members"]) == 5 and on["points"] == [501] * 5
    # the design grid is the nominal member's points (nearest the mean: member 5)
    assert on["nominal_member"]["index"] == 5
    assert d.values["design_grid_points"] == 501
    assert 0 <= d.values["closed_loop_rhp_count"] < 0.5    # worst member's count: 0.0016
    checks = _every_member_passes(d.certificate)
    assert not any(c.name.endswith("stability") and not c.name.endswith("_measured")
                   for c in d.certificate.checks)        # no model: no model checks
    rob = checks["rc_robust_stability_measured"]
    assert rob.value == pytest.approx(d.values["J_T"], abs=1e-9)   # 0.93955
    assert Path(rob.where["member"]).name == "seed003_family_4.csv"   # ties with 5


def test_data_only_family_against_the_family_under_its_model():
    d, m = _design_data_only(), _design()
    v, w = d.values, m.values
    # end to end (module docstring): J_T within 1 % (0.47 %), omega_T within 2 % (1.2 %),
    # k_T within 5 % (3.8 %): the laws differ (J_C without the model's term)
    assert v["J_T"] == pytest.approx(w["J_T"], rel=1e-2)
    assert v["omega_T_rad_s"] == pytest.approx(w["omega_T_rad_s"], rel=2e-2)
    assert v["k_T"] == pytest.approx(w["k_T"], rel=5e-2)
    assert v["J_C"] < w["J_C"]                  # 238.80 < 240.07: the model's J_C is gone
    # at the family's law the data-only fit is the family's (the members' discs bind)
    st = setup(load_problem(_data_only(), source=str(FILE)).spec)
    s = st.spec
    fit = fit_wt(fit_grid(st, w["k_i"], w["omega_c_rad_s"], st.design_omega_rad_s),
                 omega_T_range_hz=s.omega_T_range_hz, k_T_range=s.k_T_range,
                 omega_T_points=s.omega_T_grid, method="closed_form", k_T_points=s.k_T_grid)
    assert fit.k_T == pytest.approx(w["k_T"], rel=1e-9)
    assert fit.omega_T_rad_s == pytest.approx(w["omega_T_rad_s"], rel=1e-9)
    assert fit.J_T == pytest.approx(w["J_T"], rel=1e-9)


def test_data_only_without_member_5_that_member_fails():
    # member 5 (gain x 0.9, resonance x 1.03) ties with member 4 for the worst value; left
    # out, the design moves (k_T 0.3280) and member 5 fails re-certified on all five
    # (margin -0.0101).  Member 4 left out does not fail (margin +0.0616; k_T 0.3658):
    # member 5 alone still holds the design there.
    task = get_task("continuous_rc")
    full = load_problem(_data_only(), source=str(FILE))
    d5 = _design_data_only(without=5)
    assert d5.certificate.passed
    rob = _measured(recertify(task, full, d5.values))["rc_robust_stability_measured"]
    assert not rob.passed
    assert Path(rob.where["member"]).name == "seed003_family_5.csv"
    assert rob.where["members"][4]["margin"] < -5e-3   # -0.0101 on this data
    assert all(m["margin"] > 0 for k, m in enumerate(rob.where["members"]) if k != 4)


def test_data_only_short_member_is_named():
    raw = _data_only()
    raw["rc"]["design_points"] = 502      # one more than each member's 501 points
    with pytest.raises(ProblemError) as exc:
        load_problem(raw, source=str(FILE))
    assert exc.value.key == "plant.files[0]"
    assert "seed003_family_1.csv: 501 measured frequencies" in str(exc.value)


def test_a_single_measurement_is_one_member():
    # one file = "...": no family (no designed_on_members), the checks are that member's
    d = synthesize(Path(FILE).parent / "continuous_rc_measured.toml", method="closed_form",
                   evaluate=False)
    assert "designed_on_members" not in d.values
    assert "members" not in _measured(d.certificate)["rc_robust_stability_measured"].where


def test_shipped_data_only_family_simulates_on_a_bounded_fit_of_the_nominal_member():
    """problems/continuous_rc_frd_family.toml: the same five files as a data-only family
    with ``[plant.fit] max_order = 4, band_hz = [1, 10000]`` and seed 003's Sec. 5.2
    evaluation: the design equals the data-only family's above (J_T 0.93955), and the
    simulation runs on an s-domain fit of member 5 found back at eq. (3)'s order 2."""
    shipped = FILE.with_name("continuous_rc_frd_family.toml")
    d = synthesize(load_problem(shipped), method="closed_form")
    assert d.status == "optimal" and d.certificate.passed
    assert d.values["J_T"] == pytest.approx(_design_data_only().values["J_T"], rel=1e-9)
    fit = d.evaluation["model_fit"]
    assert fit["fitted_member"]["index"] == 5 and fit["criterion"] == "bic"
    assert fit["order"] == 2                                    # eq. (3): b0/(s^2 + a1 s + a0)
    assert max(c["order"] for c in fit["candidates"]) <= 4      # plant.fit.max_order
    assert 1.0 <= fit["band_hz"][0] and fit["band_hz"][1] <= 10000.0   # plant.fit.band_hz
    row = d.evaluation["tracking"][0]                           # 25 Hz, 27 um (Table 5)
    assert not row["diverged"] and row["rmse_um"] < 0.01 * row["pi_only"]["rmse_um"]
