"""Per-thread reuse of parametrised (DPP) CVXPY problems across items of the same structure.

A design builds its :class:`cvxpy.Problem` with :class:`cvxpy.Parameter` s for what changes
between items (a plant's bounds, a right-hand side) and asks :func:`cached` for it under a
*structure key* (everything the compiled problem depends on besides the parameters).  The
first call builds it; later calls in the same thread return the same object, so cvxpy
re-applies its cached canonicalisation and only the parameter values change.  Every solve
still goes through :func:`synth.solve.solve`.

Threads: each thread has its own cache (a :class:`threading.local`), so two threads never
set the parameters of, or solve, one problem object at once; a worker of several threads
re-uses problems as a single-threaded one does, one set per thread.

Items: :func:`begin_item` (called where a batch item starts, :func:`synth.batch.item.
design_one`) makes the next hit of every problem of the thread drop the solver state cvxpy
keeps for it (``Problem._solver_cache``: the Clarabel solver updated in place on a re-solve,
the previous iterate SCS or OSQP warm-start from).  An item's first solve of a re-used problem
then builds its solver afresh, as a fresh process would, and its result is the same to the
last bit whatever the items run before it in the process: the compiled data are the same
(cvxpy's cached path and its first compilation end in the same ``solver.apply`` of the same
parameter program), and only the solver's state differed -- Clarabel's ``update`` re-scales
the new data by the product of its equilibration scalings where the solver's construction
scaled the data by each Ruiz iteration's in turn, which differs in the last bits (a few ulp in
the solution, 7e-9 relative in a flat maximum's location).

Reuse is on unless the environment variable ``SYNTH_PROBLEM_REUSE`` is ``0`` (or ``off``,
``false``, ``no``), or inside :func:`disabled`: then every call builds a fresh problem (the
benchmarks' *cold* path).  A re-used problem gives the same optimum as a fresh one
(tests/test_problem_cache.py).
"""

from __future__ import annotations

import os
import threading
from collections import OrderedDict
from contextlib import contextmanager

__all__ = ["cached", "clear", "disabled", "begin_item", "reuse_enabled", "ENV", "MAX_ENTRIES"]

#: The switch: ``SYNTH_PROBLEM_REUSE=0`` builds every problem afresh.
ENV = "SYNTH_PROBLEM_REUSE"
#: Problems kept per thread (least recently used dropped first).
MAX_ENTRIES = 64


class _State(threading.local):
    """One thread's cache: ``entries`` (key -> built object), the keys whose solver state is
    to be dropped at their next hit (``stale``), and the :func:`disabled` depth."""

    def __init__(self):
        self.entries: OrderedDict = OrderedDict()
        self.stale: set = set()
        self.disabled = 0


_STATE = _State()


def reuse_enabled() -> bool:
    """Whether :func:`cached` re-uses problems (the environment switch and :func:`disabled`).

    Examples
    --------
    >>> with disabled():
    ...     reuse_enabled()
    False
    """
    if _STATE.disabled:
        return False
    return os.environ.get(ENV, "1").strip().lower() not in ("0", "off", "false", "no")


def _problems(obj):
    """The :class:`cvxpy.Problem` s of a built object: itself, the items of a tuple or list,
    or the attributes of an instance (the forms the designs cache)."""
    import cvxpy as cp

    if isinstance(obj, cp.Problem):
        return [obj]
    if isinstance(obj, tuple | list):
        items = obj
    else:
        items = list(getattr(obj, "__dict__", {}).values())
    return [p for p in items if isinstance(p, cp.Problem)]


def _forget_solver_state(obj) -> None:
    """Drop the solver state cvxpy keeps for each problem of ``obj`` (its compiled
    canonicalisation stays)."""
    for problem in _problems(obj):
        problem._solver_cache = {}


def cached(key, build):
    """``build()`` once per ``key`` and thread (when reuse is on), else afresh.

    Parameters
    ----------
    key : hashable
        The structure key: a task prefix and everything ``build`` bakes in as constants.
    build : callable
        ``() -> object`` (typically ``(problem, parameters...)``, or an object holding the
        problem as an attribute).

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
    state = _STATE
    hit = state.entries.get(key)
    if hit is None:
        hit = state.entries[key] = build()
        state.stale.discard(key)
        while len(state.entries) > MAX_ENTRIES:
            state.stale.discard(state.entries.popitem(last=False)[0])
    else:
        state.entries.move_to_end(key)
        if key in state.stale:
            state.stale.discard(key)
            _forget_solver_state(hit)
    return hit


def begin_item() -> None:
    """A new item starts in this thread: each cached problem's next hit starts from a fresh
    solver (its result then does not depend on the items before).

    Examples
    --------
    >>> import cvxpy as cp
    >>> p = cp.Parameter(value=1.0)
    >>> x = cp.Variable()
    >>> build = lambda: cp.Problem(cp.Minimize(cp.square(x - p)))
    >>> _ = cached(("doctest", "item"), build).solve(solver="CLARABEL")
    >>> list(cached(("doctest", "item"), build)._solver_cache)
    ['CLARABEL']
    >>> begin_item()
    >>> cached(("doctest", "item"), build)._solver_cache
    {}
    """
    _STATE.stale = set(_STATE.entries)


def clear() -> None:
    """Forget every cached problem of this thread."""
    _STATE.entries.clear()
    _STATE.stale.clear()


@contextmanager
def disabled():
    """Build fresh problems inside the block, in this thread (and leave the cache as it
    was)."""
    _STATE.disabled += 1
    try:
        yield
    finally:
        _STATE.disabled -= 1
