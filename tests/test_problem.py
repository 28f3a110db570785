"""Problem files: every kind of mistake is a ProblemError naming file, key and expectation."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from synth.errors import ProblemError
from synth.lti import ContinuousTF, DiscreteTF
from synth.problem import digest_of, load_problem, read_toml
from synth.problem.reader import Reader
from synth.problem.sections import parse_plant

PLANT000 = """
kind = "discrete"
fs_hz = 50e3
gain = -1.3906e-4
delay = 1
num_factors = [[1, 2.1708, 2.196], [1, 3.0375, 31.9162], [1, -11.4914]]
den_factors = [[1, -0.2944, 0.2061], [1, 0.3720, 0.8702], [1, -0.4428]]
"""

# (file text, where it fails, message pattern): files that fail before any task parses them.
BAD_FILES = [
    ("task = 'vfd'\nname = ", "syntax", r"invalid TOML"),
    ("name = 'x'", "no task", r"task: missing required key"),
    ("task = 'no_such'\nname = 'x'", "unknown task", r"task: expected one of"),
    ("task = 42\nname = 'x'", "task type", r"task: expected a string, got the number 42"),
]

# (plant table, message pattern): plants as a problem file's [plant] section.
BAD_PLANTS = [
    (PLANT000.replace("fs_hz = 50e3", "fs_hz = -50e3"), r"plant\.fs_hz: expected a positive"),
    (PLANT000.replace("fs_hz = 50e3", "fs_hz = nan"), r"plant\.fs_hz: expected a finite"),
    (PLANT000.replace("fs_hz = 50e3", "fs_hz = '50k'"),
     r"plant\.fs_hz: expected a number, got the str"),
    (PLANT000.replace('kind = "discrete"', 'kind = "hybrid"'), r"plant\.kind: expected one of"),
    (PLANT000.replace("delay = 1", "delay = 1.5"), r"plant\.delay: expected an integer"),
    (PLANT000.replace("delay = 1", "delay = -1"), r"plant\.delay: expected an integer >= 0"),
    (PLANT000 + "\nnum = [1.0]\n", r"plant: give either gain/num_factors/den_factors or num/den"),
    (PLANT000 + "\ncolour = 'red'\n", r"plant\.colour: unknown key"),
    (PLANT000.replace("[1, -11.4914]]", "[1, 'a']]"), r"plant\.num_factors\[2\]\.row: .*item 1"),
    ('kind = "discrete"\nfs_hz = 1e3\nnum = [1, 2, 3]\nden = [1, 2]\n', r"improper plant"),
    ('kind = "continuous"\nnum = [1, 2, 3]\nden = [1, 2]\n', r"plant\.num: improper plant"),
    ('kind = "continuous"\nnum = [1]\nden = [0, 0]\n', r"plant\.den: expected a non-zero"),
    ('kind = "discrete"\nfs_hz = 1e3\nnum = [1]\n', r"plant\.den: missing required key"),
    ('kind = "discrete"\nfs_hz = 1e3\nnum = 1\nden = [1]\n', r"plant\.num: expected a list"),
]


@pytest.mark.parametrize(("text", "what", "match"), BAD_FILES, ids=[c[1] for c in BAD_FILES])
def test_bad_problem_files(tmp_path, text, what, match):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ProblemError, match=match) as info:
        load_problem(f)
    assert str(f) in str(info.value)  # the message names the file


@pytest.mark.parametrize(("text", "match"), BAD_PLANTS)
def test_bad_plant_sections(tmp_path, text, match):
    f = tmp_path / "plant.toml"
    f.write_text("[plant]\n" + text)
    r = Reader(read_toml(f), str(f))
    with pytest.raises(ProblemError, match=match) as info:
        parse_plant(r.section("plant"))
    assert str(info.value).startswith(str(f))


def test_missing_file(tmp_path):
    with pytest.raises(ProblemError, match="no such problem file"):
        load_problem(tmp_path / "nope.toml")


def test_problem_argument_type():
    with pytest.raises(TypeError, match="expected a path, a dict or a Problem"):
        load_problem(3.5)


def test_factored_plant_matches_seed_000(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("[plant]\n" + PLANT000)
    p = parse_plant(Reader(read_toml(f), str(f)).section("plant"))
    assert isinstance(p, DiscreteTF) and p.fs_hz == 50e3
    # seed 000 eq. (26): 5 zeros, 5 poles plus z^-1 -> relative degree 1
    assert p.relative_degree == 1
    np.testing.assert_allclose(sorted(np.abs(p.zeros())),
                               sorted([np.sqrt(2.196)] * 2 + [np.sqrt(31.9162)] * 2 + [11.4914]),
                               rtol=1e-9)


def test_flat_and_continuous_plants():
    r = Reader({"plant": {"kind": "discrete", "fs_hz": 1e3, "num": [0.5], "den": [1, -0.5],
                          "delay": 2}}, "<dict>")
    p = parse_plant(r.section("plant"))
    assert p.relative_degree == 3
    c = parse_plant(Reader({"kind": "continuous", "num": [2.17e6], "den": [1, 144, 1.96e7]},
                           "<dict>"))
    assert isinstance(c, ContinuousTF)


def test_reader_checks():
    r = Reader({"n": 3, "x": [1.0, 2.0], "flag": True, "s": "a"}, "f.toml", "sec")
    assert r.int("n", min=1) == 3
    assert r.bool("flag") is True
    np.testing.assert_array_equal(r.floats("x", length=2, increasing=True), [1.0, 2.0])
    with pytest.raises(ProblemError, match=r"f\.toml: sec\.s: expected one of 'b', got 'a'"):
        r.str("s", choices=("b",))
    with pytest.raises(ProblemError, match=r"sec\.x: expected 3 numbers, got 2"):
        r.floats("x", length=3)
    with pytest.raises(ProblemError, match=r"sec\.n: expected an integer <= 2, got 3"):
        r.int("n", max=2)
    with pytest.raises(ProblemError, match=r"sec\.flag: expected a number, got a boolean"):
        r.float("flag")


def test_digest_is_order_independent():
    assert digest_of({"a": 1, "b": [1, 2]}) == digest_of({"b": [1, 2], "a": 1})
    assert digest_of({"a": 1}) != digest_of({"a": 2})


# Whole problem files: the shipped set-ups with one mistake each, loaded through load_problem.
SHIPPED = Path(__file__).resolve().parents[1] / "problems"
BAD_SHIPPED = [
    ("fractional_rc.toml", "fs_hz = 50000.0", "fs_hz = 0.0", r"plant\.fs_hz: expected a positive"),
    # K >= S_d: D^T D singular (seed 000 Appendix B)
    ("fractional_rc.toml", "\nK = 10\n", "\nK = 100\n", r"filter\.K: expected K < s_d"),
    ("fractional_rc.toml", "weights = [10000.0, 1.0, 2500.0]", "weights = [10000.0, 1.0]",
     r"filter\.weights"),  # 2 band edges -> 3 bands -> 3 weights
    ("fractional_rc.toml", "kp = 0.1", "kp = 0.1\ngain = 2.0", r"controller\.gain: unknown key"),
    ("fractional_rc.toml", "range_um = 2.5", "range_um = inf", r"evaluation\.range_um"),
    ("mrc_lowpass.toml", "ki = 6000.0", "ki = 'six thousand'",
     r"controller\.ki: expected a number"),
    ("mrc_lowpass.toml", "beta = 0.9", "beta = 1.0", r"mrc\.beta"),
    ("mrc_lowpass.toml", 'task = "mrc_lowpass"', 'task = "mrc"', r"task: expected one of"),
    # found by tests/test_properties.py: the delay's zeros were allocated while parsing
    # (10**9 of them: 8 GB, before the resource guards)
    ("fractional_rc.toml", "delay = 1\n", "delay = 1000000000\n",
     r"plant\.delay: expected an integer <= 1000, got 1000000000"),
]


@pytest.mark.parametrize(("stem", "old", "new", "match"), BAD_SHIPPED,
                         ids=[f"{c[0]}:{c[2].strip()[:18]}" for c in BAD_SHIPPED])
def test_bad_shipped_problem_files(tmp_path, stem, old, new, match):
    text = (SHIPPED / stem).read_text()
    assert old in text, f"{stem} no longer contains {old!r}: update the test"
    f = tmp_path / stem
    f.write_text(text.replace(old, new, 1))
    with pytest.raises(ProblemError, match=match) as info:
        load_problem(f)
    assert str(info.value).startswith(str(f))


def _shipped(stem: str) -> dict:
    return read_toml(SHIPPED / stem)


def _error(raw: dict, stem: str) -> str:
    """The message of loading ``raw`` as if it were problems/<stem> (its data files found)."""
    with pytest.raises(ProblemError) as info:
        load_problem(raw, source=str(SHIPPED / stem))
    return str(info.value)


def test_empty_mode_shapes_name_the_key():
    # found by tests/test_properties.py: output_shapes = [] was an IndexError
    for key, what in (("output_shapes", "outputs x modes"), ("input_shapes", "modes x inputs")):
        raw = _shipped("mimo_fir_inverse.toml")
        raw["plant"][key] = []
        assert _error(raw, "mimo_fir_inverse.toml").endswith(
            f"plant.{key}: expected a non-empty {what} matrix, got an empty list")


@pytest.mark.parametrize(("change", "key", "match"), [
    ({"not_a_key": 1}, "plant.measured.not_a_key", "unknown key"),
    ({"sigmas": -1.0}, "plant.measured.sigmas", "expected a positive number, got -1"),
    ({"files": ["data/seed001_family_1.csv", "data/no_such.csv"]}, "plant.measured.files[1]",
     "no such data file"),
])
def test_family_errors_name_the_key_written_in_the_file(change, key, match):
    # found by tests/test_properties.py: a shared key was reported as a member's,
    # plant.measured.files[0].not_a_key
    raw = _shipped("mrc_lowpass_family.toml")
    raw["plant"]["measured"].update(change)
    msg = _error(raw, "mrc_lowpass_family.toml")
    assert f": {key}: " in msg and match in msg, msg


@pytest.mark.parametrize(("section", "change", "match"), [
    # seed 000 Table I's PI with kp = 1e12: poles far outside the unit circle
    ("controller", {"kp": 1e12}, r"controller: the PI baseline loop is unstable"),
    # eq. (26) without its z^-1: relative degree 0, a direct feedthrough
    ("plant", {"delay": 0}, r"plant: expected a strictly proper plant \(relative degree >= 1"),
])
def test_setup_errors_name_file_and_key(section, change, match):
    # found by tests/test_properties.py: these came without the file (and the unstable loop
    # without a key; the feedthrough as a ValueError of the simulation harness)
    from synth import synthesize

    raw = _shipped("fractional_rc.toml")
    raw[section].update(change)
    src = str(SHIPPED / "fractional_rc.toml")
    with pytest.raises(ProblemError, match=rf"^{re.escape(src)}: {match}"):
        synthesize(load_problem(raw, source=src), evaluate=False)


def test_shipped_problem_files_load():
    for f in sorted(SHIPPED.glob("*.toml")):
        p = load_problem(f)
        assert p.name and p.task and len(p.digest) == 64


def test_python_control_transfer_function_is_accepted_as_a_plant():
    import control
    from conftest import seed001_plant

    from synth.problem import read_toml

    raw = read_toml(SHIPPED / "mrc_lowpass.toml")
    p = seed001_plant()
    raw["plant"] = control.tf(p.num, p.den, 1.0 / p.fs_hz)  # seed 001 eq. (22)
    prob = load_problem(raw)
    assert prob.raw["plant"]["kind"] == "discrete" and prob.raw["plant"]["fs_hz"] == 50e3
    ref = load_problem(SHIPPED / "mrc_lowpass.toml")
    w = np.linspace(0.01, 3.1, 50)
    np.testing.assert_allclose(prob.spec.plant.frequency_response(w),
                               ref.spec.plant.frequency_response(w),
                               rtol=1e-12)
