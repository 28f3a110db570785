"""Every method of a task, end to end: the benchmark any task gets without writing one.

A task discovered by :func:`synth.tasks.available_tasks` that has no dedicated solver case
in :mod:`benchmarks.solver` is measured here: ``synthesize(problem, method=m,
evaluate=False)`` for each of its ``METHODS`` on its first shipped problem file, best of a
few repeats, with the status and objective of each (a method the problem does not admit
is reported with its error, not timed).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from .timing import best_of

__all__ = ["first_problem", "task_methods"]

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


def first_problem(task: str) -> Path | None:
    """The task's paper problem: the first ``problems/*.toml`` of that ``task`` whose ``name``
    starts with ``seed`` (a paper's model), else the first of that task (None: none)."""
    found = []
    for f in sorted(PROBLEMS.glob("*.toml")):
        with open(f, "rb") as fh:
            raw = tomllib.load(fh)
        if raw.get("task") == task:
            found.append((not str(raw.get("name", "")).startswith("seed"), f))
    return min(found)[1] if found else None


def task_methods(task: str, quick: bool = False) -> dict:
    """``{"kind": "methods", "problem", "methods": {method: timing or error}}``."""
    import synth
    from synth.tasks import get_task

    path = first_problem(task)
    if path is None:
        return {"kind": "methods", "problem": None, "methods": {},
                "notes": [f"no problem file in problems/ names task {task!r}"]}
    problem = synth.load_problem(path)
    out = {}
    for method in get_task(task).METHODS:
        try:
            t = best_of(lambda m=method: synth.synthesize(problem, method=m, evaluate=False),
                        1 if quick else 3)
        except (ValueError, synth.ProblemError) as exc:
            out[method] = {"error": str(exc)}
            continue
        d = t.value
        out[method] = {**{k: v for k, v in t.items() if k != "samples_s"},
                       "status": d.status, "objective": d.objective}
    return {"kind": "methods", "problem": path.name, "methods": out}
