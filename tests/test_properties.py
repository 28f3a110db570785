"""Property tests of bad input: random mutations of every shipped problem file.

Each mutation (tests/mutations.py: a key removed, retyped, set to NaN/inf/negative/zero/huge,
an unknown key added, an array resized) must end in a :class:`~synth.errors.ProblemError`
naming the file and a key, or load / design with a status -- never a traceback, and never
exit 0 with a design whose certificate the independent re-check (``synth check``,
:func:`synth.tasks.runner.recertify`) rejects.

Two levels, for the time budget: (a) a few hundred mutations through
:func:`synth.problem.load_problem` (parsing, the tasks' ``validate``, the resource guards);
(b) some tens through ``synth design --no-evaluate --json`` on the cheaper problems, each
exit-0 design re-checked by ``synth check``.
"""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, Phase, assume, event, given, settings
from hypothesis import strategies as st
from mutations import (
    LOCAL,
    RAW,
    UNKNOWN_KEY,
    Mutation,
    dotted,
    key_of,
    key_paths,
    mutations,
    table_of,
)
from mutations import write_problem as write

from synth.cli import main
from synth.errors import ProblemError
from synth.problem import load_problem
from synth.result import STATUSES
from synth.tasks import get_task
from synth.tasks.runner import recertify

RAW_DIR = Path(__file__).resolve().parents[1] / "problems"
#: Examples of level (a) (load) and (b) (design): the module takes ~12 s on 2 idle cores
#: (~60 s under a load of 5; level b reaches the design in about 15 of its examples).
N_LOAD, N_DESIGN = 600, 24
#: The problems whose `synth design --no-evaluate` takes about a second (level b).
CHEAP = ["fractional_rc.toml", "compose_measured.toml", "fractional_rc_wideband.toml",
         "compose_continuous_stage.toml", "mrc_lowpass_measured.toml"]
#: A dotted key at the start of ``<key>: <what>`` (``scheme[1].delay.s_d``).
KEY = re.compile(r"([A-Za-z_][\w-]*(?:\[\d+\])*(?:\.[A-Za-z_][\w-]*(?:\[\d+\])*)*): ")


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("mutated")


def _within(key: str, prefix: str) -> bool:
    """``key`` is ``prefix`` or a key inside it (``a.b`` and ``a.b[2].row`` are in ``a.b``)."""
    return key == prefix or key.startswith((prefix + ".", prefix + "["))


def _normal(key: str) -> str:
    return re.sub(r"\[\d+\]", "[]", key)


def check_message(msg: str, m: Mutation, source: str, log: list, *, loads: bool = False
                  ) -> str:
    """The message of a bad-input error names the file and a key; for a one-cause mutation,
    that key.  Returns the key named.

    "Naming a key": the one-line message reads ``<file>: <key>: <what>``, and the key is
    one the readers read (in the log), a key of the file, or a table holding such keys.  For
    the kinds of ``mutations.LOCAL`` (removed, retyped, non-finite, unknown string, unknown
    key) the key is the mutated key itself, a key inside it, or a key of its table (the
    table's reader reports a key it now misses or no longer allows), or the message names
    the mutated key (a cross-check: "lowpass.bounds_from: ... add a [plant.measured]
    table"); an added unknown key is named exactly.  When the mutated file ``loads`` (the
    value was accepted) a later error is a consequence of it, reported at the key it breaks
    (an unstable baseline loop at ``controller``): any key qualifies.
    """
    assert "\n" not in msg, f"{m}: a multi-line message {msg!r}"
    assert msg.startswith(f"{source}: "), f"{m}: the file is not named: {msg!r}"
    found = KEY.match(msg[len(source) + 2:])
    assert found, f"{m}: no key named: {msg!r}"
    key = found.group(1)
    known = {_normal(k[0]) for k in log} | {
        _normal(dotted(p)) for raw in (RAW[m.problem], m.apply(RAW[m.problem]))
        for p in key_paths(raw)}
    assert any(_within(k, _normal(key)) or _within(_normal(key), k) for k in known), (
        f"{m}: names {key!r}, neither a key of the file nor one a reader reads: {msg!r}")
    if m.kind == "unknown":
        assert key == dotted(m.path + (UNKNOWN_KEY,)) and "unknown key" in msg, f"{m}: {msg!r}"
    elif m.kind in LOCAL and not loads:
        own, table = dotted(key_of(m.path)), table_of(m.path)
        ok = (_within(key, own) or (bool(table) and _within(key, dotted(table)))
              or own in msg)
        assert ok, f"{m}: names {key!r}, not {own!r} or its table: {msg!r}"
    return key


@settings(max_examples=N_LOAD, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(m=mutations())
def test_load_mutated_problem(m, workdir):
    """(a) Loading a mutated problem: fine, or a ProblemError naming the key."""
    f = write(m, workdir)
    log: list = []
    try:
        load_problem(f, log=log)
        event("loads")
    except ProblemError as exc:
        event("ProblemError")
        assert check_message(str(exc), m, str(f), log) == exc.key


def recheck(d: dict) -> None:
    """``synth check``'s re-evaluation of a stored design agrees with its certificate."""
    problem = load_problem(d["problem"]["raw"], source=d["problem"]["source"])
    cert = recertify(get_task(d["task"]), problem, d["design"])
    stored = {c["name"]: c["value"] for c in d["certificate"]["checks"]}
    assert cert.passed and {c.name for c in cert.checks} == set(stored)
    for c in cert.checks:  # the same computation on the stored values (JSON floats round-trip)
        assert c.value == pytest.approx(stored[c.name], rel=1e-9, abs=1e-300), c.name


# no shrinking: a mutation is one change already, and a design takes a second
@settings(max_examples=N_DESIGN, deadline=None, derandomize=True, database=None,
          phases=[Phase.explicit, Phase.generate],
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(m=mutations(CHEAP), keep=st.integers(0, 15))
def test_design_mutated_problem(m, keep, workdir):
    """(b) ``synth design --no-evaluate --json`` of a mutated problem: exit 2 with a one-line
    message naming the key, or exit 0/1 with a status; exit 0 only for an optimal design
    whose certificate ``synth check`` (recertify) confirms.

    Most mutations fail to load (level a covers them); one in sixteen of those is kept, so
    most examples reach the design."""
    f = write(m, workdir)
    log: list = []
    try:
        load_problem(f, log=log)
        loads = True
    except ProblemError:
        loads = False
    assume(loads or keep == 5)  # not 0, which hypothesis draws more often
    # as the command runs for a user: a warning (optimal_inaccurate, ...) is no traceback
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        res = CliRunner().invoke(main, ["design", str(f), "--no-evaluate", "--json"])
    if res.exception is not None and not isinstance(res.exception, SystemExit):
        raise AssertionError(f"{m}: a traceback") from res.exception
    # exit 3 is an internal error: a bug, to be fixed where it arises
    assert res.exit_code in (0, 1, 2) and "Traceback" not in res.output, (
        f"{m}: exit {res.exit_code}: {res.output[-400:]!r}")
    err = res.stderr.strip()
    event(f"exit {res.exit_code}" + ("" if loads else " (load)"))
    if res.exit_code == 2:
        assert err.startswith("error: ") and "\n" not in err, f"{m}: {err!r}"
        check_message(err[len("error: "):], m, str(f), log, loads=loads)
        return
    assert loads and res.exit_code in (0, 1), f"{m}: exit {res.exit_code}: {err!r}"
    if res.exit_code == 1 and not res.stdout.strip():  # a solver crash (SynthesisError)
        assert err.startswith("error: ") and "\n" not in err, f"{m}: {err!r}"
        return
    d = json.loads(res.stdout)
    assert d["status"] in STATUSES
    ok = d["status"] == "optimal" and d["certificate"]["passed"]
    assert res.exit_code == (0 if ok else 1), f"{m}: exit {res.exit_code}, {d['status']}"
    if ok:
        recheck(d)


#: Mutations that once ended in something other than a ProblemError naming a key (found by
#: enumerating every mutation of every shipped problem): a Lagrange table of 10**9 orders
#: built for minutes, numpy's "negative dimensions" for an improper controller, a closed
#: loop overflowing to NaN.
FOUND = [
    Mutation("fractional_rc.toml", ("rc", "lagrange_order"), "huge", 10**9),
    Mutation("rigid_body_fdfrc.toml", ("controller", "poles"), "resize", [0.0]),
    Mutation("rigid_body_closed_loop.toml", ("controller", "poles", 0), "remove"),
    Mutation("fractional_rc.toml", ("plant", "gain"), "vast", 1e300),
    Mutation("fractional_rc.toml", ("plant", "den_factors", 0, 1), "vast", 1e300),
    Mutation("fractional_rc_wideband.toml", ("controller", "kp"), "vast", 1e300),
]


@pytest.mark.parametrize("m", FOUND, ids=str)
def test_found_mutations_name_their_key(m, workdir):
    f = write(m, workdir)
    log: list = []
    with pytest.raises(ProblemError) as exc:
        load_problem(f, log=log)
    assert check_message(str(exc.value), m, str(f), log) == exc.value.key


@pytest.mark.parametrize("args, match", [
    (["batch", "PROBLEM", "--out", "OUT", "--scheduler", "tcp://127.0.0.1:1",
      "--scheduler-timeout", "1e308", "--quiet"], "--scheduler-timeout"),
    (["export", "DESIGN", "--scan-hz", "0", "--format", "c-loop", "--out", "OUT"],
     "scan_hz: expected a positive finite"),
    (["export", "DESIGN", "--scan-hz", "nan", "--format", "c-loop", "--out", "OUT"],
     "scan_hz: expected a positive finite"),
])
def test_other_cli_inputs_are_bad_input(args, match, tmp_path):
    """Huge or meaningless option values: exit 2 with the option named, no traceback (a
    scheduler timeout of 1e308 s waited forever on a missing scheduler; a scan rate of 0
    was exit 3)."""
    design = tmp_path / "d.json"
    design.write_text(json.dumps({"task": "mrc_lowpass", "design": {}, "problem": {}}))
    problem = RAW_DIR / "mrc_lowpass.toml"
    args = [{"PROBLEM": str(problem), "OUT": str(tmp_path / "out"), "DESIGN": str(design)}
            .get(a, a) for a in args]
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 2 and "Traceback" not in res.output, res.output
    assert match in res.output
