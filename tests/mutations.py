"""Hypothesis strategies: one random mutation of a shipped problem file (problems/*.toml).

A :class:`Mutation` names a path into the problem's nested table (dict keys and list
indices: ``("scheme", 1, "delay", "s_d")``, ``("plant", "num_factors", 0, 2)``), a kind and
the new value.  The kinds:

``remove``
    the key (or the array item) is deleted;
``retype``
    the value becomes one of another type (string, integer, float, boolean, list, table);
``nan``, ``inf``, ``-inf``, ``negative``, ``zero``, ``huge``, ``vast``
    a number becomes that (huge: ``10**9`` for an integer, ``1e12`` for a float; vast: the
    largest TOML integer ``2**63 - 1``, or ``1e300``);
``string``
    a string becomes one no key accepts as a name;
``unknown``
    a key no reader knows is added to a table;
``resize``
    an array is emptied, cut to one item, shortened by one, grown by one or doubled.

:func:`write_problem` writes the mutated table as TOML (``benchmarks.tomlwrite``) into a
directory beside a link to problems/data, where the problems' ``data/...`` files are found.
"""

from __future__ import annotations

import copy
import tomllib
from dataclasses import dataclass
from pathlib import Path

from hypothesis import strategies as st

from benchmarks.tomlwrite import dumps

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = sorted((ROOT / "problems").glob("*.toml"))
RAW = {p.name: tomllib.loads(p.read_text()) for p in PROBLEMS}

#: The kinds whose failure has one cause: the mutated key (or its table) must be named.
LOCAL = frozenset({"remove", "retype", "nan", "inf", "-inf", "string", "unknown"})
#: The key added by ``unknown``.
UNKNOWN_KEY = "not_a_key"
#: One value of each TOML type (retype picks one of a type other than the value's).
RETYPES = {"str": "x", "int": 1, "float": 1.5, "bool": True, "list": [1.0],
           "table": {"a": 1}}


def _type(v) -> str:
    if isinstance(v, bool):
        return "bool"
    return {int: "int", float: "float", str: "str", list: "list", dict: "table"}[type(v)]


def dotted(path) -> str:
    """``("scheme", 1, "delay")`` -> ``"scheme[1].delay"`` (the readers' key notation).

    >>> dotted(("plant", "num_factors", 0, 2))
    'plant.num_factors[0][2]'
    """
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def table_of(path) -> tuple:
    """The path of the table holding the key at ``path`` (array indices dropped after it).

    >>> table_of(("scheme", 1, "delay", "weights", 0))
    ('scheme', 1, 'delay')
    >>> table_of(("plant",))
    ()
    """
    keys = [i for i, p in enumerate(path) if isinstance(p, str)]
    last_key = keys[-1]
    return tuple(path[:last_key])


def key_of(path) -> tuple:
    """The path up to its last key (an array item's key).

    >>> key_of(("plant", "num_factors", 0, 2))
    ('plant', 'num_factors')
    """
    return table_of(path) + (path[len(table_of(path))],)


def walk(node, path=()):
    """Every ``(path, value)`` inside a nested table, depth first.

    >>> [dotted(p) for p, _ in walk({"a": {"b": [1, 2]}})]
    ['a', 'a.b', 'a.b[0]', 'a.b[1]']
    """
    items = node.items() if isinstance(node, dict) else (
        enumerate(node) if isinstance(node, list) else ())
    for k, v in items:
        yield path + (k,), v
        yield from walk(v, path + (k,))


def key_paths(node) -> list:
    """The paths of ``walk`` that end in a key (not an array item)."""
    return [p for p, _ in walk(node) if isinstance(p[-1], str)]


@dataclass(frozen=True)
class Mutation:
    """One change of a problem table: ``kind`` at ``path``; ``value`` is the new value."""

    problem: str
    path: tuple
    kind: str
    value: object = None

    def apply(self, raw: dict) -> dict:
        """A mutated deep copy of ``raw``."""
        out = copy.deepcopy(raw)
        *parents, last = self.path
        node = out
        for p in parents:
            node = node[p]
        if self.kind == "remove":
            del node[last]
        elif self.kind == "unknown":
            node[last][UNKNOWN_KEY] = self.value
        else:
            node[last] = self.value
        return out

    def __str__(self) -> str:
        what = "" if self.kind == "remove" else f" = {self.value!r}"[:80]
        return f"{self.problem}: {dotted(self.path)} {self.kind}{what}"


def _number_mutations(v):
    huge = 10**9 if isinstance(v, int) else 1e12
    vast = 2**63 - 1 if isinstance(v, int) else 1e300
    neg = -abs(v) if v != 0 else (-1 if isinstance(v, int) else -1.0)
    return [("nan", float("nan")), ("inf", float("inf")), ("-inf", float("-inf")),
            ("negative", neg), ("zero", 0 if isinstance(v, int) else 0.0), ("huge", huge),
            ("vast", vast)]


def _list_resizes(v):
    return [[], v[:1], v[:-1], v + v[-1:], v + v]


def choices(value) -> list:
    """Every ``(kind, new value)`` applicable to ``value`` (``remove`` excepted)."""
    t = _type(value)
    out = [("retype", copy.deepcopy(r)) for k, r in RETYPES.items()
           if k != t and not (t in ("int", "float") and k in ("int", "float"))]
    if t in ("int", "float"):
        out += _number_mutations(value)
    elif t == "str":
        out.append(("string", "no_such_name"))
    elif t == "list" and value:
        out += [("resize", r) for r in _list_resizes(value)]
    if t == "table":
        out.append(("unknown", 1))
    return out


@st.composite
def mutations(draw, problems=None) -> Mutation:
    """A :class:`Mutation` of one of ``problems`` (file names; default every shipped one).

    The path is drawn key by key: a key of the top table, then (while the value is a table
    or an array and a coin says go on) a key or an item inside it.
    """
    name = draw(st.sampled_from(sorted(problems or RAW)))
    node, path = RAW[name], ()
    while True:
        if isinstance(node, dict) and node:
            k = draw(st.sampled_from(list(node)))
        elif isinstance(node, list) and node:
            k = draw(st.integers(0, len(node) - 1))
        else:
            break
        path, node = path + (k,), node[k]
        if not isinstance(node, dict | list) or not draw(st.booleans()):
            break
    kind, value = draw(st.sampled_from([("remove", None)] + choices(node)))
    return Mutation(name, path, kind, value)


def write_problem(m: Mutation, directory: Path) -> Path:
    """Write the mutated problem into ``directory`` (with its ``data`` link) and return it."""
    directory = Path(directory)
    data = directory / "data"
    if not data.exists():
        data.symlink_to(ROOT / "problems" / "data", target_is_directory=True)
    f = directory / m.problem
    f.write_text(dumps(m.apply(RAW[m.problem])))
    return f
