"""Problem loading: TOML (or a dict) -> a typed, validated :class:`Problem`.

A problem file names its design task and a human name, then holds the
task's sections (plant, baseline controller, filter specification, bounds,
evaluation).  :func:`load_problem` reads the file, wraps it in a
:class:`~synth.problem.reader.Reader` and hands it to the task's ``parse_spec``
(:mod:`synth.tasks`), which reads its own sections (with the shared parsers of
:mod:`synth.problem.sections`); every mistake becomes a :class:`ProblemError` naming
the file, the key, what was expected and what came.  The loaded problem keeps
the raw table and its content digest (:func:`digest_of`), which covers the content of
every data file the problem references (a measured plant's ``file``), not only its path.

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

from ..errors import ProblemError
from ..lti import ContinuousTF, DiscreteTF, as_system
from ..tasks import available_tasks, get_task
from ..tasks.runner import validate
from .reader import Reader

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
        SHA-256 of the canonical JSON of ``raw`` and of the SHA-256 of every data file
        read (:func:`digest_of`): identifies the problem content.
    data_files : tuple
        ``(key, path as written, sha256)`` of every data file the problem read.
    notes : tuple of str
        What loading accepted but says something about (a data file's ignored variables,
        a ``band_hz`` clipped to the measured band): the design JSON's ``problem.notes``.
    """

    task: str
    name: str
    spec: Any
    raw: dict = field(repr=False)
    source: str = "<dict>"
    digest: str = ""
    data_files: tuple = ()
    notes: tuple = ()

    @property
    def stem(self) -> str:
        """File stem (or the name) used for output files."""
        return Path(self.source).stem if self.source not in ("<dict>", "") else self.name


def _canonical(raw: dict) -> str:
    return json.dumps(raw, sort_keys=True, separators=(",", ":"), default=str)


def digest_of(raw: dict, files=()) -> str:
    """Content hash of a raw problem table and of the data files it read.

    Parameters
    ----------
    raw : dict
        The problem table.
    files : sequence of (key, path, sha256), optional
        The data files read (:attr:`Problem.data_files`).  Without any the digest is that
        of ``raw`` alone (as before data files existed); with some, that of ``raw``
        together with the files' keys, paths and content hashes, so a data file rewritten
        in place changes the digest.

    Examples
    --------
    >>> a = digest_of({"task": "vfd"})
    >>> a == digest_of({"task": "vfd"}, ()), a == digest_of({"task": "vfd"}, [("k", "f", "0")])
    (True, False)
    """
    if not files:
        return hashlib.sha256(_canonical(raw).encode()).hexdigest()
    blob = _canonical({"problem": raw, "data_files": [list(f) for f in files]})
    return hashlib.sha256(blob.encode()).hexdigest()


def read_toml(path: str | Path) -> dict:
    """Read a TOML file, turning syntax errors into :class:`ProblemError`.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    """
    p = Path(path)
    try:
        with open(p, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ProblemError("no such problem file", source=str(p)) from None
    except tomllib.TOMLDecodeError as exc:
        raise ProblemError(f"invalid TOML: {exc}", source=str(p)) from None


def _frd_table(frd) -> dict:
    """A python-control ``FrequencyResponseData`` as an inline ``kind = "frd"`` table.

    python-control keeps ``omega`` in rad/s for discrete data too; ``f_hz = omega/(2 pi)``
    and, for a discrete FRD (``dt`` set), ``fs_hz = 1/dt``.
    """
    data = np.asarray(getattr(frd, "frdata", None) if hasattr(frd, "frdata") else frd.fresp)
    H = np.moveaxis(data, -1, 0)  # (out, in, n) -> (n, out, in)
    if H.shape[1:] == (1, 1):
        H = H[:, 0, 0]
    table = {"kind": "frd", "f_hz": (np.asarray(frd.omega, dtype=float) / (2 * np.pi)).tolist(),
             "re": H.real.tolist(), "im": H.imag.tolist()}
    dt = frd.dt
    if dt is True:
        raise ValueError("a discrete FrequencyResponseData with dt=True has no sampling rate: "
                         "give dt in seconds")
    if dt in (None, 0):
        table["continuous"] = True
    else:
        table["fs_hz"] = float(np.round(1.0 / float(dt), 6))
    return table


def _measured_table(m) -> dict:
    """A :class:`~synth.measured.response.MeasuredResponse` as an inline ``frd`` table."""
    table = {"kind": "frd", "f_hz": m.frequency_hz.tolist(), "re": m.H.real.tolist(),
             "im": m.H.imag.tolist()}
    if m.radius is not None:
        table["std"] = m.radius.tolist()   # sigmas = 1: radius = std
    if m.fs_hz is None:
        table["continuous"] = True
    else:
        table["fs_hz"] = m.fs_hz
    return table


def _model_table(sys_) -> dict:
    if isinstance(sys_, ContinuousTF):
        return {"kind": "continuous", "num": sys_.num.tolist(), "den": sys_.den.tolist()}
    # fs_hz = 1/dt: drop the round-off of the division (1/2e-5 = 49999.99999999999)
    fs_hz = float(np.round(sys_.fs_hz, 6))
    return {"kind": "discrete", "fs_hz": fs_hz, "num": sys_.num.tolist(),
            "den": sys_.den.tolist()}


def _from_scipy(obj):
    """A scipy ``lti``/``dlti`` (tf, zpk or ss form) as a synth system; other objects as is."""
    from scipy import signal

    if not isinstance(obj, signal.lti | signal.dlti):
        return obj
    tf = obj.to_tf()
    num, den = np.atleast_1d(np.squeeze(tf.num)), np.atleast_1d(np.squeeze(tf.den))
    if isinstance(obj, signal.dlti):
        return DiscreteTF(num, den, 1.0 / float(obj.dt))
    return ContinuousTF(num, den)


def _plants_to_tables(obj, path: str = "", source: str = "<dict>"):
    """Deep copy of a problem dict with every system value turned into a plant table.

    From Python these are accepted wherever a plant table is, and stored as plain
    TOML/JSON data:

    * a python-control ``TransferFunction`` or ``StateSpace`` (SISO; through
      ``control.ss2tf``), a scipy ``lti``/``dlti``, a synth ``DiscreteTF`` /
      ``ContinuousTF`` -> the flat ``num``/``den`` form (a plant table, or a
      ``[controller]`` of kind ``discrete``/``continuous``);
    * a python-control ``FrequencyResponseData`` or a synth ``MeasuredResponse`` -> an
      inline ``kind = "frd"`` table (``f_hz``, ``re``, ``im``; ``std`` = the radius);
    * a :class:`~synth.plant.ModelWithMeasurement` -> the model's table with the
      measurement as its ``measured`` sub-table.
    """
    from ..measured.response import MeasuredResponse
    from ..plant import ModelWithMeasurement

    if isinstance(obj, dict):
        return {k: _plants_to_tables(v, f"{path}.{k}" if path else str(k), source)
                for k, v in obj.items()}
    if isinstance(obj, list):
        return [_plants_to_tables(v, f"{path}[{i}]", source) for i, v in enumerate(obj)]
    if isinstance(obj, str | int | float | bool) or obj is None:
        return copy.deepcopy(obj)
    if isinstance(obj, MeasuredResponse):
        return _measured_table(obj)
    if isinstance(obj, ModelWithMeasurement):
        table = _plants_to_tables(obj.model, path, source)
        table["measured"] = _measured_table(obj.measurement)
        return table
    try:
        import control
    except ImportError:  # pragma: no cover - control is a dependency
        control = None
    if type(obj).__module__.startswith("scipy.signal"):
        obj = _from_scipy(obj)
    try:
        if control is not None and isinstance(obj, control.FrequencyResponseData):
            return _frd_table(obj)
        if control is not None and isinstance(obj, control.StateSpace):
            if obj.ninputs != 1 or obj.noutputs != 1:
                raise ValueError(f"expected a SISO StateSpace, got {obj.noutputs} outputs x "
                                 f"{obj.ninputs} inputs")
            obj = control.ss2tf(obj)
        sys_ = as_system(obj)
    except TypeError:
        return copy.deepcopy(obj)
    except ValueError as exc:
        raise ProblemError(str(exc), source=source, key=path or None) from None
    return _model_table(sys_)


def load_problem(problem, *, source: str | None = None, log: list | None = None,
                 max_memory_gb: float | None = None) -> Problem:
    """Load and validate a problem from a path, a dict, or a :class:`Problem`.

    Parameters
    ----------
    problem : str, pathlib.Path, dict or Problem
        A TOML file, its already-parsed table, or a loaded problem (returned as is).
    source : str, optional
        Name used in error messages for a dict (default ``"<dict>"``).
    log : list, optional
        Collects every key read, see :class:`~synth.problem.reader.Reader`.
    max_memory_gb : float, optional
        Limit of the resource guards (:mod:`synth.problem.guards`; default ``$SYNTH_MAX_MEMORY_GB``
        or 4 GB, 0 disables).

    After every section is parsed, the task's optional ``validate(spec)`` cross-checks the
    sections against each other and its optional ``sizes(spec)`` estimates the memory the
    problem implies (:func:`synth.problem.guards.check_sizes`), before anything is designed.

    Data files (a measured plant's ``file``) are found relative to the problem file's
    directory -- for a dict, relative to the directory of ``source`` when it names a file
    (a stored design re-loaded by ``synth check``), else the current directory; their
    content enters :attr:`Problem.digest`.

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
        src = source or "<dict>"
        raw = _plants_to_tables(problem, source=src)
    else:
        raise TypeError("problem: expected a path, a dict or a Problem, "
                        f"got {type(problem).__name__}")
    files: list = []
    notes: list = []
    # data files are relative to the problem file; a dict re-loaded from a stored design
    # (synth check) names that file as its source
    base = Path(src).parent if Path(src).is_file() else Path(".")
    r = Reader(raw, src, log=log, files=files, notes=notes, base_dir=base)
    task = r.str("task", choices=available_tasks())
    name = r.str("name")
    r.str("description", "")
    mod = get_task(task)
    spec = mod.parse_spec(r)
    r.finish()
    validate(mod, spec, source=src, max_memory_gb=max_memory_gb)
    return Problem(task=task, name=name, spec=spec, raw=raw, source=src,
                   digest=digest_of(raw, files), data_files=tuple(files),
                   notes=tuple(dict.fromkeys(notes)))
