"""Best-of-N wall-clock timing (``time.perf_counter``).

The minimum over repeats is the least noisy estimate of a cost on a shared machine
(other processes only ever add time); the median is kept to show the spread.
"""

from __future__ import annotations

import statistics
import time

__all__ = ["Timed", "best_of"]


class Timed(dict):
    """``{"min_s", "median_s", "max_s", "repeats"}`` (and ``"samples_s"`` for up to 10
    repeats) plus the last return value
    in :attr:`value` (not part of the JSON)."""

    value = None


def best_of(fn, repeats: int, *, setup=None) -> Timed:
    """Time ``fn()`` ``repeats`` times; ``setup()`` (untimed) runs before each call.

    Examples
    --------
    >>> t = best_of(lambda: sum(range(100)), 3)
    >>> t["repeats"], t.value, t["min_s"] <= t["median_s"] <= t["max_s"]
    (3, 4950, True)
    """
    if repeats < 1:
        raise ValueError(f"repeats: expected >= 1, got {repeats}")
    samples = []
    value = None
    for _ in range(repeats):
        if setup is not None:
            setup()
        t0 = time.perf_counter()
        value = fn()
        samples.append(time.perf_counter() - t0)
    out = Timed(min_s=min(samples), median_s=statistics.median(samples), max_s=max(samples),
                repeats=repeats)
    if repeats <= 10:
        out["samples_s"] = samples
    out.value = value
    return out
