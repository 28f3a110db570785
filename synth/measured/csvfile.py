"""CSV files of measured data: a header naming the columns, one row per frequency or sample.

:func:`read_csv` is the CSV reader of :mod:`synth.measured.readers`: optional ``#``
comment lines and blank lines, then a header of known column names, then rows of numbers
(every field read by ``float``).  Its errors name the file, the column and the line
(counting from 1 with the header), as :func:`finite_columns` does for a non-finite value.

Memory: the parse holds every line and every field as a Python string, then every number as
a Python float, before the array is made -- far more than the file.  :func:`parse_estimate`
counts the file's lines and fields in its bytes (``bytes.count``: no decoding, nothing
allocated) and estimates the parse's peak from :data:`PARSE_BYTES_PER_FIELD` and
:data:`PARSE_BYTES_PER_BYTE`; :func:`read_csv` refuses a file whose estimate is above the
limit of the resource guards (:func:`synth.problem.guards.max_memory_gb`:
``SYNTH_MAX_MEMORY_GB``, ``--max-memory-gb``) before parsing it, so that a file too large to
read stops with a one-line error instead of exhausting the memory before the task's own
size guards run.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ProblemError

__all__ = ["finite_columns", "parse_estimate", "read_csv", "PARSE_BYTES_PER_FIELD",
           "PARSE_BYTES_PER_BYTE"]

#: Peak bytes of the parse per field (a number; ``fields = commas + lines``) and per byte of
#: the file, on top of the file's own bytes.  Measured (tracemalloc, 200 000-line files) at
#: 182 bytes a field, 9.5 a byte of ``f_hz,re,im`` rows of 17-digit numbers (546 bytes a
#: line); 162 a field of ``f_hz,re,im,std`` (647 a line); 160 a field, 24.6 a byte of
#: ``u,y`` rows of ``%.3f`` numbers (320 a line); 97 a field of one-digit numbers (their
#: strings are interned).  ``160 * fields + 2 * bytes`` is within 0.95-1.2 of the first
#: three and above the last: an estimate, not a bound.
PARSE_BYTES_PER_FIELD = 160
PARSE_BYTES_PER_BYTE = 2


def parse_estimate(data: bytes) -> tuple[int, float]:
    """The lines of a CSV file's bytes and the estimated peak memory of parsing them (bytes).

    Counts newlines and commas (:meth:`bytes.count`), parses nothing.

    Parameters
    ----------
    data : bytes
        The file's content.

    Returns
    -------
    lines : int
        Lines of the file (comments and the header included).
    estimate : float
        ``PARSE_BYTES_PER_FIELD * (commas + lines) + PARSE_BYTES_PER_BYTE * len(data)``.

    Examples
    --------
    >>> parse_estimate(b"u,y\\n1,2\\n3,4\\n")
    (3, 984.0)
    """
    lines = data.count(b"\n") + (1 if data and not data.endswith(b"\n") else 0)
    fields = data.count(b",") + lines
    return lines, float(PARSE_BYTES_PER_FIELD * fields + PARSE_BYTES_PER_BYTE * len(data))


def _check_memory(source, data: bytes) -> None:
    """Refuse, before parsing, a file whose parse would need more than the guards' limit."""
    # synth.problem imports this module (its loader reads measured data): not at the top
    from ..problem.guards import ENV, max_memory_gb

    limit = max_memory_gb()
    if limit == 0 or math.isinf(limit):
        return
    lines, estimate = parse_estimate(data)
    if estimate > limit * 1e9:
        raise _fail(source, f"{lines} lines ({len(data) / 1e6:.3g} MB): parsing them needs "
                            f"about {estimate / 1e9:.3g} GB (estimate), above the limit of "
                            f"{limit:g} GB ({ENV} or --max-memory-gb to change it)")


def _fail(source, message):
    return ProblemError(message, source=str(source))


def read_csv(source, data: bytes, allowed_sets) -> tuple[dict, callable]:
    """Columns of a CSV file as float arrays, and the ``row(i)`` labeller (file lines).

    A file whose parse would need more memory than the resource guards allow
    (:func:`parse_estimate`, :func:`synth.problem.guards.max_memory_gb`) is refused first.

    Parameters
    ----------
    source : str
        The file, for messages.
    data : bytes
        Its content (UTF-8, an optional byte-order mark).
    allowed_sets : sequence of tuples
        The column names the caller knows (any of them may head the file).

    Examples
    --------
    >>> cols, row = read_csv("a.csv", b"# stage\\nu,y\\n1,2\\n3,4\\n", [("u", "y")])
    >>> cols["y"].tolist(), row(1)
    ([2.0, 4.0], 'line 4')
    """
    _check_memory(source, data)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise _fail(source, f"expected a UTF-8 text CSV file: {exc}") from None
    lines = text.splitlines()
    k = 0
    while k < len(lines) and (not lines[k].strip() or lines[k].lstrip().startswith("#")):
        k += 1
    if k == len(lines):
        raise _fail(source, "expected a header line naming the columns, got no data")
    header = [h.strip() for h in lines[k].split(",")]
    known = sorted({c for s in allowed_sets for c in s})
    for h in header:
        if h not in known:
            raise _fail(source, f"line {k + 1}: unknown column {h!r} (known: "
                                f"{', '.join(known)})")
    if len(set(header)) != len(header):
        raise _fail(source, f"line {k + 1}: repeated column names in {header}")
    body, line_no = [], []
    for j in range(k + 1, len(lines)):
        line = lines[j].strip()
        if line and not line.startswith("#"):
            body.append(line)
            line_no.append(j + 1)
    arr = _csv_numbers(source, body, line_no, header)
    cols = {h: arr[:, i] for i, h in enumerate(header)}
    return cols, (lambda i: f"line {line_no[i]}" if i < len(line_no) else f"row {i}")


def _csv_numbers(source, body, line_no, header) -> np.ndarray:
    """The data lines ``body`` (file lines ``line_no``) as a ``(rows, columns)`` float array.

    Every field is read by ``float`` (correctly rounded; it ignores the blanks around a
    field).  Well-formed data are read in one pass over the joined lines; otherwise the pass
    line by line names the first line with a wrong field count or a field that is not a
    number.
    """
    n = len(header)
    if body and all(line.count(",") == n - 1 for line in body):
        try:
            return np.array(list(map(float, ",".join(body).split(","))),
                            dtype=float).reshape(len(body), n)
        except ValueError:
            pass  # the line-by-line pass below says where
    rows = []
    for line, no in zip(body, line_no, strict=True):
        fields = [x.strip() for x in line.split(",")]
        if len(fields) != n:
            raise _fail(source, f"line {no}: expected {n} fields ({','.join(header)}), got "
                                f"{len(fields)}")
        vals = []
        for name, x in zip(header, fields, strict=True):
            try:
                vals.append(float(x))
            except ValueError:
                raise _fail(source, f"{name}: line {no}: expected a number, got {x!r}") from None
        rows.append(vals)
    return np.array(rows, dtype=float).reshape(len(rows), n)


def finite_columns(source, cols, names, row) -> None:
    """Name the exact column and row of a non-finite value.

    Parameters
    ----------
    source : str
        The file.
    cols : dict
        Column name -> values (:func:`read_csv`).
    names : sequence of str
        The columns to check.
    row : callable
        ``row(i)`` names data row ``i``.
    """
    for c in names:
        bad = ~np.isfinite(cols[c])
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise _fail(source, f"{c}: {row(i)}: expected finite values, got {cols[c][i]}")
