"""A minimal TOML writer for the problem tables the benchmarks generate.

Enough for ``problems/*.toml``: nested tables, arrays of tables, arrays (also nested and
mixed) of numbers, strings, booleans and inline tables.  ``tomllib`` reads the output back
to the same dict (the mutated problem files of tests/test_properties.py too).
"""

from __future__ import annotations

import json
import math

__all__ = ["dumps"]


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string (same escapes)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):  # an inline table (inside an array that is not all tables)
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} as a TOML value")


def _is_table_array(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else json.dumps(k)


def _table(d: dict, path: list[str], out: list[str]) -> None:
    for k, v in d.items():
        if not isinstance(v, dict) and not _is_table_array(v):
            out.append(f"{_key(k)} = {_value(v)}")
    for k, v in d.items():
        sub = path + [_key(k)]
        if isinstance(v, dict):
            out.append("")
            out.append(f"[{'.'.join(sub)}]")
            _table(v, sub, out)
        elif _is_table_array(v):
            for item in v:
                out.append("")
                out.append(f"[[{'.'.join(sub)}]]")
                _table(item, sub, out)


def dumps(d: dict) -> str:
    """TOML text of ``d``.

    Examples
    --------
    >>> import tomllib
    >>> d = {"task": "x", "a": {"b": [1.5, 2], "c": {"d": True}}, "e": [{"f": 1}, {"f": 2}]}
    >>> tomllib.loads(dumps(d)) == d
    True
    >>> m = {"a": [1, {"b": [2.5, {"c": "x"}]}, [True]]}
    >>> tomllib.loads(dumps(m)) == m
    True
    """
    out: list[str] = []
    _table(d, [], out)
    return "\n".join(out).lstrip("\n") + "\n"
