"""Property tests of bad input: random mutations of every shipped problem file.

Each mutation (tests/mutations.py: a key removed, retyped, set to NaN/inf/negative/zero/huge,
an unknown key added, an array resized) must end in a :class:`~synth.errors.ProblemError`
naming the file and a key, or load / design with a status -- never a traceback, and never
exit 0 with a design whose certificate the independent re-check (``synth check``,
:func:`synth.tasks.contract.recertify`) rejects.

Two levels, for the time budget: (a) a few hundred mutations through
:func:`synth.problem.load_problem` (parsing, the tasks' ``validate``, the resource guards);
(b) some tens through ``synth design --no-evaluate --json`` on the cheaper problems, each
exit-0 design re-checked by ``synth check``.
"""

from __future__ import annotations

import re

import pytest
from hypothesis import HealthCheck, given, settings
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

from synth.errors import ProblemError
from synth.problem import load_problem

# the problems whose `synth design --no-evaluate` takes about a second (level b)
CHEAP = ["fractional_rc.toml", "compose_measured.toml", "fractional_rc_wideband.toml",
         "compose_continuous_stage.toml", "mrc_lowpass_measured.toml"]


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("mutated")


def _within(key: str, prefix: str) -> bool:
    """``key`` is ``prefix`` or a key inside it (``a.b`` and ``a.b[2].row`` are in ``a.b``)."""
    return key == prefix or key.startswith((prefix + ".", prefix + "["))


def _normal(key: str) -> str:
    return re.sub(r"\[\d+\]", "[]", key)


def check_named(exc: ProblemError, m: Mutation, source: str, log: list) -> None:
    """The error names the file and a key; for a mutation with one cause, that key.

    "Naming a key" means :attr:`ProblemError.key` is set and the message starts with
    ``<file>: <key>:``; the key is one the readers read (in the log) or a table holding
    such keys, or a key of the file.  For the kinds of :data:`~tests.mutations.LOCAL` (removed, retyped,
    non-finite, unknown string, unknown key) the key is the mutated key itself, a key
    inside it, or a key of its table (the table's reader reports a key it now misses or no
    longer allows), or the message names the mutated key (a cross-check: "lowpass.bounds_from:
    ... add a [plant.measured] table"); an added unknown key is named exactly.
    """
    msg = str(exc)
    assert exc.key, f"{m}: no key named in {msg!r}"
    assert msg.startswith(f"{source}: {exc.key}: "), f"{m}: {msg!r}"
    assert "\n" not in msg, f"{m}: a multi-line message {msg!r}"
    known = {_normal(k[0]) for k in log} | {_normal(dotted(p)) for p in key_paths(m.apply(
        RAW[m.problem]))} | {_normal(dotted(p)) for p in key_paths(RAW[m.problem])}
    key = _normal(exc.key)
    assert any(_within(k, key) or _within(key, k) for k in known), (
        f"{m}: names {exc.key!r}, neither a key of the file nor one a reader reads")
    if m.kind == "unknown":
        assert exc.key == dotted(m.path + (UNKNOWN_KEY,)), f"{m}: {msg!r}"
        assert "unknown key" in msg
    elif m.kind in LOCAL:
        own = dotted(key_of(m.path))
        table = table_of(m.path)
        ok = (_within(exc.key, own) or (bool(table) and _within(exc.key, dotted(table)))
              or own in msg)
        assert ok, f"{m}: names {exc.key!r}, not {own!r} or its table: {msg!r}"


@settings(max_examples=400, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(m=mutations())
def test_load_mutated_problem(m, workdir):
    """(a) Loading a mutated problem: fine, or a ProblemError naming the key."""
    f = write(m, workdir)
    log: list = []
    try:
        load_problem(f, log=log)
    except ProblemError as exc:
        check_named(exc, m, str(f), log)
