"""The typed TOML reader: checked, logged access to one table of a problem file.

:class:`Reader` is generic (it knows nothing about plants or tasks): it tracks the key
path, checks types and finiteness, rejects unknown keys, so every mistake becomes a
:class:`~synth.errors.ProblemError` naming the file, the key, what was expected and what
came.  Given a ``log`` list it records every key read (path, type, default,
constraints); the README's problem-key reference is generated from that log.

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

import hashlib
import math
import re
from pathlib import Path

import numpy as np

from ..errors import ProblemError

__all__ = ["REQUIRED", "Reader"]

_MISSING = object()
#: Logged as the default of a key that must be given.
REQUIRED = "required"


def _typename(v) -> str:
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, int | float):
        return f"the number {v!r}"
    if isinstance(v, str | list):
        return f"the string {v!r}" if isinstance(v, str) else f"a list of length {len(v)}"
    return "a table" if isinstance(v, dict) else type(v).__name__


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
    files : list, optional
        Every data file read through :meth:`data_file` is appended as
        ``(key, path, sha256)``; shared with the sub-readers (like ``log``), so that
        :func:`synth.problem.load_problem` can fold the files' content into the digest.
    notes : list, optional
        Shared like ``files``: what the parsers accepted but say something about (a data
        file's ignored variables, a clipped band), the problem's ``notes``.
    base_dir : str or pathlib.Path, optional
        Where relative data-file paths start: default the directory of ``source`` when
        it names a file, else the current directory.
    """

    def __init__(self, table: dict, source: str, path: str = "", log: list | None = None,
                 *, files: list | None = None, notes: list | None = None, base_dir=None):
        if not isinstance(table, dict):
            raise ProblemError(f"expected a table, got {_typename(table)}", source=source,
                               key=path or None)
        self.table = table
        self.source = source
        self.path = path
        self._seen: set[str] = set()
        self.log = log
        self.files = [] if files is None else files
        self.notes = [] if notes is None else notes
        if base_dir is None:
            base_dir = Path(source).parent if Path(source).is_file() else Path(".")
        self.base_dir = Path(base_dir)

    def _sub(self, table, path: str) -> Reader:
        return Reader(table, self.source, path, self.log, files=self.files, notes=self.notes,
                      base_dir=self.base_dir)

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
        if c.get("doc"):
            parts.append(c["doc"])
        self.log.append((re.sub(r"\[\d+\]", "[]", self.key(name)), kind,
                         REQUIRED if default is _MISSING else default, "; ".join(parts)))

    # -- helpers ---------------------------------------------------------
    def key(self, name: str) -> str:
        """Dotted path of ``name`` inside this table.

        Parameters
        ----------
        name : str
            Key inside this table.
        """
        return f"{self.path}.{name}" if self.path else name

    def error(self, name: str | None, message: str) -> ProblemError:
        """A :class:`ProblemError` for key ``name`` (or this table when ``None``).

        Parameters
        ----------
        name, message : str
            The key inside this table (or ``None``) and the message.
        """
        return ProblemError(message, source=self.source,
                            key=self.key(name) if name else (self.path or None))

    def has(self, name: str) -> bool:
        """Whether key ``name`` is in this table (it is not marked as read).

        Parameters
        ----------
        name : str
            Key inside this table.
        """
        return name in self.table

    def _get(self, name: str, default):
        self._seen.add(name)
        if name in self.table:
            return self.table[name]
        if default is _MISSING:
            raise self.error(name, "missing required key")
        return default

    def value(self, name: str, default=_MISSING, *, kind: str = "any", choices=None,
              doc: str = ""):
        """The raw, unchecked value of key ``name``, for a caller that validates it itself.

        Use it for values no typed getter covers (a list mixing names and numbers, a
        string-or-integer); the key is marked as read and logged like every typed getter.

        Parameters
        ----------
        name : str
            Key inside this table.
        default : object, optional
            Returned as is when the key is absent; without it the key is required.
        kind : str, optional
            Type shown in the key reference, e.g. ``"list[str]"`` or ``"str or int"``.
        choices : sequence, optional
            Allowed names, shown in the key reference as ``one of ...`` (not checked).
        doc : str, optional
            Further constraint text for the key reference (not checked).

        Returns
        -------
        object
            The TOML value (or ``default``), unconverted.

        Raises
        ------
        ProblemError
            When the key is required and absent.

        Examples
        --------
        >>> log = []
        >>> r = Reader({"desired": ["unity", 0.5]}, "<dict>", "filter", log)
        >>> r.value("desired", ["unity"], kind="list[str or float]", doc="one per band")
        ['unity', 0.5]
        >>> r.value("delay", "eq9", kind="str or int")
        'eq9'
        >>> log[0]
        ('filter.desired', 'list[str or float]', ['unity'], 'one per band')
        >>> r.value("taps")
        Traceback (most recent call last):
        ...
        synth.errors.ProblemError: <dict>: filter.taps: missing required key
        """
        self._note(name, kind, default, choices=choices, doc=doc)
        return self._get(name, default)

    # -- scalars ---------------------------------------------------------
    def float(self, name: str, default=_MISSING, *, positive: bool = False,
              nonneg: bool = False, min: float | None = None, max: float | None = None,
              below: float | None = None) -> float:
        """A finite real number (TOML integers are accepted).

        Parameters
        ----------
        name, default
            As in :meth:`value`.
        positive, nonneg : bool
            Require ``> 0``, ``>= 0``.
        min, max, below : float, optional
            Require ``>= min``, ``<= max``, ``< below``.
        """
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
        """An integer.

        Parameters
        ----------
        name, default
            As in :meth:`value`.
        min, max : int, optional
            Require ``>= min``, ``<= max``.
        """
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
        """``true`` or ``false``.

        Parameters
        ----------
        name, default
            As in :meth:`value`.
        """
        self._note(name, "bool", default)
        v = self._get(name, default)
        if v is default and default is not _MISSING:
            return v
        if not isinstance(v, bool):
            raise self.error(name, f"expected true or false, got {_typename(v)}")
        return v

    def str(self, name: str, default=_MISSING, *, choices=None) -> str:
        """A string.

        Parameters
        ----------
        name, default, choices
            As in :meth:`value` (``choices`` checked here).
        """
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
        """A 1-D list of finite numbers as a float array.

        Parameters
        ----------
        name, default
            As in :meth:`value`.
        length, min_length : int
            Exact (``None``: any) and least number of values.
        positive, nonneg, increasing : bool
            Require ``> 0``, ``>= 0``, strictly increasing.
        """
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
        """A list of lists of numbers (rows may differ in length when ``ragged``).

        Parameters
        ----------
        name, default
            As in :meth:`value`.
        ragged : bool
            Allow rows of different lengths.
        """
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
        """A required sub-table.

        Parameters
        ----------
        name : str
            Key inside this table.
        """
        v = self._get(name, _MISSING)
        if not isinstance(v, dict):
            raise self.error(name, f"expected a table [{self.key(name)}], got {_typename(v)}")
        return self._sub(v, self.key(name))

    def optional_section(self, name: str) -> Reader | None:
        """A sub-table, or ``None`` when absent.

        Parameters
        ----------
        name : str
            Key inside this table.
        """
        if name not in self.table:
            self._seen.add(name)
            return None
        return self.section(name)

    def sections(self, name: str, default=_MISSING) -> list[Reader]:
        """An array of tables (``[[name]]``).

        Parameters
        ----------
        name, default
            Key inside this table; with any ``default`` an absent key gives ``[]``.
        """
        v = self._get(name, default)
        if v is default and default is not _MISSING:
            return []
        if not isinstance(v, list) or not all(isinstance(t, dict) for t in v):
            raise self.error(name, f"expected an array of tables [[{self.key(name)}]], "
                                   f"got {_typename(v)}")
        return [self._sub(t, self.key(f"{name}[{i}]")) for i, t in enumerate(v)]

    # -- data files --------------------------------------------------------
    def data_file(self, name: str, *, suffixes=None) -> tuple[Path, bytes]:
        """The path named by string key ``name`` and the file's content, recorded in ``files``.

        A relative path starts at :attr:`base_dir`.  The SHA-256 of the content read is
        appended to :attr:`files` as ``(key, path as written, digest)``.

        Parameters
        ----------
        name : str
            Key holding the path.
        suffixes : sequence of str, optional
            Accepted extensions (lower case, with the dot), checked before reading.

        Raises
        ------
        ProblemError
            An unknown extension, a missing or unreadable file (naming key and path).

        Examples
        --------
        >>> r = Reader({"file": "no_such.csv"}, "<dict>", "plant")
        >>> r.data_file("file")
        Traceback (most recent call last):
        ...
        synth.errors.ProblemError: <dict>: plant.file: no such data file 'no_such.csv'
        """
        written = self.str(name)
        path = Path(written)
        if not path.is_absolute():
            path = self.base_dir / path
        if suffixes is not None and path.suffix.lower() not in suffixes:
            raise self.error(name, f"unknown data file extension "
                                   f"{path.suffix or '(none)'!r} of {written!r}: expected one "
                                   f"of {', '.join(suffixes)}")
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            raise self.error(name, f"no such data file {str(path)!r}") from None
        except OSError as exc:
            raise self.error(name, f"cannot read data file {str(path)!r}: {exc}") from None
        self.files.append((self.key(name), written, hashlib.sha256(data).hexdigest()))
        return path, data

    def finish(self) -> None:
        """Raise :class:`ProblemError` for any key that was not read."""
        unknown = sorted(set(self.table) - self._seen)
        if unknown:
            allowed = ", ".join(sorted(self._seen)) or "none"
            raise self.error(unknown[0], f"unknown key (allowed here: {allowed})")
