"""Resource guards and whole-file validation (synth.problem.guards, the contract's ``sizes`` /
``validate``): every size key of every shipped problem set huge is a ProblemError naming it,
found before any allocation; cross-section mistakes are found with ``--no-evaluate`` too."""

from __future__ import annotations

import copy
import re
import time
import tracemalloc
from pathlib import Path

import pytest
from click.testing import CliRunner

from synth.cli import main
from synth.errors import ProblemError
from synth.problem import load_problem, read_toml
from synth.problem.guards import ENV, Size, check_sizes

ROOT = Path(__file__).resolve().parents[1]
P = ROOT / "problems"
HUGE = 10**9


def _set(raw: dict, dotted: str, value) -> dict:
    """``raw`` with the key ``dotted`` (``a.b``, ``scheme[1].delay.s_d``) set to ``value``."""
    out = copy.deepcopy(raw)
    node = out
    parts = dotted.split(".")
    for part in parts[:-1]:
        m = re.fullmatch(r"(\w+)\[(\d+)\]", part)
        node = node[m[1]][int(m[2])] if m else node[part]
    node[parts[-1]] = value
    return out


# (problem file, key, huge value): every size key of the shipped problems
SIZE_KEYS = [
    ("fractional_rc", "filter.s_omega", HUGE),
    ("fractional_rc", "filter.s_d", HUGE),
    ("fractional_rc", "evaluation.periods", HUGE),
    ("fractional_rc_wideband", "filter.s_d", HUGE),
    ("continuous_rc", "tuning.grid", [HUGE, 21]),
    ("continuous_rc", "tuning.l2_points", HUGE),
    ("continuous_rc", "rc.design_points", HUGE),
    ("continuous_rc", "rc.k_T_grid", HUGE),
    ("continuous_rc", "rc.omega_T_grid", HUGE),
    ("continuous_rc", "evaluation.duration_s", 1e7),
    ("continuous_rc_analog", "evaluation.bbd_stages", HUGE),
    ("mrc_lowpass", "lowpass.grid_points", HUGE),
    ("mrc_lowpass", "evaluation.periods", HUGE),
    ("mrc_lowpass", "evaluation.impulse.at_period", HUGE),
    ("mrc_lowpass", "evaluation.impulse.periods_after", HUGE),
    # a Welch segment of 2 (frequency_samples - 1) samples is longer than the record: the
    # parser names record_s
    ("mimo_fir_inverse", "identification.frequency_samples", HUGE, "identification.record_s"),
    ("mimo_fir_inverse", "identification.record_s", 1e9),
    ("mimo_fir_inverse", "evaluation.periods", HUGE),
    ("mimo_fir_inverse", "filter.taps", HUGE),   # above frequency_samples: parse names it
    ("compose_fractional_fir_inverse", "scheme[0].delay.s_omega", HUGE),
    ("compose_fractional_fir_inverse", "scheme[0].delay.s_d", HUGE),
    ("compose_fractional_fir_inverse", "certificate.grid_points", HUGE),
    ("compose_fractional_fir_inverse", "evaluation.periods", HUGE),
    ("compose_fractional_fir_inverse", "scheme[0].learning.record_samples", HUGE),
    ("compose_continuous_stage", "certificate.grid_points", HUGE),
    ("compose_continuous_stage", "evaluation.periods", HUGE),
    ("compose_mrc_fractional", "scheme[0].delay.s_d", HUGE),
]


@pytest.mark.parametrize("row", SIZE_KEYS, ids=[f"{r[0]}:{r[1]}" for r in SIZE_KEYS])
def test_huge_size_key_is_a_problem_error_naming_it(row, monkeypatch):
    stem, key, value = row[:3]
    named = row[3] if len(row) > 3 else key
    monkeypatch.delenv(ENV, raising=False)
    raw = _set(read_toml(P / f"{stem}.toml"), key, value)
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        with pytest.raises(ProblemError) as info:
            load_problem(raw, source=str(P / f"{stem}.toml"))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert info.value.key == named, str(info.value)
    assert time.perf_counter() - t0 < 5.0
    assert peak < 100e6  # no large allocation: the estimate comes first
    assert "\n" not in str(info.value)


def test_every_shipped_problem_is_within_the_default_limit(monkeypatch):
    monkeypatch.delenv(ENV, raising=False)
    for f in sorted(P.glob("*.toml")):
        load_problem(f)


def test_limit_from_environment_and_argument(monkeypatch):
    f = P / "fractional_rc.toml"   # ~21 MB: the F(z, d) verification grid (801 x 401 x 4)
    monkeypatch.setenv(ENV, "0.001")
    with pytest.raises(ProblemError, match=r"filter\.s_omega: .*limit of 0\.001 GB"):
        load_problem(f)
    load_problem(f, max_memory_gb=1.0)     # the argument wins over the environment
    monkeypatch.setenv(ENV, "0")           # 0 disables
    load_problem(f)
    monkeypatch.setenv(ENV, "lots")
    with pytest.raises(ValueError, match=ENV):
        load_problem(f)


def test_check_sizes_message():
    with pytest.raises(ProblemError, match=r"^a\.toml: x\.n: the grid needs about 8 GB "
                                           r"\(estimate\), above the limit of 4 GB"):
        check_sizes([Size("x.n", 8e9, "the grid")], source="a.toml", limit_gb=4.0)


def _cli(tmp_path, stem, line, new, *args):
    """``synth design`` on a copy of a shipped file with one line replaced."""
    text = (P / f"{stem}.toml").read_text()
    assert text.count(line + "\n") == 1
    f = tmp_path / f"{stem}.toml"
    f.write_text(text.replace(line + "\n", new + "\n"))
    return CliRunner().invoke(main, ["design", str(f), *args])


def test_issue_examples_exit_2_naming_the_key(tmp_path, monkeypatch):
    """The two cases of the issue: huge S_d, and fs = 1 kHz below Q(s)'s 2 kHz cutoff
    (seed 003 Sec. 4.2.1) with --no-evaluate."""
    monkeypatch.delenv(ENV, raising=False)
    r = _cli(tmp_path, "fractional_rc", "s_d = 100", "s_d = 1000000000", "--no-evaluate")
    assert r.exit_code == 2, r.output
    assert "filter.s_d:" in r.output and "limit of 4 GB" in r.output
    assert len(r.output.strip().splitlines()) == 1
    r = _cli(tmp_path, "continuous_rc", "fs_hz = 100000.0", "fs_hz = 1000.0", "--no-evaluate")
    assert r.exit_code == 2, r.output
    assert "evaluation.fs_hz: a digital implementation samples Q(s)" in r.output
    assert len(r.output.strip().splitlines()) == 1
    r = _cli(tmp_path, "fractional_rc", "s_d = 100", "s_d = 1000000000", "--no-evaluate",
             "--max-memory-gb", "0.5")
    assert r.exit_code == 2 and "limit of 0.5 GB" in r.output


# one cross-section mistake per task: (file, key, value, message)
CROSS = [
    ("continuous_rc", "evaluation.fs_hz", 1000.0, "samples Q"),
    ("continuous_rc", "evaluation.scan_hz", [25.0, 20e3], "3rd harmonic"),  # 60 > 50 kHz
    ("continuous_rc", "evaluation.duration_s", 0.05, "slowest scan"),
    ("mrc_lowpass", "evaluation.harmonics", 20, "odd harmonics"),
    ("compose_continuous_stage", "digital.filter_cutoff_hz", 1e6, "below fs_hz/2"),
]


@pytest.mark.parametrize(("stem", "key", "value", "msg"), CROSS)
def test_cross_section_checks(stem, key, value, msg):
    raw = _set(read_toml(P / f"{stem}.toml"), key, value)
    with pytest.raises(ProblemError, match=re.escape(key) + ": .*" + msg):
        load_problem(raw, source=str(P / f"{stem}.toml"))
