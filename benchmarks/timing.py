"""Best-of-N timing: wall clock (``time.perf_counter``) and process CPU (``time.process_time``).

The minimum over repeats is the least noisy estimate of a cost on a shared machine
(other processes only ever add time); the median is kept to show the spread.  The CPU
time of the process is what the code costs when it has a core to itself; wall time minus
CPU time is (mostly) waiting for a core the other agents hold, or threads working in
parallel when CPU exceeds wall.
"""

from __future__ import annotations

import statistics
import time

__all__ = ["Timed", "best_of"]


class Timed(dict):
    """``{"min_s", "median_s", "max_s", "repeats", "min_cpu_s"}`` (wall seconds; the least
    CPU time of this process, all threads, over the repeats; and ``"samples_s"`` for up to 10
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
    samples, cpu = [], []
    value = None
    for _ in range(repeats):
        if setup is not None:
            setup()
        c0 = time.process_time()
        t0 = time.perf_counter()
        value = fn()
        samples.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    out = Timed(min_s=min(samples), median_s=statistics.median(samples), max_s=max(samples),
                repeats=repeats, min_cpu_s=min(cpu))
    if repeats <= 10:
        out["samples_s"] = samples
    out.value = value
    return out
