"""Task ``compose`` on a family of measurements (``[plant.measured] files = [...]``).

problems/compose_family.toml: seed 000's stage (eq. 26) measured five times
(problems/data/seed000_family_<k>.csv, make_data.py build_families: gain x 1, 1.1, 1.1, 0.9,
0.9, first resonance x 1, 0.97, 1.03, 0.97, 1.03, 3-std discs).  Every scheme's
``_measured`` checks are evaluated on every member and merged as the vfd and mrc_lowpass
tasks do (synth.certify.grid.merge_members): the worst member's value, the member named.
Scheme (3) fits seed 004's FIR inverse (Omidbeike et al., eq. 8-11, the joint least squares of
synth/filters/fir_inverse_joint.py) to every member's measured loop at once.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import numpy as np
import pytest

from synth import load_problem, synthesize
from synth.lti import fir_response
from synth.problem import read_toml
from synth.tasks.compose.certify import checks
from synth.tasks.compose.components import learning_filter
from synth.tasks.compose.loops import compose
from synth.tasks.compose.setup import setup

FAMILY = Path(__file__).resolve().parents[1] / "problems" / "compose_family.toml"
FDFRC = "small_gain[FDFRC (seed 000)@1100Hz]"
FIT = "FIRinv(family)+q"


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
    # three schemes: FDFRC (small_gain and small_gain_all_d) and the FIR inverse fitted to the
    # model's loop and to the family's measured loops (small_gain each)
    assert len(twins) == 4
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


def _stacked_lstsq(st, p: int, q: int):
    """Seed 004's joint least squares on every member's measured loop, straight in numpy:
    ``min_a sum_members sum_k |T_k(w) A(w) - e^{-j w q}|^2``, ``T = C G/(1 + C G)`` closed
    on each member's measured ``G`` (``T = 1`` at 0 Hz, the PI integrator), ``A`` causal."""
    rows, rhs, per = [], [], []
    for m in st.members:
        z = np.exp(1j * m.omega)
        with np.errstate(divide="ignore", invalid="ignore"):
            c = 0.1 + 6000.0 / 50e3 / (z - 1.0)                    # C(z) = kp + ki Ts/(z - 1)
            t = np.where(m.omega == 0, 1.0, c * m.H / (1.0 + c * m.H))
        rows.append(t[:, None] * np.exp(-1j * np.outer(m.omega, np.arange(p))))
        rhs.append(np.exp(-1j * m.omega * q))
        per.append((m.omega, t))
    A, b = np.concatenate(rows), np.concatenate(rhs)
    Ar, br = np.vstack([A.real, A.imag]), np.concatenate([b.real, b.imag])
    a = np.linalg.lstsq(Ar, br, rcond=None)[0]
    return a, per


def _objective(per, taps, q):
    return [float(np.sum(np.abs(t * fir_response(taps, w) - np.exp(-1j * w * q)) ** 2))
            for w, t in per]


def test_family_fit_is_the_stacked_least_squares_of_every_member():
    # scheme (3): one FIR (40 taps, lead 16) fitted to the five members' measured loops at
    # once; its objective is the stacked least squares solved directly in numpy (to 1e-9: the
    # objective is flat at the optimum), the sum of the five members' sums of squares
    d = family_design()
    v = next(s for s in d.values["schemes"] if s["name"] == FIT)
    info = v["learning"]["info"]
    taps = np.asarray(v["learning"]["stages"][0][0])
    st = setup(load_problem(FAMILY).spec)
    a, per = _stacked_lstsq(st, 40, 16)
    np.testing.assert_allclose(taps, a, rtol=0, atol=1e-6 * np.max(np.abs(a)))
    members = _objective(per, taps, 16)
    best = sum(_objective(per, a, 16))
    assert sum(members) == pytest.approx(best, rel=1e-9)
    assert len(members) == 5 and min(members) > 0.01 * best       # every member's residual enters
    assert info["fit_points"] == 5 * 501 and info["etfe_points"] == 501
    assert [Path(f).name for f in info["members"]] == [f"seed000_family_{k}.csv"
                                                      for k in range(1, 6)]
    # each member's largest residual |1 - e^{jwq} A T_k|, as the design lists it
    for (w, t), r in zip(per, info["member_residual_max"], strict=True):
        assert np.max(np.abs(1 - np.exp(1j * w * 16) * fir_response(taps, w) * t)) == \
            pytest.approx(r, rel=1e-9)
    # the fit to member 1 alone (the nominal stage) is another filter, worse on the family
    a1, _ = _stacked_lstsq(dataclasses.replace(st, members=st.members[:1]), 40, 16)
    assert sum(_objective(per, a1, 16)) > 1.05 * best


def test_family_fit_is_certified_on_every_member_and_the_worst_named():
    c = {x.name: x for x in family_design().certificate.checks}
    name = f"small_gain[{FIT}@1100Hz]"
    model, m = c[name], c[name + "_measured"]
    assert model.proven is True and model.value == pytest.approx(0.60212, abs=1e-5)
    members = m.where["members"]
    assert len(members) == 5 and all(x["passed"] for x in members)
    # member 5 (gain x 0.9, resonance x 1.03) binds: 0.64616 (member 4 0.64574, member 1
    # 0.60299); the model's fit of scheme (2) gives 0.64253 on the same member -- the
    # least squares over the family is not a minimax over the members
    assert m.where["member_index"] == 5 and m.where["member"].endswith("seed000_family_5.csv")
    assert m.value == pytest.approx(0.64616, abs=1e-5)
    assert [x["value"] for x in members] == pytest.approx(
        [0.60299, 0.60006, 0.59999, 0.64574, 0.64616], abs=1e-5)


def test_fit_without_the_binding_member_worsens_its_check():
    # the FIR fitted to members 1-4 only, certified on all five: member 5 (the binding one)
    # rises from 0.64616 to 0.65494, the model check from 0.60212 to 0.61179
    raw = _raw(schemes=[FIT])
    p = load_problem(raw, source=str(FAMILY))
    st = setup(p.spec)
    sch = p.spec.schemes[0]
    c_all = checks(p.spec.certificate, compose(st, sch, 1100.0,
                                               learning=learning_filter(st, sch)[0]),
                   measured=st.members)
    lf, status = learning_filter(dataclasses.replace(st, members=st.members[:4]), sch)
    assert status == "optimal" and len(lf.info["members"]) == 4
    c_sub = checks(p.spec.certificate, compose(st, sch, 1100.0, learning=lf),
                   measured=st.members)
    full, sub = c_all[1].where["members"][4]["value"], c_sub[1].where["members"][4]["value"]
    assert full == pytest.approx(0.64616, abs=1e-5)
    assert sub == pytest.approx(0.65494, abs=1e-5) and sub > full + 0.008
    assert c_sub[1].where["member_index"] == 5
    assert c_sub[0].value == pytest.approx(0.61179, abs=1e-5)
    assert c_sub[0].value > c_all[0].value
