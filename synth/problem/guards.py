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

__all__ = ["DEFAULT_MAX_MEMORY_GB", "ENV", "Size", "check_sizes", "max_memory_gb",
           "array_bytes", "largest"]

#: Default limit of one estimate, in GB (1e9 bytes).
DEFAULT_MAX_MEMORY_GB = 4.0
#: Environment variable overriding the default.
ENV = "SYNTH_MAX_MEMORY_GB"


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
