"""Task ``compose`` on a family of measurements (``[plant.measured] files = [...]``).

problems/compose_family.toml: seed 000's stage (eq. 26) measured five times
(problems/data/seed000_family_<k>.csv, make_data.py build_families: gain x 1, 1.1, 1.1, 0.9,
0.9, first resonance x 1, 0.97, 1.03, 0.97, 1.03, 3-std discs).  Every scheme's
``_measured`` checks are evaluated on every member and merged as the vfd and mrc_lowpass
tasks do (synth.harness.certify.merge_members): the worst member's value, the member named.
"""

from __future__ import annotations

import functools
from pathlib import Path

import pytest

from synth import ProblemError, load_problem, synthesize
from synth.problem import read_toml

FAMILY = Path(__file__).resolve().parents[1] / "problems" / "compose_family.toml"
FDFRC = "small_gain[FDFRC (seed 000)@1100Hz]"


def _raw(drop: int | None = None, schemes=None) -> dict:
    raw = read_toml(FAMILY)
    if drop is not None:
        raw["plant"]["measured"]["files"].pop(drop - 1)
    if schemes is not None:
        raw["scheme"] = [s for s in raw["scheme"] if s["name"] in schemes]
    return raw


@functools.cache
def family_design():
    return synthesize(load_problem(FAMILY), evaluate=False)


def test_certified_for_every_member_and_the_worst_named():
    d = family_design()
    assert d.certificate.passed
    c = {x.name: x for x in d.certificate.checks}
    twins = [n for n in c if n.endswith("_measured")]
    # two schemes: FDFRC (small_gain and small_gain_all_d) and the FIR inverse (small_gain)
    assert len(twins) == 3
    for n in twins:
        members = c[n].where["members"]
        assert len(members) == 5 and all(m["passed"] for m in members)
        k = max(range(5), key=lambda i: members[i]["value"])
        assert c[n].where["member_index"] == k + 1
        assert c[n].where["member"].endswith(f"seed000_family_{k + 1}.csv")
        assert c[n].value == members[k]["value"]
        assert c[n].proven is None                     # nothing claimed between measured points
        model = c[n[:-len("_measured")]]
        assert model.proven is True                    # the model check over the continuum
    # measured: member 5 (gain x 0.9, resonance x 1.03) binds eq. (21) of FDFRC (0.8068;
    # member 1, the nominal stage, 0.7604 -- near the model's 0.7601)
    m = c[FDFRC + "_measured"]
    assert m.where["member_index"] == 5
    assert m.value == pytest.approx(0.8068, abs=1e-3)
    assert m.where["members"][0]["value"] == pytest.approx(c[FDFRC].value, abs=2e-3)


def test_removing_the_binding_member_moves_the_check_to_the_next():
    # without member 5 the worst of the remaining four is the binding one: member 4 (0.8041),
    # the value listed for it in the full family; the model check does not move
    full = {x.name: x for x in family_design().certificate.checks}
    listed = full[FDFRC + "_measured"].where["members"]
    d = synthesize(load_problem(_raw(drop=5, schemes=["FDFRC (seed 000)"]), source=str(FAMILY)),
                   evaluate=False)
    c = {x.name: x for x in d.certificate.checks}
    m = c[FDFRC + "_measured"]
    assert len(m.where["members"]) == 4
    assert m.where["member"].endswith("seed000_family_4.csv")
    assert m.value == pytest.approx(listed[3]["value"], rel=1e-12)
    assert m.value < full[FDFRC + "_measured"].value
    assert c[FDFRC].value == pytest.approx(full[FDFRC].value, rel=1e-12)


def test_fit_to_a_family_is_refused_naming_the_key():
    raw = _raw(schemes=["FIRinv(model)+q"])
    raw["scheme"][0]["learning"]["data"] = "measurement"
    with pytest.raises(ProblemError, match=r"scheme\[0\]\.learning\.data.*family of 5"):
        synthesize(load_problem(raw, source=str(FAMILY)), evaluate=False)
