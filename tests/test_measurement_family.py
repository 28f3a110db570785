"""One design for a family of measurements (``[plant.measured] files = [...]``).

Sources: the five measurements of seed 000's and seed 001's stage in problems/data/
(problems/data/make_data.py, ``build_families``: the model with gain x {1, 1.1, 1.1, 0.9,
0.9} and its first resonance x {1, 0.97, 1.03, 0.97, 1.03}, H1 noise with its std); seed 001
eq. (12), (18), (21) (mrc_lowpass: the bounds are per frequency, so a constraint per member
keeps the LPs); seed 000 eq. (21) (vfd: ``|F| (1 - kc z^m C_i T)`` with margin, per member).
The acceptance lines: one design certified for all five members; designing without one
member's constraint makes that member fail (its margin < 0, named as the worst member).
"""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from synth import load_problem, synthesize
from synth.certify.grid import merge_members
from synth.errors import ProblemError
from synth.plant import MeasuredFamily, measurement_of, measurements_of
from synth.problem import read_toml
from synth.result import Check
from synth.tasks import get_task
from synth.tasks.runner import recertify

ROOT = Path(__file__).resolve().parents[1]
MRC = ROOT / "problems" / "mrc_lowpass_family.toml"
VFD = ROOT / "problems" / "fractional_rc_family.toml"
FIR = ROOT / "problems" / "mimo_fir_inverse_family.toml"
FRD = ROOT / "problems" / "mrc_lowpass_frd_family.toml"


def _measured(cert):
    return {c.name: c for c in cert.checks if c.name.endswith("_measured")}


def _without(path: Path, member: int):
    """The problem of ``path`` without family member ``member`` (from 1)."""
    raw = read_toml(path)
    raw = copy.deepcopy(raw)
    table = raw["plant"].get("measured", raw["plant"])  # under a model, or the plant itself
    table["files"].pop(member - 1)
    return load_problem(raw, source=str(path))


def test_files_parse_into_a_family_and_a_single_measurement_is_refused():
    p = load_problem(MRC)
    members = measurements_of(p.spec.plant)
    assert [Path(m.source).name for m in members] == [f"seed001_family_{k}.csv"
                                                      for k in range(1, 6)]
    assert all(len(m) == 501 and m.radius is not None for m in members)
    # sigmas = 3 is shared: radius = 3 std (std of member 1, row 0 = 1.1606e-4 is rounded)
    assert members[0].radius[0] == pytest.approx(3 * 1.1606e-4, rel=1e-12)
    with pytest.raises(ProblemError, match="plant.measured.files"):
        measurement_of(p.spec.plant)
    # every file is digested (a batch re-designs when one member changes)
    assert [key for key, _, _ in p.data_files] == [f"plant.measured.files[{k}].file"
                                                   for k in range(5)]


@pytest.mark.parametrize("change, message", [
    ({"file": "data/seed001_family_1.csv"}, "files = \\[...\\] only"),
    ({"files": []}, "non-empty list"),
    ({"files": ["data/seed001_family_1.csv"] * 2}, "distinct"),
    ({"files": ["data/no_such.csv"]}, "no such data file"),
])
def test_bad_families_name_the_key(change, message):
    raw = read_toml(MRC)
    raw["plant"]["measured"].update(change)
    with pytest.raises(ProblemError, match=message):
        load_problem(raw, source=str(MRC))


def test_a_family_known_only_by_its_data_designs_one_filter_for_all_five():
    """problems/mrc_lowpass_frd_family.toml: the five seed001_family files of
    problems/mrc_lowpass_family.toml and no model ([plant] kind = "frd", files)."""
    p = load_problem(FRD)
    plant = p.spec.plant
    assert isinstance(plant, MeasuredFamily) and plant.model is None
    assert [Path(m.source).name for m in measurements_of(plant)] == [
        f"seed001_family_{k}.csv" for k in range(1, 6)]
    assert p.spec.bounds_from == "measured"
    assert [key for key, _, _ in p.data_files] == [f"plant.files[{k}].file" for k in range(5)]
    with pytest.raises(ProblemError, match="family of 5") as exc:
        measurement_of(plant)
    assert exc.value.key == "plant.files"
    d = synthesize(p, evaluate=False, fir=False)
    assert d.success and d.certificate.passed
    checks = _measured(d.certificate)
    for name in ("stability_eq12_measured", "robust_stability_eq18_measured"):
        members = checks[name].where["members"]
        assert len(members) == 5 and all(m["margin"] > 0 for m in members)
        assert checks[name].margin == pytest.approx(min(m["margin"] for m in members), abs=0)
    rob = checks["robust_stability_eq18_measured"]
    # as under the model: member 3 (gain x 1.1, resonance x 1.03) binds at the LP's margin
    assert Path(rob.where["member"]).name == "seed001_family_3.csv"
    assert 0 < rob.margin < 0.01
    # the binding bound is member 3's measured one in both: the cutoff of the family under
    # its model (bounds_from = "both", 9529.71 Hz) within 2 Hz (P_ZPET of the fit instead)
    assert d.values["cutoff_hz"] == pytest.approx(9529.7, abs=2.0)
    fit = d.values["model_fit"]
    fitted = fit["fitted_member"]
    # member 1 (gain x 1, resonance x 1) is the nominal one: nearest the five's mean
    assert fitted["index"] == 1 and Path(fitted["source"]).name == "seed001_family_1.csv"
    dist = fitted["relative_distance_to_mean"]
    assert len(dist) == 5 and int(np.argmin(dist)) == 0 and "mean response" in fitted["why"]
    assert "member 1 of 5" in fit["note"]
    # eq. (22) is of order 4 with one sample of delay: the fit of member 1 has its structure
    assert (fit["order"], fit["delay"]) == (4, 1)
    assert fit["fit_error"]["max"] < 0.05


def test_a_frd_family_without_its_binding_member_fails_on_that_member():
    task = get_task("mrc_lowpass")
    full = load_problem(FRD)
    d4 = synthesize(_without(FRD, 3), evaluate=False, fir=False)
    assert d4.certificate.passed  # certified on the four it was designed for
    assert d4.values["model_fit"]["fitted_member"]["index"] == 1
    rob4 = _measured(recertify(task, full, d4.values))["robust_stability_eq18_measured"]
    assert not rob4.passed
    assert Path(rob4.where["member"]).name == "seed001_family_3.csv"
    assert rob4.where["members"][2]["margin"] < -0.1  # -0.27 as under the model
    assert all(m["margin"] > 0 for k, m in enumerate(rob4.where["members"]) if k != 2)


@pytest.mark.parametrize("k, name, message", [
    (2, "data/seed004_measured.npz", "expected the 1 x 1 response"),  # a 3 x 3 member
    (1, "data/no_such.csv", "no such data file"),
])
def test_a_bad_frd_family_names_the_member(k, name, message):
    raw = copy.deepcopy(read_toml(FRD))
    raw["plant"]["files"][k] = name
    with pytest.raises(ProblemError, match=message) as exc:
        load_problem(raw, source=str(FRD))
    assert exc.value.key == f"plant.files[{k}]"


def test_merge_members_keeps_a_single_measurement_unchanged():
    checks = [Check("a_measured", 0.5, 1.0, 10.0, 3, "d", {"x": 1})]
    assert merge_members([checks], ["a.csv"]) == checks


def test_mrc_family_design_holds_for_every_member_and_dropping_one_fails_it():
    task = get_task("mrc_lowpass")
    full = load_problem(MRC)
    d = synthesize(full, evaluate=False, fir=False)
    assert d.success and d.certificate.passed
    checks = _measured(d.certificate)
    for name in ("stability_eq12_measured", "robust_stability_eq18_measured"):
        members = checks[name].where["members"]
        assert len(members) == 5 and all(m["margin"] > 0 for m in members)
        worst = min(members, key=lambda m: m["margin"])
        assert checks[name].where["member"] == worst["source"]
        assert checks[name].margin == pytest.approx(worst["margin"], abs=0)
    rob = checks["robust_stability_eq18_measured"]
    # member 3 (gain x 1.1, resonance x 1.03) binds: margin 0.0015 (the LP's 1e-3 margin)
    assert Path(rob.where["member"]).name == "seed001_family_3.csv"
    assert 0 < rob.margin < 0.01
    # designed without member 3 (four members): certified on those, member 3 fails
    d4 = synthesize(_without(MRC, 3), evaluate=False, fir=False)
    assert d4.certificate.passed
    assert d4.values["cutoff_hz"] > d.values["cutoff_hz"]  # one constraint fewer: higher
    rob4 = _measured(recertify(task, full, d4.values))["robust_stability_eq18_measured"]
    assert Path(rob4.where["member"]).name == "seed001_family_3.csv"
    assert rob4.where["members"][2]["margin"] < -0.1  # -0.268 on 2026-05 data
    assert all(m["margin"] > 0 for k, m in enumerate(rob4.where["members"]) if k != 2)


def test_vfd_family_design_holds_for_every_member_and_dropping_one_fails_it():
    task = get_task("vfd")
    full = load_problem(VFD)
    d = synthesize(full, evaluate=False)
    assert d.success and d.certificate.passed
    assert len(d.values["constrained_on_measurement"]) == 5
    margin = _measured(d.certificate)["small_gain_margin_measured"]
    assert all(m["margin"] > 0 for m in margin.where["members"])
    # member 4 (gain x 0.9, resonance x 0.97) binds: |F| loop factor = 1 - eps at 19.3 kHz
    assert Path(margin.where["member"]).name == "seed000_family_4.csv"
    assert margin.value == pytest.approx(0.98, abs=1e-6)
    assert d.values["small_gain_max_measured"] == pytest.approx(margin.value, abs=1e-12)
    d4 = synthesize(_without(VFD, 4), evaluate=False)
    assert d4.certificate.passed
    m4 = _measured(recertify(task, full, d4.values))["small_gain_margin_measured"]
    assert not m4.passed
    assert Path(m4.where["member"]).name == "seed000_family_4.csv"
    assert m4.where["members"][3]["margin"] < -1e-3  # -0.004
    assert all(m["margin"] > 0 for k, m in enumerate(m4.where["members"]) if k != 3)


def test_a_vfd_family_known_only_by_its_data_is_certified_on_all_five():
    """The five seed000_family files of problems/fractional_rc_family.toml without eq. (26):
    ``[plant] kind = "frd"`` with ``files``.  F(z,d) does not depend on the plant; the
    learning filter z^m C_i (eq. 17-18) is the ZPETC of a fit of the nominal member, and
    eq. (21) with its 0.02 margin holds on every member's measured loop."""
    raw = copy.deepcopy(read_toml(VFD))
    raw["plant"] = {"kind": "frd", "fs_hz": 50000.0, **raw["plant"]["measured"]}
    p = load_problem(raw, source=str(VFD))
    assert isinstance(p.spec.plant, MeasuredFamily) and p.spec.plant.model is None
    d = synthesize(p, evaluate=False)
    assert d.success and d.certificate.passed
    assert len(d.values["constrained_on_measurement"]) == 5
    margin = _measured(d.certificate)["small_gain_margin_measured"]
    assert len(margin.where["members"]) == 5
    assert all(m["margin"] > 0 for m in margin.where["members"])
    # as under the model: member 4 (gain x 0.9, resonance x 0.97) binds at 1 - 0.02
    assert Path(margin.where["member"]).name == "seed000_family_4.csv"
    assert margin.value == pytest.approx(0.98, abs=1e-6)
    fit = d.values["model_fit"]
    assert fit["fitted_member"]["index"] == 1  # gain x 1, resonance x 1: nearest the mean
    # eq. (26): five poles and zeros and one sample of delay, found back from noisy data
    assert (fit["order"], fit["delay"]) == (5, 1)


def test_vfd_family_points_take_the_tightest_member_per_frequency():
    from synth.tasks.vfd.design import _measured_points

    st = get_task("vfd").setup(load_problem(VFD).spec)
    w, b = _measured_points(st, st.spec.filter)
    bounds = np.array([(1 - 0.02) / ml.worst for ml in st.members])
    assert np.array_equal(w, st.members[0].omega)  # the members share the grid
    np.testing.assert_array_equal(b, bounds.min(axis=0))


def test_tasks_without_family_support_say_so():
    raw = read_toml(ROOT / "problems" / "continuous_rc_measured.toml")
    assert "file" in raw["plant"]["measured"]
    # the family's message is what any single-measurement task sees (plant.measurement)
    p = load_problem(MRC)
    with pytest.raises(ProblemError, match="mrc_lowpass, vfd"):
        p.spec.plant.measurement  # noqa: B018


def test_make_data_check_passes():
    # the families' files too regenerate to the shipped values (make_data.RTOL, 1e-9 of each
    # column's largest magnitude plus one unit in the last printed digit: values, not bytes;
    # tests/test_measured.py::test_generator_check_tolerates_rounding_and_catches_changes)
    out = subprocess.run([sys.executable, str(ROOT / "problems" / "data" / "make_data.py"),
                          "--check"], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_fir_inverse_family_one_joint_fit_certified_for_all_five_and_dropping_one_fails():
    """seed 004 eq. (8)-(11) fitted to the five members' stacked points (problems/data/
    seed004_family_<k>.npz); member 5 (gain x 0.9, first mode x 1.03) binds the diagonal
    (1.222 dB of 1.3 on 2026-12 data); fitted without it, it reaches 1.457 dB."""
    task = get_task("fir_inverse")
    full = load_problem(FIR)
    assert len(full.spec.measurements) == 5
    d = synthesize(full, evaluate=False)
    assert d.success and d.certificate.passed
    assert [Path(f).name for f in d.values["identification"]["files"]] == [
        f"seed004_family_{k}.npz" for k in range(1, 6)]
    checks = _measured(d.certificate)
    assert set(checks) == {"small_gain_band_measured", "diag_error_db_measured",
                           "residual_coupling_db_measured"}
    for c in checks.values():
        members = c.where["members"]
        assert len(members) == 5 and all(m["margin"] > 0 for m in members)
        assert c.margin == pytest.approx(min(m["margin"] for m in members), abs=0)
    diag = checks["diag_error_db_measured"]
    assert Path(diag.where["member"]).name == "seed004_family_5.npz"
    assert diag.value == pytest.approx(1.222, abs=0.01)
    raw = copy.deepcopy(read_toml(FIR))
    raw["plant"]["measured"]["files"].pop(4)
    d4 = synthesize(load_problem(raw, source=str(FIR)), evaluate=False)
    assert d4.certificate.passed                  # certified on the four it was fitted to
    diag4 = _measured(recertify(task, full, d4.values))["diag_error_db_measured"]
    assert Path(diag4.where["member"]).name == "seed004_family_5.npz"
    assert diag4.where["members"][4]["margin"] < -0.1   # 1.457 dB > 1.3 dB
    assert all(m["margin"] > 0 for m in diag4.where["members"][:4])


def test_a_fir_inverse_family_known_only_by_its_data_fits_what_its_stand_in_family_fits():
    """problems/mimo_fir_inverse_family.toml without the stand-in: ``[plant] kind = "frd"``
    with the five files.  The design never reads the stand-in when the members' FRFs are
    the estimate (identification.source = "measured"), so the joint fit of seed 004
    eq. (8)-(11) and every ``_measured`` check equal the family's under its stand-in; the
    stand-in's own (model) checks are absent."""
    raw = copy.deepcopy(read_toml(FIR))
    keep = ("fs_hz", "outputs", "inputs", "output_range", "output_units")
    raw["plant"] = {**{k: raw["plant"][k] for k in keep}, **raw["plant"]["measured"]}
    p = load_problem(raw, source=str(FIR))
    assert p.spec.plant is None and len(p.spec.measurements) == 5
    assert p.spec.outputs == ("d_z", "theta_x", "theta_y")
    d = synthesize(p, evaluate=False)
    ref = synthesize(load_problem(FIR), evaluate=False)
    assert d.success and d.certificate.passed
    np.testing.assert_array_equal(np.asarray(d.values["taps"]), np.asarray(ref.values["taps"]))
    got, want = _measured(d.certificate), _measured(ref.certificate)
    assert set(got) == set(want) == {"small_gain_band_measured", "diag_error_db_measured",
                                     "residual_coupling_db_measured"}
    for name, c in got.items():
        assert c.value == want[name].value and c.where == want[name].where
    assert {c.name for c in d.certificate.checks} == set(got)   # no stand-in, no model check
    assert Path(got["diag_error_db_measured"].where["member"]).name == "seed004_family_5.npz"


@pytest.mark.parametrize("change, key, message", [
    # seed 001's stage sampled at 50 kHz: its rows above 10 kHz are beyond this fs/2
    (lambda t: t.update(files=["data/seed004_family_1.npz", "data/seed001_family_1.csv"]),
     "plant.files[1]", r"seed001_family_1.csv: f_hz: line 206: 10050 Hz is above the Nyquist"),
    (lambda t: t.update(files=["data/seed004_family_1.npz", "data/no_such.npz"]),
     "plant.files[1]", "no such data file"),
    (lambda t: t.update(file="data/seed004_measured.npz"), "plant.file",
     "give the family as files"),
])
def test_a_bad_fir_inverse_data_family_names_the_key(change, key, message):
    raw = copy.deepcopy(read_toml(FIR))
    keep = ("fs_hz", "outputs", "inputs", "output_range", "output_units")
    raw["plant"] = {**{k: raw["plant"][k] for k in keep}, **raw["plant"]["measured"]}
    change(raw["plant"])
    with pytest.raises(ProblemError, match=message) as exc:
        load_problem(raw, source=str(FIR))
    assert exc.value.key == key
