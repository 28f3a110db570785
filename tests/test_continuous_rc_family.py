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
"""

from __future__ import annotations

import copy
import functools
from pathlib import Path

import pytest

from synth import load_problem, synthesize
from synth.problem import read_toml
from synth.tasks import get_task
from synth.tasks.contract import recertify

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


def test_one_design_is_certified_for_every_member():
    d = _design()
    assert d.status == "optimal" and d.certificate.passed
    assert len(d.values["designed_on_members"]["members"]) == 5
    checks = _measured(d.certificate)
    assert set(checks) == {"damping_nyquist_measured", "damping_robust_stability_measured",
                           "rc_stability_measured", "rc_robust_stability_measured"}
    for c in checks.values():
        members = c.where["members"]
        assert len(members) == 5 and all(m["margin"] > 0 for m in members), c.name
        worst = min(members, key=lambda m: m["margin"])
        assert c.where["member"] == worst["source"] and c.margin == worst["margin"]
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


def test_a_single_measurement_is_one_member():
    # one file = "...": no family (no designed_on_members), the checks are that member's
    d = synthesize(Path(FILE).parent / "continuous_rc_measured.toml", method="closed_form",
                   evaluate=False)
    assert "designed_on_members" not in d.values
    assert "members" not in _measured(d.certificate)["rc_robust_stability_measured"].where
