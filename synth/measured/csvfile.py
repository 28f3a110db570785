"""CSV files of measured data: a header naming the columns, one row per frequency or sample.

:func:`read_csv` is the CSV reader of :mod:`synth.measured.readers`: optional ``#``
comment lines and blank lines, then a header of known column names, then rows of numbers
(every field read by ``float``).  Its errors name the file, the column and the line
(counting from 1 with the header), as :func:`finite_columns` does for a non-finite value.
"""

from __future__ import annotations

import numpy as np

from ..errors import ProblemError

__all__ = ["finite_columns", "read_csv"]


def _fail(source, message):
    return ProblemError(message, source=str(source))


def read_csv(source, data: bytes, allowed_sets) -> tuple[dict, callable]:
    """Columns of a CSV file as float arrays, and the ``row(i)`` labeller (file lines).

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
