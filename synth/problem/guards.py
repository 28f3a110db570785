"""Resource guards: the sizes a problem implies, checked before anything is allocated.

A problem file's integers (grid points, ``S_omega``, ``S_d``, taps, frequency samples,
record lengths, periods) and durations fix how large the arrays of the design, the
certificate and the evaluation become.  A task may declare them through the optional
contract function ``sizes(spec)`` (docs/tasks/adding-a-task.md), which returns
:class:`Size` estimates -- computed from the specification alone, allocating nothing.
:func:`check_sizes` (called by :func:`synth.problem.load_problem`, right after parsing
and cross-checking) stops a run whose estimate exceeds the limit with a
:class:`~synth.errors.ProblemError` naming the key, the estimate and the limit.

The limit
---------
``DEFAULT_MAX_MEMORY_GB`` (4 GB) for the largest single estimate, overridden by the
environment variable ``SYNTH_MAX_MEMORY_GB`` and, above it, by the ``max_memory_gb``
argument of :func:`synth.synthesize` / :func:`synth.problem.load_problem` or the
``--max-memory-gb`` option of ``synth design | batch | check``.  ``0`` (or ``inf``)
disables the guard.

Measured data
-------------
A plant's measured frequency responses are read when the problem is parsed; their number of
points then fixes what a design forms from them.  :func:`measured_sizes` turns a task's
per-point arrays into estimates: the arrays of one value per measured point (every member of a
family at once), and each *points x grid* array (the points by the delay grid ``d`` of
``F(z, d)``, by the taps of a fit, ...).  An evaluation over the points runs in chunks of
frequencies (:func:`chunk_rows`, :data:`CHUNK_BYTES`; e.g.
:func:`synth.certify.measured_checks.worst_over_chunks`), so a chunked points x grid array
counts one chunk; one a design forms whole (a constraint per point and delay) counts whole.

Examples
--------
>>> check_sizes([Size("filter.s_d", 101 * 1_000_000_001 * 8, "the F(z, d) grid")],
...             source="f.toml", limit_gb=4.0)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
synth.errors.ProblemError: f.toml: filter.s_d: the F(z, d) grid needs about 808 GB ...
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from dataclasses import dataclass

from ..errors import ProblemError

__all__ = ["DEFAULT_MAX_MEMORY_GB", "ENV", "CHUNK_BYTES", "POINT_ARRAYS", "Size", "PointGrid",
           "check_sizes", "max_memory_gb", "array_bytes", "largest", "chunk_rows",
           "measured_points", "measured_sizes"]

#: Default limit of one estimate, in GB (1e9 bytes).
DEFAULT_MAX_MEMORY_GB = 4.0
#: Environment variable overriding the default.
ENV = "SYNTH_MAX_MEMORY_GB"
#: Bytes of one array of a chunk of an evaluation over measured points (:func:`chunk_rows`).
CHUNK_BYTES = 32e6
#: Complex arrays of one value per measured point alive at once (the data, the loops closed
#: on them, nominal and worst, and the temporaries of a chunk of their evaluation).
POINT_ARRAYS = 12


@dataclass(frozen=True)
class Size:
    """One estimate: the key that drives it, the bytes it implies, and what it is.

    Attributes
    ----------
    key : str
        Dotted key of the problem file whose value makes the estimate large.
    bytes : float
        Estimated memory of the largest array (or set of arrays alive at once).
    what : str
        What is allocated, in words (e.g. ``"the F(z, d) verification grid"``).
    """

    key: str
    bytes: float
    what: str


def array_bytes(*dims, itemsize: int = 16) -> float:
    """Bytes of an array of shape ``dims`` (complex128 by default), as a float (no overflow).

    Parameters
    ----------
    *dims : int or float
        The array's shape.
    itemsize : int
        Bytes per element.

    Examples
    --------
    >>> array_bytes(1000, 1000)
    16000000.0
    """
    n = 1.0
    for d in dims:
        n *= max(float(d), 0.0)
    return n * itemsize


def largest(dims: dict) -> str:
    """The key of the largest dimension (the one to name when their product is too large).

    Parameters
    ----------
    dims : dict
        ``{key: size}``.

    Examples
    --------
    >>> largest({"filter.s_omega": 101, "filter.s_d": 1_000_000_001})
    'filter.s_d'
    """
    return max(dims, key=lambda k: float(dims[k]))


def max_memory_gb(override: float | None = None) -> float:
    """The limit in GB: ``override``, else ``$SYNTH_MAX_MEMORY_GB``, else the default.

    Parameters
    ----------
    override : float, optional
        The limit in GB (e.g. ``--max-memory-gb``); ``None``: the environment's or the default.

    Raises
    ------
    ValueError
        The environment variable is not a non-negative number.
    """
    if override is not None:
        value, where = override, "max_memory_gb"
    elif os.environ.get(ENV, "").strip():
        value, where = os.environ[ENV], ENV
    else:
        return DEFAULT_MAX_MEMORY_GB
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: expected a number of GB, got {value!r}") from None
    if not v >= 0:
        raise ValueError(f"{where}: expected a number of GB >= 0, got {value!r}")
    return v


def _gb(b: float) -> str:
    return f"{b / 1e9:.3g} GB" if b >= 1e8 else f"{b / 1e6:.3g} MB"


def check_sizes(sizes: Iterable[Size], *, source: str | None = None,
                limit_gb: float | None = None) -> None:
    """Raise :class:`~synth.errors.ProblemError` for the first estimate above the limit.

    Parameters
    ----------
    sizes : iterable of Size
    source : str, optional
        The problem file, for the message.
    limit_gb : float, optional
        The limit (default :func:`max_memory_gb`); 0 or inf disables the check.
    """
    limit = max_memory_gb(limit_gb)
    if limit == 0 or math.isinf(limit):
        return
    for s in sizes:
        b = float(s.bytes)
        if not math.isfinite(b) or b > limit * 1e9:
            est = "an unbounded amount" if not math.isfinite(b) else f"about {_gb(b)}"
            raise ProblemError(f"{s.what} needs {est} (estimate), above the limit of "
                               f"{limit:g} GB ({ENV} or --max-memory-gb to change it)",
                               source=source, key=s.key)


def chunk_rows(row_bytes: float, *, budget: float | None = None) -> int:
    """Frequencies per chunk: as many rows of ``row_bytes`` as fit in ``budget`` (at least 1).

    Parameters
    ----------
    row_bytes : float
        Bytes of one frequency's row of the largest array of the evaluation.
    budget : float, optional
        Bytes of one chunk of that array (default :data:`CHUNK_BYTES`, read at each call).

    Examples
    --------
    >>> chunk_rows(161 * 16, budget=32e6)
    12422
    >>> chunk_rows(1e12, budget=32e6)
    1
    """
    b = CHUNK_BYTES if budget is None else budget
    if not math.isfinite(b):
        return 2**62
    return max(1, int(b // max(float(row_bytes), 1.0)))


def measured_points(plant) -> tuple[int, ...]:
    """The number of points of each measurement of ``plant`` (``()`` without one).

    Parameters
    ----------
    plant : object
        A parsed plant (model, measurement, family, model with its measurement), or a
        sequence of measurements.

    Examples
    --------
    >>> from synth.measured import MeasuredResponse
    >>> measured_points(MeasuredResponse([0.0, 10.0, 20.0], [1.0, 0.5, 0.2]))
    (3,)
    """
    from ..measured.family import measurements_of

    members = plant if isinstance(plant, tuple | list) else measurements_of(plant)
    return tuple(len(m) for m in members)


@dataclass(frozen=True)
class PointGrid:
    """A *points x grid* array a design forms from measured points (:func:`measured_sizes`).

    Attributes
    ----------
    what : str
        The array, in words (e.g. ``"eq. (21) on data over the d grid"``).
    columns : int
        Values per measured point (the grid's size).
    chunked : bool
        Evaluated in chunks of frequencies (one chunk alive) or formed whole.
    arrays : int
        Arrays of that shape alive at once.
    itemsize : int
        Bytes per value (16: complex128).
    key : str, optional
        The key that sets ``columns``, named when it is the larger factor.
    """

    what: str
    columns: int
    chunked: bool = True
    arrays: int = 4
    itemsize: int = 16
    key: str | None = None


def measured_sizes(plant, grids=(), *, key: str = "plant.measured",
                   point_arrays: int = POINT_ARRAYS) -> list[Size]:
    """Estimates of the arrays formed from the measured points of ``plant``.

    One estimate for the arrays of one value per point (``point_arrays`` complex arrays over
    every member's points at once), then one per :class:`PointGrid`: ``arrays`` arrays of a
    member's ``points x columns`` (its largest member), one chunk of :func:`chunk_rows`
    rows for a chunked one.  The words name the array's shape and its file.

    Parameters
    ----------
    plant : object
        A parsed plant, or a sequence of measurements (:func:`measured_points`); without a
        measurement: no estimate.
    grids : sequence of PointGrid
    key : str
        The problem-file key of the measured data, named when the points are the larger
        factor.
    point_arrays : int
        Complex arrays of one value per point alive at once.

    Examples
    --------
    >>> import numpy as np
    >>> from synth.measured import MeasuredResponse
    >>> m = MeasuredResponse(np.linspace(0.0, 100.0, 1000), np.ones(1000))
    >>> [s.bytes for s in measured_sizes(m, [PointGrid("F(z, d)", 161, chunked=False)])]
    [192000.0, 10304000.0]
    """
    n = measured_points(plant)
    if not n:
        return []
    total, big = sum(n), max(n)
    out = [Size(key, array_bytes(total, point_arrays),
                f"the arrays of the measured points ({point_arrays} x {total} complex values, "
                f"{_members(n)})")]
    for g in grids:
        rows = min(big, chunk_rows(g.columns * g.itemsize)) if g.chunked else big
        k = key if g.key is None or big >= g.columns else g.key
        kind = "complex" if g.itemsize == 16 else "real"
        chunks = "" if rows == big else f", chunks of the {big} measured points"
        out.append(Size(k, g.arrays * array_bytes(rows, g.columns, itemsize=g.itemsize),
                        f"{g.what} ({g.arrays} arrays of {rows} x {g.columns} {kind} "
                        f"values{chunks})"))
    return out


def _members(n) -> str:
    return f"{len(n)} measurements" if len(n) > 1 else "one measurement"
