"""Problem loading: TOML (or a dict) -> a typed, validated :class:`Problem`.

A problem file names its design task and a human name, then holds the
task's sections (plant, baseline controller, filter specification, bounds,
evaluation).  :func:`load_problem` reads the file, wraps it in a
:class:`~synth.reader.Reader` and hands it to the task's ``parse_spec``
(:mod:`synth.tasks`), which reads its own sections (with the shared parsers of
:mod:`synth.sections`); every mistake becomes a :class:`ProblemError` naming
the file, the key, what was expected and what came.  The loaded problem keeps
the raw table and its content digest (:func:`digest_of`).

Examples
--------
>>> load_problem({"task": "mrc_lowpass"})
Traceback (most recent call last):
...
synth.errors.ProblemError: <dict>: name: missing required key
"""

from __future__ import annotations

import copy
import hashlib
import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ProblemError
from .lti import ContinuousTF, as_system
from .reader import Reader
from .tasks import available_tasks, get_task

__all__ = ["Problem", "digest_of", "load_problem", "read_toml"]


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
        Collects every key read, see :class:`~synth.reader.Reader`.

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
