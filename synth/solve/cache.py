"""Per-process reuse of parametrised (DPP) CVXPY problems across items of the same structure.

A design builds its :class:`cvxpy.Problem` with :class:`cvxpy.Parameter` s for what changes
between items (a plant's bounds, a right-hand side) and asks :func:`cached` for it under a
*structure key* (everything the compiled problem depends on besides the parameters).  The
first call builds it; later calls in the same process return the same object, so cvxpy
re-applies its cached canonicalisation and only the parameter values change.  Every solve
still goes through :func:`synth.solve.solve`.

Reuse is on unless the environment variable ``SYNTH_PROBLEM_REUSE`` is ``0`` (or ``off``,
``false``, ``no``), or inside :func:`disabled`: then every call builds a fresh problem (the
benchmarks' *cold* path).  A re-used problem gives the same optimum as a fresh one: the data
handed to the solver are the same (tests/test_problem_cache.py).
"""

from __future__ import annotations

import os
from collections import OrderedDict
from contextlib import contextmanager

__all__ = ["cached", "clear", "disabled", "reuse_enabled", "ENV", "MAX_ENTRIES"]

#: The switch: ``SYNTH_PROBLEM_REUSE=0`` builds every problem afresh.
ENV = "SYNTH_PROBLEM_REUSE"
#: Problems kept per process (least recently used dropped first).
MAX_ENTRIES = 64

_CACHE: OrderedDict = OrderedDict()
_DISABLED = [0]


def reuse_enabled() -> bool:
    """Whether :func:`cached` re-uses problems (the environment switch and :func:`disabled`).

    Examples
    --------
    >>> with disabled():
    ...     reuse_enabled()
    False
    """
    if _DISABLED[0]:
        return False
    return os.environ.get(ENV, "1").strip().lower() not in ("0", "off", "false", "no")


def cached(key, build):
    """``build()`` once per ``key`` and process (when reuse is on), else afresh.

    Parameters
    ----------
    key : hashable
        The structure key: a task prefix and everything ``build`` bakes in as constants.
    build : callable
        ``() -> object`` (typically ``(problem, parameters...)``).

    Examples
    --------
    >>> calls = []
    >>> def build():
    ...     calls.append(1)
    ...     return object()
    >>> cached(("doctest", 1), build) is cached(("doctest", 1), build), len(calls)
    (True, 1)
    >>> with disabled():
    ...     _ = cached(("doctest", 1), build)
    >>> len(calls)
    2
    """
    if not reuse_enabled():
        return build()
    hit = _CACHE.get(key)
    if hit is None:
        hit = _CACHE[key] = build()
        while len(_CACHE) > MAX_ENTRIES:
            _CACHE.popitem(last=False)
    else:
        _CACHE.move_to_end(key)
    return hit


def clear() -> None:
    """Forget every cached problem of this process."""
    _CACHE.clear()


@contextmanager
def disabled():
    """Build fresh problems inside the block (and leave the cache as it was)."""
    _DISABLED[0] += 1
    try:
        yield
    finally:
        _DISABLED[0] -= 1
