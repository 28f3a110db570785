"""One batch item: design one problem file and the files to store; what may be skipped.

:func:`design_one` is the one function every executor runs (in this process, a process
pool, a Dask worker); it returns an :class:`ItemOutput` whose files the batch's own process
writes.  :func:`cached` finds a stored result that can be reused, :func:`design_key` the
design digest under which items share one design
(:func:`synth.tasks.runner.design_digest`).
"""

from __future__ import annotations

import enum
import json
import pickle
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ProblemError, SynthesisError
from .table import error_row, summary_row

__all__ = ["ItemKind", "ItemOutput", "cached", "design_key", "design_one"]


class ItemKind(enum.StrEnum):
    """What became of one problem file of a batch."""

    #: Designed (or given the design it shares) and its JSON written, certified or not
    #: (a solver that stopped without an answer included: status ``solver_error``; a run
    #: that crashed: status ``error``).
    DONE = "done"
    #: A stored result matched; nothing run, nothing written.
    CACHED = "cached"
    #: The problem file is wrong (:class:`~synth.errors.ProblemError` on loading): no JSON.
    BAD_INPUT = "bad_input"
    #: The design stopped with an error (a bad value met late, a bug in a task): no JSON.
    ERROR = "error"


@dataclass
class ItemOutput:
    """What :func:`design_one` returns: the item's outcome and its files, not yet written.

    ``row`` is the summary row (:func:`~synth.batch.table.summary_row`; None for bad input),
    ``error`` the message of a bad input or an error, ``files`` ``{name: text or bytes}``
    in the order to write them, ``designed`` the item's
    :class:`~synth.tasks.contract.Designed` when it leads a shared design (None when it
    cannot be passed on).
    """

    kind: ItemKind
    row: dict | None = None
    error: str | None = None
    files: dict = field(default_factory=dict)
    designed: Any = None
    shared_with: str | None = None

    @classmethod
    def failure(cls, stem: str, error: str, task: str = "?") -> ItemOutput:
        """An item that stopped with ``error`` (kind :attr:`ItemKind.ERROR`).

        Parameters
        ----------
        stem : str
            The problem file's name without ``.toml``.
        error : str
            What stopped it.
        task : str
            The problem's task, when known.
        """
        return cls(ItemKind.ERROR, row=error_row(stem, task), error=error)


def _figure(design) -> bytes:
    import io

    import matplotlib.pyplot as plt

    fig = design.plot()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def _passable(designed):
    """``designed`` if it pickles (the followers get it through a pipe), else None."""
    if designed is None:
        return None
    try:
        pickle.dumps(designed)
    except Exception:  # artifacts that do not pickle: the followers design afresh
        return None
    return designed


def design_one(path, method: str, solver: str, plots: bool, evaluate: bool = True,
               shared: dict | None = None, lead: bool = False) -> ItemOutput:
    """One batch item: design one problem file; the files to store, not yet written.

    ``path`` is a problem file or an already loaded :class:`~synth.problem.Problem` (the
    Dask executor loads it in the client, so the workers need not see the client's files).
    ``shared`` (``{"with": stem, "digest": ..., "designed": Designed}``) skips the design
    and the certificate: those of the item ``with``; ``lead``: this item's design will be
    shared, return it in ``designed``.  A solver that stops without an answer
    (:class:`~synth.errors.SynthesisError`) still gives the item's JSON:
    :func:`~synth.tasks.runner.failed_design`, status ``solver_error`` (not certified); so
    does any other exception of the run (a bug), with status ``error`` (the batch then exits
    3, :attr:`~synth.batch.report.BatchReport.exit_code`).  The item starts the thread's
    re-used problems with fresh solvers (:func:`synth.solve.cache.begin_item`): its JSON is
    a fresh process's, whatever ran before it.

    Parameters
    ----------
    path : str, Path or Problem
        The problem.
    method, solver : str
        The design method and the cvxpy solver.
    plots : bool
        Also return the design's figure (``<stem>.png``), before the JSON.
    evaluate : bool
        Run the task's evaluation.
    shared : dict or None
        The design to reuse, as above.
    lead : bool
        Whether followers wait for this item's design.

    Returns
    -------
    ItemOutput
        The outcome, its summary row and the files ``{name: text or bytes}``.
    """
    import matplotlib

    matplotlib.use("Agg")
    from ..problem import Problem, load_problem
    from ..solve import cache, check_solver
    from ..tasks import get_task
    from ..tasks.runner import failed_design, run

    cache.begin_item()
    stem = path.stem if isinstance(path, Problem) else Path(path).stem
    t0 = time.perf_counter()
    try:
        problem = load_problem(path)
    except ProblemError as exc:
        return ItemOutput(ItemKind.BAD_INPUT, error=str(exc))
    task = get_task(problem.task)
    try:
        solver = check_solver(solver)
        design = run(task, problem, method=method, solver=solver, evaluate=evaluate,
                     reuse=None if shared is None else shared["designed"])
        designed = design.artifacts["designed"]
    except SynthesisError as exc:  # a solver stopped: the item's JSON says which solve and why
        design = failed_design(task, problem, exc, method=method, solver=solver,
                               seconds=time.perf_counter() - t0)
        designed = None
    except (ProblemError, ValueError, TypeError) as exc:
        return ItemOutput.failure(stem, str(exc), task=problem.task)
    except Exception as exc:  # noqa: BLE001 -- a crash: the item's JSON says so, the batch goes on
        design = failed_design(task, problem, exc, method=method, solver=solver,
                               seconds=time.perf_counter() - t0, status="error")
        designed = None
    d = design.to_dict()
    if shared is not None:
        d["shared_design"] = {"with": shared["with"], "digest": shared["digest"]}
    files: dict = {}
    if plots and design.values:  # before the JSON: a stored JSON means its figure is stored
        # too (a failed solve, with nothing designed, has none)
        files[f"{stem}.png"] = _figure(design)
    files[f"{stem}.json"] = json.dumps(d, indent=2)
    with_ = None if shared is None else shared["with"]
    note = f"design of {with_}" if with_ is not None else ""
    return ItemOutput(ItemKind.DONE, row=summary_row(stem, d, time.perf_counter() - t0, note),
                      files=files, designed=_passable(designed) if lead else None,
                      shared_with=with_)


def design_key(path: Path, method: str, solver: str) -> str | None:
    """:func:`~synth.tasks.runner.design_digest` of a problem file (None: not shared).

    Parameters
    ----------
    path : pathlib.Path
        The problem file.
    method, solver : str
        The batch's design method and solver.
    """
    from ..problem import read_toml
    from ..solve import check_solver
    from ..tasks import get_task
    from ..tasks.runner import design_digest

    try:
        raw = read_toml(path)
        return design_digest(get_task(raw["task"]), raw, method=method,
                             solver=check_solver(solver))
    except Exception:  # any bad input is reported by the item itself
        return None


def cached(path: Path, out: Path, method: str, solver: str, evaluate: bool) -> dict | None:
    """The stored result if it matches the current problem file, method, solver and version.

    A stored result made without evaluation does not satisfy a request for one (one whose
    problem asks for nothing to evaluate does: ``evaluated``).

    Parameters
    ----------
    path : Path
        The problem file.
    out : Path
        The batch's output directory (holding ``<stem>.json``).
    method, solver : str
        The design method and solver asked for.
    evaluate : bool
        Whether an evaluation is asked for.

    Returns
    -------
    dict or None
        The stored design, or None when it must be (re)designed.
    """
    from .. import __version__
    from ..problem import load_problem

    target = out / f"{path.stem}.json"
    if not target.exists():
        return None
    try:
        stored = json.loads(target.read_text())
        digest = load_problem(path).digest   # covers the content of its data files
    except (OSError, json.JSONDecodeError, ProblemError):
        return None
    if (stored.get("synth_version") == __version__
            and stored.get("problem", {}).get("digest") == digest
            and stored.get("method") == method
            and (stored.get("solver") or solver) == solver
            and (stored.get("evaluated", bool(stored.get("evaluation"))) or not evaluate)):
        return stored
    return None
