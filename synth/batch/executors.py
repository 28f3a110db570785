"""Where a batch's items run: this process, a pool of spawned processes, a Dask cluster.

Each executor runs :func:`~synth.batch.item.design_one` on the items submitted to it and
hands back the completed futures; the batch's own process writes their files.  The pool's
processes are spawned with their BLAS threads pinned (:func:`blas_environment`), so workers
do not oversubscribe the cores; Dask (the optional ``dask`` extra) runs them on a cluster.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path

from ..errors import ProblemError
from .item import ItemKind, ItemOutput, design_one

__all__ = ["BLAS_THREADS_ENV", "BLAS_VARS", "Dask", "Inline", "Pool", "SchedulerError",
           "blas_environment"]

#: Environment variable of the default ``synth batch --blas-threads``.
BLAS_THREADS_ENV = "SYNTH_BLAS_THREADS"
#: The thread-count variables the BLAS / OpenMP runtimes read when they load.
BLAS_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
             "BLIS_NUM_THREADS", "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")


@contextlib.contextmanager
def blas_environment(threads: int):
    """``os.environ`` with every :data:`BLAS_VARS` set to ``threads`` (0: left as it is).

    A runtime reads its variable once, when it loads: this process's numpy has loaded
    already, so the setting reaches only processes started inside the block (the batch's
    spawned workers, which import numpy afresh).  Restored on exit.

    Parameters
    ----------
    threads : int
        The thread count; 0 leaves the environment as it is.

    Examples
    --------
    >>> with blas_environment(3):
    ...     os.environ["OMP_NUM_THREADS"]
    '3'
    """
    saved = {v: os.environ.get(v) for v in BLAS_VARS}
    try:
        if threads:
            for v in BLAS_VARS:
                os.environ[v] = str(threads)
        yield
    finally:
        for v, old in saved.items():
            if old is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = old


def _init_worker() -> None:
    """Process-pool initializer: a headless matplotlib before any task imports it; Ctrl-C
    ignored (the parent stops the workers and removes their temporary files)."""
    import matplotlib

    signal.signal(signal.SIGINT, signal.SIG_IGN)

    matplotlib.use("Agg")


class SchedulerError(Exception):
    """A Dask scheduler that cannot be used (dask missing, address unreachable)."""


class Inline:
    """Runs each item in this process, at submission (one worker)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def prepare(self, path: Path):
        """What to send for the problem file ``path`` (here its name).

        Parameters
        ----------
        path : pathlib.Path
            The problem file.
        """
        return str(path)

    def share(self, designed):
        """What to send of a design shared by several items (here the object itself).

        Parameters
        ----------
        designed : synth.tasks.contract.Designed
            The design and certificate of the item that designed for the others.
        """
        return designed

    def submit(self, *args, **kwargs) -> Future:
        """:func:`~synth.batch.item.design_one` of the item: a future of its output.

        Parameters
        ----------
        *args, **kwargs
            The arguments of :func:`~synth.batch.item.design_one`.
        """
        fut: Future = Future()
        try:
            fut.set_result(design_one(*args, **kwargs))
        except Exception as exc:  # noqa: BLE001 -- reported like a worker's failure
            fut.set_exception(exc)
        return fut

    def done(self, pending) -> list:
        """The futures among ``pending`` that have completed (at least one).

        Parameters
        ----------
        pending : collection of Future
            The futures submitted and not yet handed back.
        """
        return list(pending)

    def terminate(self) -> None:
        """Stop what runs now (Ctrl-C, SIGTERM): nothing runs in the background here."""


class Pool(Inline):
    """A pool of ``workers`` spawned processes, each with ``blas_threads`` BLAS threads."""

    def __init__(self, workers: int, blas_threads: int):
        self.workers, self.blas_threads = workers, blas_threads
        self._stack = contextlib.ExitStack()

    def __enter__(self):
        ctx = multiprocessing.get_context("spawn")  # fresh numpy: reads BLAS_VARS
        self._stack.enter_context(blas_environment(self.blas_threads))
        self.pool = self._stack.enter_context(ProcessPoolExecutor(
            max_workers=self.workers, mp_context=ctx, initializer=_init_worker))
        return self

    def __exit__(self, *exc):
        return self._stack.__exit__(*exc)

    def submit(self, *args, **kwargs):
        """:func:`~synth.batch.item.design_one` of the item in a worker process.

        Parameters
        ----------
        *args, **kwargs
            The arguments of :func:`~synth.batch.item.design_one`.
        """
        return self.pool.submit(design_one, *args, **kwargs)

    def terminate(self) -> None:
        for proc in list(getattr(self.pool, "_processes", {}).values()):
            proc.terminate()
        self.pool.shutdown(wait=False, cancel_futures=True)

    def done(self, pending) -> list:
        """The futures among ``pending`` that have completed (waits for the first).

        Parameters
        ----------
        pending : collection of Future
            The futures submitted and not yet handed back.
        """
        return list(wait(pending, return_when=FIRST_COMPLETED).done)


def _dask_item(blas_threads: int, *args, **kwargs) -> ItemOutput:
    """:func:`~synth.batch.item.design_one` on a Dask worker, with at most ``blas_threads``
    BLAS threads.

    A worker's BLAS has loaded before the item arrives, so its thread count is limited at
    run time (threadpoolctl, in the ``dask`` extra); 0, or no threadpoolctl: as it is.  A
    problem the client could not load arrives as its outcome (:meth:`Dask.prepare`).
    """
    if isinstance(args[0], ItemOutput):
        return args[0]
    if blas_threads:
        try:
            from threadpoolctl import threadpool_limits
        except ImportError:
            return design_one(*args, **kwargs)
        import numpy  # noqa: F401 -- load the BLAS / OpenMP libraries before limiting them
        import scipy.linalg  # noqa: F401

        with threadpool_limits(limits=blas_threads):
            return design_one(*args, **kwargs)
    return design_one(*args, **kwargs)


class Dask(Inline):
    """The items as tasks on a Dask cluster (a scheduler's address, or ``local``).

    The client loads each problem (so workers need synth, not the client's files), submits
    :func:`_dask_item`, and hands back the results as they complete.  ``local`` starts a
    ``LocalCluster`` of ``workers`` worker processes of ``threads_per_worker`` threads whose
    BLAS variables are set before they start (``distributed.nanny.pre-spawn-environ``).  Every
    worker, of either, runs :func:`~synth.batch.warm.prepare_worker` before its first item
    (the plugin :class:`~synth.batch.warm.WarmWorker`): the imports an item would do on first
    use, done once, so no two threads of a worker race an import.  ``log`` receives the line
    naming the scheduler and its workers once connected.
    """

    def __init__(self, scheduler: str, workers: int, blas_threads: int, timeout: float,
                 log: Callable[[str], None] | None = None, threads_per_worker: int = 1):
        if threads_per_worker != 1 and scheduler != "local":
            raise SchedulerError(f"--threads-per-worker {threads_per_worker} applies to "
                                 "--scheduler local only: the workers of a cluster have their "
                                 "own (dask worker --nthreads N)")
        self.scheduler, self.workers = scheduler, workers
        self.blas_threads, self.timeout, self.log = blas_threads, timeout, log
        self.threads_per_worker = threads_per_worker
        self._stack = contextlib.ExitStack()

    def _local_client(self, dask, Client, LocalCluster):
        # dask's own default pins OMP/MKL/OPENBLAS to 1: --blas-threads N sets all of
        # BLAS_VARS to N, 0 drops them (the workers inherit this process's setting)
        env = {k: v for k, v in
               dask.config.get("distributed.nanny.pre-spawn-environ", {}).items()
               if k not in BLAS_VARS}
        env.update({v: str(self.blas_threads) for v in BLAS_VARS if self.blas_threads})
        self._stack.enter_context(dask.config.set({"distributed.nanny.pre-spawn-environ": env}))
        self._stack.enter_context(blas_environment(self.blas_threads))
        cluster = self._stack.enter_context(LocalCluster(
            n_workers=self.workers, threads_per_worker=self.threads_per_worker, processes=True,
            dashboard_address=None))
        return self._stack.enter_context(Client(cluster))

    def __enter__(self):
        try:
            import dask
            from distributed import Client, LocalCluster, as_completed
        except ImportError as exc:
            raise SchedulerError(f"--scheduler needs dask.distributed ({exc}): "
                                 "pip install 'synth[dask]'") from None
        try:
            if self.scheduler == "local":
                self.client = self._local_client(dask, Client, LocalCluster)
            else:
                self.client = self._stack.enter_context(
                    Client(self.scheduler, timeout=self.timeout))
        except Exception as exc:
            self._stack.close()
            where = "start a LocalCluster" if self.scheduler == "local" else \
                f"reach the Dask scheduler at {self.scheduler}"
            hint = "" if self.scheduler == "local" or "://" in self.scheduler else \
                " (expected 'local' or an address such as tcp://host:8786)"
            raise SchedulerError(f"cannot {where}: {type(exc).__name__}: {exc}{hint}") from None
        self._warm_workers()
        self.completed = as_completed()
        workers = self.client.nthreads()  # {worker address: threads}
        if self.log is not None:
            self.log(f"synth batch: Dask scheduler {self.client.scheduler.address}, "
                     f"{len(workers)} workers, {sum(workers.values())} threads"
                     + ("" if workers else ": the items wait for a worker to join"))
        return self

    def _warm_workers(self) -> None:
        """Register :class:`~synth.batch.warm.WarmWorker`: it runs on every worker now (this
        call waits for them) and on each that joins later, before the worker's first task."""
        from .warm import WarmWorker

        try:
            self.client.register_plugin(WarmWorker(self.blas_threads))
        except Exception as exc:
            self._stack.close()
            raise SchedulerError(
                f"the Dask workers of {self.client.scheduler.address} could not prepare for "
                f"synth: {type(exc).__name__}: {exc} (each worker needs this synth version "
                "and its dependencies: pip install 'synth[dask]')") from None

    def __exit__(self, *exc):
        return self._stack.__exit__(*exc)

    def prepare(self, path: Path):
        """The loaded problem of ``path`` (the file and its data are read here, not on the
        cluster), or, when it does not load, the item's outcome: bad input, with the message
        of the other executors (the worker sends it back without reading anything).

        Parameters
        ----------
        path : pathlib.Path
            The problem file.
        """
        from ..problem import load_problem

        try:
            return load_problem(path)
        except ProblemError as exc:
            return ItemOutput(ItemKind.BAD_INPUT, error=str(exc))

    def share(self, designed):
        """The design scattered to the cluster once, whatever the number of followers.

        Parameters
        ----------
        designed : synth.tasks.contract.Designed
            The design and certificate of the item that designed for the others.
        """
        return self.client.scatter(designed)  # sent once, whatever the number of followers

    def submit(self, *args, **kwargs):
        """:func:`~synth.batch.item.design_one` of the item on the cluster.

        Parameters
        ----------
        *args, **kwargs
            The arguments of :func:`~synth.batch.item.design_one`.
        """
        fut = self.client.submit(_dask_item, self.blas_threads, *args, pure=False, **kwargs)
        self.completed.add(fut)
        return fut

    def done(self, pending) -> list:
        """The next future to complete, in completion order.

        Parameters
        ----------
        pending : collection of Future
            The futures submitted and not yet handed back.
        """
        return [next(self.completed)]
