"""The exit codes of ``synth`` as a contract: 0 certified, 1 not certified, 2 bad input
(unusable output paths included, checked before any design runs), 3 internal error -- one
line naming the command and the exception, the traceback only with ``--debug`` or
``SYNTH_DEBUG=1``."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from synth.cli import main

ROOT = Path(__file__).resolve().parents[1]
TOY = ROOT / "problems" / "mrc_lowpass.toml"


def _crash(*args, **kwargs):
    raise RuntimeError("a bug")


@pytest.fixture
def crashing(monkeypatch):
    """``synthesize`` raising what no command handles (an internal error)."""
    import importlib

    # the module, not the function synth.synthesize that the package re-exports
    monkeypatch.setattr(importlib.import_module("synth.synthesize"), "synthesize", _crash)


def test_internal_error_is_exit_3_in_one_line(crashing):
    r = CliRunner().invoke(main, ["design", str(TOY)])
    assert r.exit_code == 3, r.output
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.output
    assert lines[0].startswith(f"internal error: synth design {TOY}: RuntimeError: a bug")
    assert "--debug" in lines[0]


@pytest.mark.parametrize("how", ["option", "env"])
def test_debug_prints_the_traceback(crashing, how):
    args, env = (["--debug"], {}) if how == "option" else ([], {"SYNTH_DEBUG": "1"})
    r = CliRunner().invoke(main, [*args, "design", str(TOY)], env=env)
    assert r.exit_code == 3
    assert "Traceback (most recent call last)" in r.output and "RuntimeError: a bug" in r.output


@pytest.mark.parametrize("args", [
    ["design", str(TOY), "--plot", "/proc/x.png"],
    ["design", str(TOY), "--plot-data", "AFILE/x.png"],
    ["design", str(TOY), "--plot", str(ROOT / "problems")],
])
def test_unusable_plot_path_is_bad_input_before_the_design(crashing, args, tmp_path):
    """Exit 2 naming the option, and the design never runs (it would crash: exit 3)."""
    afile = tmp_path / "afile"
    afile.write_text("x")
    args = [a.replace("AFILE", str(afile)) for a in args]
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 2, r.output
    assert args[2] in r.output and "Traceback" not in r.output


def test_unusable_batch_out_is_bad_input(tmp_path, crashing):
    afile = tmp_path / "afile"
    afile.write_text("x")
    for out in (str(afile / "sub"), str(afile), "/proc/x"):
        r = CliRunner().invoke(main, ["batch", str(TOY), "--out", out, "--quiet"])
        assert r.exit_code == 2 and "--out" in r.output and "Traceback" not in r.output, out


def test_batch_without_problem_files_is_bad_input(tmp_path):
    """A folder with no *.toml: exit 2, and --out is not created."""
    out = tmp_path / "designs"
    r = CliRunner().invoke(main, ["batch", str(tmp_path), "--out", str(out), "--quiet"])
    assert r.exit_code == 2 and "no *.toml problem file" in r.output
    assert not out.exists()


def test_unusable_export_out_is_bad_input(tmp_path):
    design = tmp_path / "d.json"
    design.write_text("{}")
    for fmt, out in (("json", "/proc/fw.json"), ("c-loop", "/proc/fw"),
                     ("json", str(design / "x.json"))):
        r = CliRunner().invoke(main, ["export", str(design), "--format", fmt, "--out", out])
        assert r.exit_code == 2 and "--out" in r.output, (fmt, r.output)


def test_help_states_the_exit_codes():
    r = CliRunner().invoke(main, ["--help"])
    assert r.exit_code == 0
    text = " ".join(r.output.split())
    for code in ("0 optimal and certified", "1 not certified", "2 bad input",
                 "3 internal error"):
        assert code in text


def test_a_crashing_batch_item_writes_its_json_and_the_batch_exits_3(tmp_path, monkeypatch):
    """One item's run raises what nothing handles: its JSON says status "error" with the
    exception, the other items are designed, the batch goes on and exits 3 (not 1)."""
    import importlib
    import json

    runner = importlib.import_module("synth.tasks.runner")
    real = runner.run

    def run(task, problem, **kw):
        if problem.name == "seed000_fractional_rc":
            raise RuntimeError("a bug in a task")
        return real(task, problem, **kw)

    monkeypatch.setattr(runner, "run", run)
    src = tmp_path / "p"
    src.mkdir()
    for f in ("fractional_rc.toml", "mrc_lowpass.toml"):
        (src / f).write_text((ROOT / "problems" / f).read_text())
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["batch", str(src), "--out", str(out), "--quiet",
                                  "--no-evaluate"])
    assert r.exit_code == 3, r.output
    bad = json.loads((out / "fractional_rc.json").read_text())
    assert bad["status"] == "error" and "RuntimeError: a bug in a task" in bad["message"]
    assert json.loads((out / "mrc_lowpass.json").read_text())["status"] == "optimal"
    assert "Traceback" not in r.output


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    """A stored certified design: mrc_lowpass (seed 001 eq. 21's q(z)) without its FIR."""
    import json

    from synth import synthesize

    d = synthesize(TOY, evaluate=False, fir=False)
    assert d.status == "optimal" and d.certificate.passed
    f = tmp_path_factory.mktemp("stored") / "mrc_lowpass.json"
    f.write_text(json.dumps(d.to_dict()))
    return f


def test_check_exit_codes(stored, tmp_path, monkeypatch):
    """synth check: 0 for the certified design, 1 when its values no longer certify (the
    cutoff pushed to Nyquist breaks eq. 12/18/21), 2 for a file that is not a design, 3 for
    a crash."""
    import importlib
    import json

    assert CliRunner().invoke(main, ["check", str(stored)]).exit_code == 0
    d = json.loads(stored.read_text())
    d["design"]["a"], d["design"]["i"] = 0.5, 1  # q = 0.5 z^-1 + 0 + 0.5 z: no low-pass
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(d))
    r = CliRunner().invoke(main, ["check", str(bad)])
    assert r.exit_code == 1 and "certificate FAILED" in r.output, r.output
    junk = tmp_path / "junk.json"
    junk.write_text("{}")
    assert CliRunner().invoke(main, ["check", str(junk)]).exit_code == 2
    runner = importlib.import_module("synth.tasks.runner")
    monkeypatch.setattr(runner, "recertify", _crash)
    r = CliRunner().invoke(main, ["check", str(stored)])
    assert r.exit_code == 3 and r.output.startswith("internal error: synth check")


def test_readme_synopses_name_every_option():
    """The README's command-line synopses name every option of every command (held equal
    to the commands' own parameters, so --help and the README cannot drift apart)."""
    readme = (ROOT / "README.md").read_text()
    block = readme[readme.index("## Command line"):]
    block = block[block.index("```") + 3:]
    block = block[:block.index("```")]
    for name, cmd in main.commands.items():
        opts = {o for p in cmd.params for o in p.opts if o.startswith("--") and o != "--help"}
        text_cmd = " ".join(_synopsis(block, name))
        missing = sorted(o for o in opts if o not in text_cmd)
        assert not missing, f"synth {name}: {missing} not in the README synopsis"
    assert "--debug" in block


def _synopsis(block: str, name: str) -> list[str]:
    """The synopsis lines of ``synth <name>``: its lines and their indented continuations."""
    out, inside = [], False
    for line in block.splitlines():
        if line.startswith("synth "):
            inside = line.startswith(f"synth {name} ")
        if inside:
            out.append(line)
    return out


def test_design_warnings_thin_margins_and_poor_fits():
    """The summary's warning lines: a passing check with a margin below 1e-3 (the 6e-6 of
    the issue), and a fit of measured data with a relative error above 0.1 (1.21 here),
    wherever the design stores it; nothing for a comfortable design."""
    from synth.batch import design_warnings

    d = {"certificate": {"checks": [
        {"name": "baseline_stability", "margin": 6e-6, "passed": True},
        {"name": "small_gain", "margin": 0.3, "passed": True},
        {"name": "failed", "margin": -0.1, "passed": False}]},
        "design": {"scheme": {"model_fit": {"fit_error": {"max": 1.21, "rms": 0.2,
                                                          "worst_hz": 24000.0}}}}}
    w = design_warnings(d)
    assert len(w) == 2 and "baseline_stability passes with a margin of 6e-06" in w[0]
    assert "relative error up to 1.21 (at 24000 Hz" in w[1]
    d["certificate"]["checks"][0]["margin"] = 0.01
    d["design"]["scheme"]["model_fit"]["fit_error"]["max"] = 0.09
    assert design_warnings(d) == []
