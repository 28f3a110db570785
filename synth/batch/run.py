"""Run a batch from Python: :func:`run_batch`, the function behind ``synth batch``.

The batch skips the problem files whose stored result matches (:func:`~.item.cached`),
designs once per design digest (the first file of a digest leads, the others follow with
its design: :func:`~.item.design_key`), runs the items on an executor (:mod:`.executors`)
and writes each item's files atomically in this process as the item completes.
"""

from __future__ import annotations

import contextlib
import os
import signal
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

from .executors import Dask, Inline, Pool
from .files import TMP_TAG_ENV, find_problem_files, remove_stale_temporaries, store_files
from .item import ItemKind, ItemOutput, cached, design_key
from .report import BatchInterrupted, BatchReport, ItemResult, Progress
from .table import summary_row

__all__ = ["run_batch"]


class _Silent:
    """The progress of a batch nobody watches."""

    def start(self, total: int) -> None:
        pass

    def advance(self, item: ItemResult, report: BatchReport) -> None:
        pass

    def message(self, text: str) -> None:
        pass


@dataclass
class _Plan:
    """What to run: the items not cached; per design digest its leader and followers."""

    todo: list[Path] = field(default_factory=list)
    cached: list[ItemResult] = field(default_factory=list)
    first: list[tuple[Path, str | None]] = field(default_factory=list)
    leader: dict[str, Path] = field(default_factory=dict)
    followers: dict[str, list[Path]] = field(default_factory=dict)

    @classmethod
    def make(cls, files, out: Path, method: str, solver: str, evaluate: bool,
             force: bool) -> _Plan:
        plan = cls()
        for f in files:
            stored = None if force else cached(f, out, method, solver, evaluate)
            if stored is not None:
                plan.cached.append(ItemResult(f, ItemKind.CACHED,
                                              summary_row(f.stem, stored, 0.0, note="cached")))
            else:
                plan.todo.append(f)
        for f in plan.todo:  # design once per design digest: the first file of each leads
            key = design_key(f, method, solver)
            if key is not None and key in plan.leader:
                plan.followers[key].append(f)
            else:
                if key is not None:
                    plan.leader[key], plan.followers[key] = f, []
                plan.first.append((f, key))
        return plan


class _Run:
    """The items of a plan on an executor; each item's files written as it completes."""

    def __init__(self, plan: _Plan, out: Path, args: tuple, progress, report: BatchReport):
        self.plan, self.out, self.args = plan, out, args
        self.progress, self.report = progress, report
        self.pending: dict = {}

    def execute(self, executor) -> None:
        with executor as ex:
            try:
                for f, key in self.plan.first:
                    self._submit(ex, f, key)
                while self.pending:
                    for fut in ex.done(self.pending):
                        self._complete(ex, fut)
            except KeyboardInterrupt:
                ex.terminate()  # stop the workers now (a running design would finish first)
                raise

    def _submit(self, ex, f: Path, key: str | None, shared: dict | None = None) -> None:
        lead = key is not None and self.plan.leader[key] == f and bool(self.plan.followers[key])
        fut = ex.submit(ex.prepare(f), *self.args, shared=shared, lead=lead)
        self.pending[fut] = (f, key)

    def _complete(self, ex, fut) -> None:
        f, key = self.pending.pop(fut)
        try:
            output = fut.result()
        except Exception:  # a bug in a task: report it, keep going
            output = ItemOutput.failure(f.stem, traceback.format_exc())
        written = store_files(self.out, output.files)  # here, as each item completes
        item = ItemResult(f, output.kind, output.row, output.error, written,
                          output.shared_with)
        self.report.items.append(item)
        self.progress.advance(item, self.report)
        if key is None or self.plan.leader.get(key) != f or not self.plan.followers[key]:
            return
        shared = None if output.designed is None else {  # one copy for all its followers
            "with": f.stem, "digest": key, "designed": ex.share(output.designed)}
        for g in self.plan.followers[key]:
            self._submit(ex, g, key, shared)


@contextlib.contextmanager
def _batch_tag(out: Path):
    """The batch's tag on its temporary files (:data:`~.files.TMP_TAG_ENV`); on exit, the
    temporaries of a worker stopped mid-write are removed."""
    tag = f"b{os.getpid()}"
    if out.is_dir():
        remove_stale_temporaries(out)      # of a batch killed mid-write (SIGKILL)
    saved = os.environ.get(TMP_TAG_ENV)
    os.environ[TMP_TAG_ENV] = tag          # the client's temporary files carry it
    try:
        yield
    finally:
        if saved is None:
            os.environ.pop(TMP_TAG_ENV, None)
        else:
            os.environ[TMP_TAG_ENV] = saved
        for tmp in out.glob(f".*.{tag}.*"):    # a worker stopped mid-write
            tmp.unlink(missing_ok=True)


def _stop(signum, frame):
    raise KeyboardInterrupt


@contextlib.contextmanager
def _sigterm_stops(install: bool):
    """SIGTERM raising KeyboardInterrupt (the same clean stop as Ctrl-C) while inside."""
    if not install:
        yield
        return
    saved = signal.signal(signal.SIGTERM, _stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, saved)


def run_batch(paths, out, *, method: str = "cvxpy", solver: str = "CLARABEL",
              workers: int = 1, blas_threads: int = 1, scheduler: str | None = None,
              scheduler_timeout: float = 30.0, threads_per_worker: int = 1,
              plots: bool = False, evaluate: bool = True, force: bool = False,
              progress: Progress | None = None, sigterm: bool = False) -> BatchReport:
    """Design every problem file found in ``paths``; store one ``<stem>.json`` each in ``out``.

    What ``synth batch`` runs.  A problem whose stored result matches (content digest,
    method, solver, version, evaluation) is skipped; files that differ only in what the
    task's evaluation reads are designed and certified once (the others' JSON say
    ``"shared_design": {"with": <stem>, "digest": ...}``).  Each item's files are written
    atomically (:func:`~synth.batch.write_atomic`) in this process as the item completes.

    Parameters
    ----------
    paths : iterable of str or Path
        Problem files and directories (every ``*.toml`` under them).
    out : str or Path
        The output directory (created if missing).
    method, solver : str
        The design method and the cvxpy solver.
    workers, threads_per_worker : int
        Worker processes: a pool of spawned processes when > 1 (and more than one item to
        run), or those of ``scheduler="local"``, each of ``threads_per_worker`` threads.
    blas_threads : int
        BLAS / OpenMP threads of each worker process; 0 leaves the environment's setting.
    scheduler : str or None
        Run the items on the Dask cluster of this scheduler (``tcp://host:8786``) or on a
        ``LocalCluster`` (``"local"``); needs ``synth[dask]``.
    scheduler_timeout : float
        Seconds to wait for the scheduler to answer.
    plots : bool
        Also write ``<stem>.png`` beside each JSON.
    evaluate : bool
        Run each task's evaluation (simulation).
    force : bool
        Redesign even when a stored result matches.
    progress : Progress or None
        Told the number of items to run, each item as it finishes, and the scheduler's line.
    sigterm : bool
        Stop on SIGTERM as on Ctrl-C (a handler installed for the run: main thread only).

    Returns
    -------
    BatchReport
        One :class:`~synth.batch.ItemResult` per problem file, in the order found; its
        ``exit_code`` is that of ``synth batch``.

    Raises
    ------
    FileNotFoundError
        A path that is neither a file nor a directory.
    SchedulerError
        Dask missing, a scheduler unreachable, or threads_per_worker > 1 with a cluster's address.
    BatchInterrupted
        Ctrl-C (or SIGTERM with ``sigterm``): the workers stopped, the temporary files
        removed; its ``report`` holds the items finished.

    Examples
    --------
    >>> import tempfile, synth
    >>> problem = Path(synth.__file__).parents[1] / "problems" / "mrc_lowpass.toml"
    >>> out = Path(tempfile.mkdtemp())
    >>> report = run_batch([problem], out, evaluate=False)
    >>> [(i.stem, i.kind.value, i.row["status"], i.ok) for i in report.items]
    [('mrc_lowpass', 'done', 'optimal', True)]
    >>> [p.name for p in report.items[0].files], report.exit_code
    (['mrc_lowpass.json'], 0)
    >>> run_batch([problem], out, evaluate=False).items[0].kind.value   # stored: reused
    'cached'
    """
    t_start = time.perf_counter()
    files, out, plan = _plan_batch(paths, out, method, solver, evaluate, force)
    report = BatchReport(files=files, items=list(plan.cached))
    progress = _started(progress, len(plan.todo))
    executor = _executor(plan.todo, scheduler, workers, blas_threads, scheduler_timeout, progress,
                         threads_per_worker)
    run = _Run(plan, out, (method, solver, plots, evaluate), progress, report)
    _execute_stoppable(run, executor, sigterm)
    return _finished(report, files, t_start)


def _plan_batch(paths, out, method: str, solver: str, evaluate: bool,
                force: bool) -> tuple[list[Path], Path, _Plan]:
    """The problem files found, the output directory (created) and the plan of what to run."""
    files = find_problem_files(paths)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return files, out, _Plan.make(files, out, method, solver, evaluate, force)


def _started(progress: Progress | None, total: int):
    """The progress to tell (a silent one for ``None``), told the number of items to run."""
    progress = _Silent() if progress is None else progress
    progress.start(total)
    return progress


def _executor(todo: list[Path], scheduler: str | None, workers: int, blas_threads: int,
              scheduler_timeout: float, progress, threads_per_worker: int = 1):
    """The executor of the items to run: Dask with a scheduler, else inline or a pool."""
    if scheduler is not None and todo:
        return Dask(scheduler, workers, blas_threads, scheduler_timeout, progress.message,
                    threads_per_worker=threads_per_worker)
    if workers == 1 or len(todo) <= 1:
        return Inline()
    return Pool(workers, blas_threads)


def _execute_stoppable(run: _Run, executor, sigterm: bool) -> None:
    """Execute the run; a Ctrl-C (or SIGTERM with ``sigterm``) marks its report interrupted."""
    try:
        with _batch_tag(run.out), _sigterm_stops(sigterm):
            run.execute(executor)
    except KeyboardInterrupt:
        run.report.interrupted = True


def _finished(report: BatchReport, files: list[Path], t_start: float) -> BatchReport:
    """The report in the order the files were found, timed; raised if the run was stopped."""
    order = {f.stem: i for i, f in enumerate(files)}
    report.items.sort(key=lambda i: order.get(i.stem, 0))
    report.seconds = time.perf_counter() - t_start
    if report.interrupted:
        raise BatchInterrupted(report)
    return report
