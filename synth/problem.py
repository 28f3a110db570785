"""Problem files: TOML -> typed, validated problem objects.

A problem file names its design task and a human name, then holds the
task's sections (plant, baseline controller, filter specification, bounds,
evaluation).  Each task module parses its own sections with a
:class:`Reader`, which tracks the key path, checks types and finiteness,
and rejects unknown keys, so every mistake becomes a :class:`ProblemError`
naming the file, the key, what was expected and what came.

Examples
--------
>>> r = Reader({"fs_hz": 50e3, "kp": 0.1}, source="<dict>")
>>> r.float("fs_hz", positive=True)
50000.0
>>> r.float("ki", default=6000.0)
6000.0
>>> r.finish()
Traceback (most recent call last):
...
synth.errors.ProblemError: <dict>: kp: unknown key (allowed here: fs_hz, ki)
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ProblemError
from .lti import ContinuousTF, DiscreteTF, as_system

__all__ = ["Problem", "Reader", "load_problem", "parse_plant", "parse_pi"]

_MISSING = object()
#: Logged as the default of a key that must be given.
REQUIRED = "required"


def _typename(v) -> str:
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, int | float):
        return f"the number {v!r}"
    if isinstance(v, str):
        return f"the string {v!r}"
    if isinstance(v, list):
        return f"a list of length {len(v)}"
    if isinstance(v, dict):
        return "a table"
    return type(v).__name__


class Reader:
    """Typed access to one TOML table, remembering which keys were read.

    Parameters
    ----------
    table : dict
        The table.
    source : str
        File name (or ``"<dict>"``) for error messages.
    path : str
        Dotted key path of this table (``""`` at top level).
    log : list, optional
        When given, every key read is appended as ``(path, kind, default, constraint)``:
        the problem-file reference of the README is generated from it.
    """

    def __init__(self, table: dict, source: str, path: str = "", log: list | None = None):
        if not isinstance(table, dict):
            raise ProblemError(f"expected a table, got {_typename(table)}", source=source,
                               key=path or None)
        self.table = table
        self.source = source
        self.path = path
        self._seen: set[str] = set()
        self.log = log

    def _note(self, name: str, kind: str, default, **c) -> None:
        if self.log is None:
            return
        words = {"positive": "> 0", "nonneg": ">= 0", "increasing": "increasing"}
        parts = [words[k] for k in ("positive", "nonneg", "increasing") if c.get(k)]
        parts += [f"{op} {c[k]:g}" for k, op in (("min", ">="), ("max", "<="), ("below", "<"))
                  if c.get(k) is not None]
        if c.get("length") is not None:
            parts.append(f"{c['length']} values")
        if c.get("choices"):
            parts.append("one of " + ", ".join(map(repr, c["choices"])))
        self.log.append((re.sub(r"\[\d+\]", "[]", self.key(name)), kind,
                         REQUIRED if default is _MISSING else default, "; ".join(parts)))

    # -- helpers ---------------------------------------------------------
    def key(self, name: str) -> str:
        """Dotted path of ``name`` inside this table."""
        return f"{self.path}.{name}" if self.path else name

    def error(self, name: str | None, message: str) -> ProblemError:
        """A :class:`ProblemError` for key ``name`` (or this table when ``None``)."""
        return ProblemError(message, source=self.source,
                            key=self.key(name) if name else (self.path or None))

    def has(self, name: str) -> bool:
        return name in self.table

    def _get(self, name: str, default):
        self._seen.add(name)
        if name in self.table:
            return self.table[name]
        if default is _MISSING:
            raise self.error(name, "missing required key")
        return default

    # -- scalars ---------------------------------------------------------
    def float(self, name: str, default=_MISSING, *, positive: bool = False,
              nonneg: bool = False, min: float | None = None, max: float | None = None,
              below: float | None = None) -> float:
        """A finite real number (TOML integers are accepted)."""
        self._note(name, "float", default, positive=positive, nonneg=nonneg, min=min, max=max,
                   below=below)
        v = self._get(name, default)
        if v is default and default is not _MISSING:
            return v
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.error(name, f"expected a number, got {_typename(v)}")
        v = float(v)
        if not math.isfinite(v):
            raise self.error(name, f"expected a finite number, got {v}")
        if positive and not v > 0:
            raise self.error(name, f"expected a positive number, got {v:g}")
        if nonneg and v < 0:
            raise self.error(name, f"expected a non-negative number, got {v:g}")
        if min is not None and v < min:
            raise self.error(name, f"expected a number >= {min:g}, got {v:g}")
        if max is not None and v > max:
            raise self.error(name, f"expected a number <= {max:g}, got {v:g}")
        if below is not None and not v < below:
            raise self.error(name, f"expected a number < {below:g}, got {v:g}")
        return v

    def int(self, name: str, default=_MISSING, *, min: int | None = None,
            max: int | None = None) -> int:
        """An integer."""
        self._note(name, "int", default, min=min, max=max)
        v = self._get(name, default)
        if v is default and default is not _MISSING:
            return v
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(name, f"expected an integer, got {_typename(v)}")
        if min is not None and v < min:
            raise self.error(name, f"expected an integer >= {min}, got {v}")
        if max is not None and v > max:
            raise self.error(name, f"expected an integer <= {max}, got {v}")
        return int(v)

    def bool(self, name: str, default=_MISSING) -> bool:
        self._note(name, "bool", default)
        v = self._get(name, default)
        if v is default and default is not _MISSING:
            return v
        if not isinstance(v, bool):
            raise self.error(name, f"expected true or false, got {_typename(v)}")
        return v

    def str(self, name: str, default=_MISSING, *, choices=None) -> str:
        self._note(name, "str", default, choices=choices)
        v = self._get(name, default)
        if v is default and default is not _MISSING:
            return v
        if not isinstance(v, str):
            raise self.error(name, f"expected a string, got {_typename(v)}")
        if choices is not None and v not in choices:
            raise self.error(name, f"expected one of {', '.join(map(repr, choices))}, got {v!r}")
        return v

    # -- arrays ----------------------------------------------------------
    def floats(self, name: str, default=_MISSING, *, length: int | None = None,
               min_length: int = 1, positive: bool = False, nonneg: bool = False,
               increasing: bool = False) -> np.ndarray:
        """A 1-D list of finite numbers as a float array."""
        self._note(name, "list[float]", default, length=length, positive=positive,
                   nonneg=nonneg, increasing=increasing)
        v = self._get(name, default)
        if v is default and default is not _MISSING:
            return None if v is None else np.asarray(v, dtype=float)
        if not isinstance(v, list):
            raise self.error(name, f"expected a list of numbers, got {_typename(v)}")
        for i, x in enumerate(v):
            if isinstance(x, bool) or not isinstance(x, int | float):
                raise self.error(name, f"expected a list of numbers, item {i} is {_typename(x)}")
        arr = np.asarray(v, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise self.error(name, f"expected finite numbers, got {v}")
        if length is not None and arr.size != length:
            raise self.error(name, f"expected {length} numbers, got {arr.size}")
        if arr.size < min_length:
            raise self.error(name, f"expected at least {min_length} numbers, got {arr.size}")
        if positive and np.any(arr <= 0):
            raise self.error(name, f"expected positive numbers, got {v}")
        if nonneg and np.any(arr < 0):
            raise self.error(name, f"expected non-negative numbers, got {v}")
        if increasing and np.any(np.diff(arr) <= 0):
            raise self.error(name, f"expected strictly increasing numbers, got {v}")
        return arr

    def matrix(self, name: str, default=_MISSING, *, ragged: bool = False) -> list[np.ndarray]:
        """A list of lists of numbers (rows may differ in length when ``ragged``)."""
        self._note(name, "list[list[float]]", default)
        v = self._get(name, default)
        if v is default and default is not _MISSING:
            return v
        if not isinstance(v, list) or not all(isinstance(row, list) for row in v):
            raise self.error(name, f"expected a list of lists of numbers, got {_typename(v)}")
        rows = []
        for i, row in enumerate(v):
            sub = Reader({"row": row}, self.source, self.key(f"{name}[{i}]"))  # not logged
            rows.append(sub.floats("row"))
        if not ragged and len({r.size for r in rows}) > 1:
            raise self.error(name, f"expected rows of equal length, got {[r.size for r in rows]}")
        return rows

    # -- tables ----------------------------------------------------------
    def section(self, name: str) -> Reader:
        """A required sub-table."""
        v = self._get(name, _MISSING)
        if not isinstance(v, dict):
            raise self.error(name, f"expected a table [{self.key(name)}], got {_typename(v)}")
        return Reader(v, self.source, self.key(name), self.log)

    def optional_section(self, name: str) -> Reader | None:
        """A sub-table, or ``None`` when absent."""
        if name not in self.table:
            self._seen.add(name)
            return None
        return self.section(name)

    def sections(self, name: str, default=_MISSING) -> list[Reader]:
        """An array of tables (``[[name]]``)."""
        v = self._get(name, default)
        if v is default and default is not _MISSING:
            return []
        if not isinstance(v, list) or not all(isinstance(t, dict) for t in v):
            raise self.error(name, f"expected an array of tables [[{self.key(name)}]], "
                                   f"got {_typename(v)}")
        return [Reader(t, self.source, self.key(f"{name}[{i}]"), self.log)
                for i, t in enumerate(v)]

    def finish(self) -> None:
        """Raise :class:`ProblemError` for any key that was not read."""
        unknown = sorted(set(self.table) - self._seen)
        if unknown:
            allowed = ", ".join(sorted(self._seen)) or "none"
            raise self.error(unknown[0], f"unknown key (allowed here: {allowed})")


@dataclass(frozen=True)
class Problem:
    """A loaded, validated design problem.

    Attributes
    ----------
    task : str
        The design task (``"vfd"``, ``"mrc_lowpass"``, ``"fir_inverse"``, ``"continuous_rc"``).
    name : str
        Human name from the file.
    spec : object
        The task's typed specification (see the task module).
    raw : dict
        The problem as read (plain TOML types), stored with every design.
    source : str
        File path or ``"<dict>"``.
    digest : str
        SHA-256 of the canonical JSON of ``raw``: identifies the problem content.
    """

    task: str
    name: str
    spec: Any
    raw: dict = field(repr=False)
    source: str = "<dict>"
    digest: str = ""

    @property
    def stem(self) -> str:
        """File stem (or the name) used for output files."""
        return Path(self.source).stem if self.source not in ("<dict>", "") else self.name


def _canonical(raw: dict) -> str:
    return json.dumps(raw, sort_keys=True, separators=(",", ":"), default=str)


def digest_of(raw: dict) -> str:
    """Content hash of a raw problem table."""
    return hashlib.sha256(_canonical(raw).encode()).hexdigest()


def read_toml(path: str | Path) -> dict:
    """Read a TOML file, turning syntax errors into :class:`ProblemError`."""
    p = Path(path)
    try:
        with open(p, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ProblemError("no such problem file", source=str(p)) from None
    except tomllib.TOMLDecodeError as exc:
        raise ProblemError(f"invalid TOML: {exc}", source=str(p)) from None


def _plants_to_tables(obj):
    """Deep copy of a problem dict with every transfer-function value turned into a plant table.

    From Python a python-control ``TransferFunction`` (or a synth ``DiscreteTF`` /
    ``ContinuousTF``) is accepted wherever a plant table is; it is stored as the flat
    ``num``/``den`` form so the problem stays plain TOML/JSON data.
    """
    if isinstance(obj, dict):
        return {k: _plants_to_tables(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_plants_to_tables(v) for v in obj]
    if isinstance(obj, str | int | float | bool) or obj is None:
        return copy.deepcopy(obj)
    try:
        sys_ = as_system(obj)
    except TypeError:
        return copy.deepcopy(obj)
    if isinstance(sys_, ContinuousTF):
        return {"kind": "continuous", "num": sys_.num.tolist(), "den": sys_.den.tolist()}
    # fs_hz = 1/dt: drop the round-off of the division (1/2e-5 = 49999.99999999999)
    fs_hz = float(np.round(sys_.fs_hz, 6))
    return {"kind": "discrete", "fs_hz": fs_hz, "num": sys_.num.tolist(),
            "den": sys_.den.tolist()}


def load_problem(problem, *, source: str | None = None, log: list | None = None) -> Problem:
    """Load and validate a problem from a path, a dict, or a :class:`Problem`.

    Parameters
    ----------
    problem : str, pathlib.Path, dict or Problem
        A TOML file, its already-parsed table, or a loaded problem (returned as is).
    source : str, optional
        Name used in error messages for a dict (default ``"<dict>"``).
    log : list, optional
        Collects every key read, see :class:`Reader`.

    Returns
    -------
    Problem

    Raises
    ------
    ProblemError
        For any invalid content, naming the file and key path.

    Examples
    --------
    >>> load_problem({"task": "no_such_task", "name": "x"})
    Traceback (most recent call last):
    ...
    synth.errors.ProblemError: <dict>: task: expected one of ...
    """
    from .tasks import available_tasks, get_task

    if isinstance(problem, Problem):
        return problem
    if isinstance(problem, str | Path):
        raw = read_toml(problem)
        src = str(problem)
    elif isinstance(problem, dict):
        raw = _plants_to_tables(problem)
        src = source or "<dict>"
    else:
        raise TypeError("problem: expected a path, a dict or a Problem, "
                        f"got {type(problem).__name__}")
    r = Reader(raw, src, log=log)
    task = r.str("task", choices=available_tasks())
    name = r.str("name")
    r.str("description", "")
    spec = get_task(task).parse_spec(r)
    r.finish()
    return Problem(task=task, name=name, spec=spec, raw=raw, source=src, digest=digest_of(raw))


def parse_plant(r: Reader, *, fs_hz: float | None = None) -> DiscreteTF | ContinuousTF:
    """Parse a plant table.

    Accepted forms (``kind`` selects discrete or continuous time)::

        # factored, as seeds 000 eq. (26) and 001 eq. (22) print it
        kind = "discrete"; fs_hz = 50e3; gain = -1.3906e-4; delay = 1
        num_factors = [[1, 2.1708, 2.196], ...]; den_factors = [[1, -0.2944, 0.2061], ...]
        # flat, descending powers of z
        kind = "discrete"; fs_hz = 50e3; num = [...]; den = [...]; delay = 0
        # continuous, descending powers of s (seed 003 eq. 3)
        kind = "continuous"; num = [2.17e6]; den = [1, 144, 1.96e7]

    ``fs_hz`` may come from the caller (an enclosing table) instead of the plant table.
    """
    kind = r.str("kind", choices=("discrete", "continuous"))
    if kind == "continuous":
        num = r.floats("num")
        den = r.floats("den")
        if not np.any(den):
            raise r.error("den", "expected a non-zero polynomial, got all zeros")
        if len(np.trim_zeros(num, "f")) > len(np.trim_zeros(den, "f")):
            raise r.error("num", f"improper plant: num has degree {len(num) - 1} > den degree "
                                 f"{len(den) - 1}")
        r.finish()
        return ContinuousTF(num, den)
    fs = r.float("fs_hz", positive=True) if fs_hz is None or r.has("fs_hz") else fs_hz
    delay = r.int("delay", 0, min=0)
    factored = r.has("num_factors") or r.has("den_factors") or r.has("gain")
    flat = r.has("num") or r.has("den")
    if factored and flat:
        raise r.error(None, "give either gain/num_factors/den_factors or num/den, not both")
    if factored:
        gain = r.float("gain")
        nf = r.matrix("num_factors", [], ragged=True)
        df = r.matrix("den_factors", [], ragged=True)
        plant = DiscreteTF.from_factors(gain, nf, df, fs, delay=delay)
    else:
        num = r.floats("num")
        den = r.floats("den")
        if not np.any(den):
            raise r.error("den", "expected a non-zero polynomial, got all zeros")
        den = np.concatenate([den, np.zeros(delay)])
        plant = DiscreteTF(num, den, fs)
    if plant.relative_degree < 0:
        raise r.error(None, f"improper plant: relative degree {plant.relative_degree} < 0")
    r.finish()
    return plant


def parse_pi(r: Reader) -> tuple[float, float]:
    """``kp``, ``ki`` of ``C(z) = kp + ki Ts/(z - 1)`` (seed 000 Table I, seed 001 Sec. III-C)."""
    kp = r.float("kp")
    ki = r.float("ki", nonneg=True)
    return kp, ki
