"""synth.repro: the same certified answer in every numerical environment.

The short form of ``make repro``: two shipped problems redesigned in subprocesses with one
and two BLAS threads and with numpy's SIMD paths disabled, compared with each other, with
the suite's own batch (the ``killed_batch`` fixture: one BLAS thread, with evaluation) and
with the README's certificate table.  The suite never sets (nor unsets) ``OPENBLAS_CORETYPE``
or ``OPENBLAS_L2_SIZE``: a machine may set them for a reason; only ``make repro`` varies the
kernel.
"""

from __future__ import annotations

import pytest
from conftest import ROOT, stored_designs

from synth import repro
from synth.report import CERTIFICATES, extract_block
from synth.repro import Env, compare_designs, printed_agree

README = (ROOT / "README.md").read_text()
#: compose's continuous stage (Thiran, F(z,d), Butterworth: ill-conditioned polynomials) and
#: the MRC family known only by its data (a bisection of Clarabel feasibility problems)
SHORT = ("compose_continuous_stage", "mrc_lowpass_frd_family")


@pytest.mark.parametrize("a, b, fmt, agree", [
    ("0.8", "0.8", ".7g", True),
    ("0.8", "0.8000001", ".7g", True),      # 0.8000000 and one unit up: rounding either side
    ("0.7999999", "0.8", ".7g", True),
    ("0.8", "0.8000002", ".7g", False),     # two units: the values differ
    ("9.961e-07", "9.962e-07", ".4g", True),
    ("1", "2", ".3g", False),               # the format's digits, not the text's ("1" = 1.00)
    ("0.19", "0.2", ".2g", True),
    ("1.5", "1.50", ".2f", True),
    ("yes", "**no**", None, False),
    ("—", "—", None, True),
    ("0.5", "—", ".7g", False),
])
def test_printed_numbers_agree_to_their_last_digit(a, b, fmt, agree):
    assert printed_agree(a, b, fmt) is agree
    assert printed_agree(b, a, fmt) is agree


def test_environments_follow_the_cpu():
    avx2 = {"pni", "avx", "avx2", "fma"}
    names = [e.name for e in repro.environments(avx2, ["X86_V3"])]
    assert "openblas-SkylakeX" not in names and "openblas-Haswell" in names
    assert "openblas-SkylakeX" in [e.name for e in repro.environments(avx2 | {"avx512f"}, [])]
    assert [e.name for e in repro.environments({"pni"}, [])] == [
        "default", "threads-2", "openblas-Prescott"]    # no numpy-baseline: nothing to disable
    base = repro.environments(avx2, ["X86_V3", "X86_V4"])[-1]
    assert base.variables == {"NPY_DISABLE_CPU_FEATURES": "X86_V3,X86_V4"}


def test_the_suite_leaves_the_openblas_kernel_alone():
    inherited = {"OPENBLAS_CORETYPE": "Zen", "OPENBLAS_L2_SIZE": "1048576", "PATH": "/bin"}
    for env in repro.environments():
        if env.name in repro.SHORT_ENVS:
            assert not {"OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE"} & set(env.variables)
            child = env.child_environment(inherited)
            assert child["OPENBLAS_CORETYPE"] == "Zen" and child["OPENBLAS_L2_SIZE"] == "1048576"
            assert child["OPENBLAS_NUM_THREADS"] == child["OMP_NUM_THREADS"] == str(env.threads)


def test_numpy_accepts_the_features_it_is_asked_to_disable():
    # numpy refuses a baseline feature (RuntimeError) and warns on one it does not dispatch
    # (AVX2 on numpy 2.4: its groups are X86_V3, ...); the probe makes that warning an error
    env = Env("numpy-baseline", {"NPY_DISABLE_CPU_FEATURES": ",".join(repro.numpy_dispatched())})
    assert repro.probe(env)["simd"] == []
    with pytest.raises(RuntimeError, match="does not start"):
        repro.probe(Env("bad", {"NPY_DISABLE_CPU_FEATURES": "NO_SUCH_FEATURE"}))


def _design(objective=2.0, value=0.5, status="optimal"):
    return {"status": status, "objective": objective, "solve_seconds": 1.0,
            "certificate": {"passed": value < 1, "checks": [
                {"name": "g", "value": value, "margin": 1 - value, "passed": value < 1}]}}


@pytest.mark.parametrize("other, quantities", [
    (_design(2.0 * (1 + 1e-9)), []),                          # rounding: within 1e-6
    (_design(2.0 * (1 + 1e-5)), ["objective"]),
    (_design(value=0.5 * (1 + 1e-5)), ["check g: value", "check g: margin"]),
    (_design(value=1.2), ["certified", "check g: value", "check g: margin", "check g: passed"]),
    (_design(status="optimal_inaccurate"), ["status"]),
    ({"status": "solver_error", "message": "user_limit"}, ["status", "certified"]),
])
def test_compare_designs_finds_what_differs(other, quantities):
    found = compare_designs("A", {"p": _design()}, "B", {"p": other})
    assert [d.quantity for d in found] == quantities


def test_a_noted_wider_tolerance(monkeypatch):
    other = {"p": _design(2.0 * (1 + 1e-5))}
    monkeypatch.setitem(repro.WIDER, "p:objective", (1e-4, "a bisection's own tolerance"))
    assert compare_designs("A", {"p": _design()}, "B", other) == []
    assert compare_designs("A", {"q": _design()}, "B", {"q": other["p"]}) != []


def test_largest_deviation_ignores_clocks_and_keeps_locations_apart():
    a = {**_design(), "solve_seconds": 1.0, "design": {"x": [1.0, 2.0], "solver_seconds": 3.0}}
    b = {**_design(), "solve_seconds": 9.0, "design": {"x": [1.0, 2.0 + 2e-8],
                                                       "solver_seconds": 1.0}}
    a["certificate"]["checks"][0]["where"] = {"d": 1.0}
    b["certificate"]["checks"][0]["where"] = {"d": 2.0}     # a tie broken the other way
    dev = repro.largest_deviation(a, b)
    assert dev["value"] == (pytest.approx(1e-8), "design.x[1] (of the largest in the array)")
    assert dev["location"] == (0.5, "certificate.checks[0].where.d")


def test_the_record_is_read_from_the_readme():
    rec = repro.record_numbers(README)
    table = extract_block(README, CERTIFICATES).partition("\n\n")[0].splitlines()[2:]
    rows = [k for k in rec if k[0] == "certificates" and k[3] == "grid maximum"]
    assert len(rows) == len(table) > 0
    assert rec[("certificates", "mrc_lowpass_frd_family", "sampled only", "checks")] == ("7", None)
    assert rec[("certificates", "compose_continuous_stage", "small_gain[Thiran+Butterworth@100Hz]",
                "grid maximum")][1] == ".6g"
    cutoff = rec[("paper-vs-synth", "seed 001 Sec. III-C", "q(z) cutoff (kHz)", "synth")]
    assert cutoff[1] == ".3g" and float(cutoff[0]) > 0


def test_command_line_rejects_what_it_does_not_know(capsys):
    with pytest.raises(SystemExit) as exc:
        repro.main(["--only", "no_such_problem", "--no-record"])
    assert exc.value.code == 2 and "unknown problem no_such_problem" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        repro.main(["--envs", "no-such-env"])
    assert exc.value.code == 2 and "this machine offers default" in capsys.readouterr().err
    assert repro.main(["--list-envs"]) == 0 and "threads-2" in capsys.readouterr().out


def test_short_form_the_same_certified_answer_in_every_environment(killed_batch, tmp_path):
    """compose_continuous_stage and mrc_lowpass_frd_family (``--no-evaluate``) with 1 and 2
    BLAS threads and numpy's SIMD paths off: the same status, certification, objective and
    check values and margins (rtol 1e-6: rounding is ~1e-15, a solver's or a bisection's
    tolerance 1e-8 and more), with each other and with the suite's batch; the README's
    certificate cells to their printed digits."""
    envs = [e for e in repro.environments() if e.name in repro.SHORT_ENVS]
    assert [e.name for e in envs][:2] == ["default", "threads-2"]
    problems = [ROOT / "problems" / f"{stem}.toml" for stem in SHORT]
    rep = repro.check(problems, envs, tmp_path, evaluate=False, record=README,
                      references={"suite": stored_designs(killed_batch["out"])},
                      workers=1, parallel=len(envs))
    assert not rep.disagreements, repro.format_report(rep)
    for name, designs in rep.results.items():
        for stem, d in designs.items():
            assert d["status"] == "optimal" and d["certificate"]["passed"], (name, stem)
