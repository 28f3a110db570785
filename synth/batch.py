"""Running many problem files: the one item function, its executors, atomic writes.

``synth batch`` (:mod:`synth.cli`) runs every item through :func:`_design_one`, in this
process (:class:`_Inline`), a pool of spawned processes with their BLAS threads pinned
(:class:`_Pool`, :func:`blas_environment`) or a Dask cluster (:class:`_Dask`, the optional
``dask`` extra); the command's own process writes each item's files with
:func:`write_atomic` as the item completes.  Items whose stored result matches are skipped
(:func:`_cached`), and items that differ only in what the task's evaluation reads share one
design (:func:`_design_key`, :func:`synth.tasks.contract.design_digest`).
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import pickle
import signal
import tempfile
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path

import click

from .errors import ProblemError, SynthesisError

__all__ = ["SchedulerError", "blas_environment", "find_problem_files", "format_table",
           "remove_stale_temporaries", "write_atomic"]

#: Tag in the temporary file names of one batch (set by ``batch`` for its workers), so an
#: interrupted batch removes its own temporary files and never another batch's.
TMP_TAG_ENV = "SYNTH_BATCH_TMP_TAG"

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


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _tmp_prefix(name: str) -> str:
    """``.<name>.<batch tag>.``: a unique temporary name (mkstemp adds random characters)."""
    return f".{name}.{os.environ.get(TMP_TAG_ENV) or f'p{os.getpid()}'}."


def write_atomic(path: Path, text: str | bytes) -> None:
    """Write ``text`` (or bytes) to ``path`` via a temporary file and a rename.

    Never a truncated file: a reader sees the old content or the new, whole.  The temporary
    file has a unique name in the same directory (:func:`tempfile.mkstemp`, tagged with the
    batch, :data:`TMP_TAG_ENV`), and :func:`os.replace` is atomic: two processes writing the
    same ``path`` at once leave one complete file, never a mix.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=_tmp_prefix(path.name), suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # what open() gives, not mkstemp's 0600
        with os.fdopen(fd, "wb" if isinstance(text, bytes) else "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:   # another user's process
        return True
    return True


def remove_stale_temporaries(directory: Path) -> list[Path]:
    """Remove the temporary files of writers that died mid-write; return what was removed.

    :func:`write_atomic` names its temporary file ``.<name>.<tag>.<random>.tmp``, the tag
    ``b<pid>`` of the ``synth batch`` that wrote it (``p<pid>`` outside a batch).  A batch
    cleans its own on exit, but a killed one (SIGKILL, a lost machine) cannot: the next
    batch into ``directory`` removes every such file whose writer's process no longer
    exists on this host.  A living writer's file (a concurrent batch) is left alone.

    Examples
    --------
    >>> import tempfile, subprocess, sys
    >>> d = Path(tempfile.mkdtemp())
    >>> dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
    ...                       capture_output=True, text=True).stdout.strip()
    >>> _ = (d / f".a.json.b{dead}.x1.tmp").write_text("{")
    >>> _ = (d / f".b.json.b{os.getpid()}.x2.tmp").write_text("{")
    >>> [p.name.split(".")[1] for p in remove_stale_temporaries(d)]
    ['a']
    >>> sorted(p.name.split(".")[1] for p in d.iterdir())
    ['b']
    """
    removed = []
    for tmp in sorted(Path(directory).glob(".*.tmp")):
        parts = tmp.name.split(".")   # '', name (may hold dots), tag, random, 'tmp'
        tag = parts[-3] if len(parts) >= 5 else ""
        if not (len(tag) > 1 and tag[0] in "bp" and tag[1:].isdigit()) or _pid_alive(
                int(tag[1:])):
            continue
        tmp.unlink(missing_ok=True)
        removed.append(tmp)
    return removed


def find_problem_files(paths) -> list[Path]:
    """Every ``*.toml`` under the given files and directories, sorted, without duplicates."""
    found: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            found.extend(sorted(p.rglob("*.toml")))
        elif p.is_file():
            found.append(p)
        else:
            raise click.BadParameter(f"no such file or directory: {p}", param_hint="PATHS")
    seen, out = set(), []
    for f in found:
        key = f.resolve()
        if key not in seen:
            seen.add(key)
            out.append(f)
    return out


def _is_ok(d: dict) -> bool:
    return d.get("status") == "optimal" and bool(d.get("certificate", {}).get("passed"))


def _row(stem: str, d: dict, seconds: float, note: str = "") -> dict:
    cert = d.get("certificate", {})
    return {"problem": stem, "task": d.get("task", "?"), "status": d.get("status", "?"),
            "objective": d.get("objective"),
            "certificate": ("passed" if cert.get("passed") else "FAILED") if cert else "-",
            "worst_margin": cert.get("worst_margin"), "seconds": seconds, "note": note,
            "ok": _is_ok(d)}


def _fmt(x, spec: str) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return format(x, spec)
    return str(x)


def format_table(rows: list[dict]) -> str:
    """The batch summary table."""
    head = ("problem", "task", "status", "objective", "certificate", "worst margin", "seconds")
    body = [(r["problem"] + (f" ({r['note']})" if r["note"] else ""), r["task"], r["status"],
             _fmt(r["objective"], ".6g"), r["certificate"], _fmt(r["worst_margin"], ".4g"),
             _fmt(r["seconds"], ".2f")) for r in rows]
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h)
              for i, h in enumerate(head)]
    line = "  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True))
    sep = "  ".join("-" * w for w in widths)
    out = [line, sep] + ["  ".join(c.ljust(w) for c, w in zip(b, widths, strict=True))
                         for b in body]
    return "\n".join(x.rstrip() for x in out)


def _design_one(path, method: str, solver: str, plots: bool, evaluate: bool = True,
                shared: dict | None = None, lead: bool = False) -> tuple:
    """One batch item: design one problem file; the files to store, not yet written.

    The one function every executor of ``synth batch`` runs (in-process, the process pool,
    a Dask worker): ``path`` is a problem file or an already loaded
    :class:`~synth.problem.Problem` (the Dask path loads it in the client, so the workers
    need not see the client's files).  Returns ``(kind, payload, designed, files)``:
    ``files`` is ``{name: text or bytes}`` for the caller to write (:func:`_store`);
    ``designed`` is the :class:`~synth.tasks.contract.Designed` of this item when ``lead``
    (others of the same design digest will share it; ``None`` when it cannot be passed on),
    else ``None``.  ``shared`` (``{"with": stem, "digest": ..., "designed": Designed}``)
    skips the design and the certificate: those of the item ``with``.  A solver that stops
    without an answer (:class:`~synth.errors.SynthesisError`) still gives the item's JSON:
    :func:`~synth.tasks.contract.failed_design`, status ``solver_error``, the message naming
    the solve (``kind`` ``"done"``: not certified, exit 1).
    """
    import matplotlib

    matplotlib.use("Agg")
    from .problem import Problem, load_problem
    from .solve import check_solver
    from .tasks import get_task
    from .tasks.contract import failed_design, run

    stem = path.stem if isinstance(path, Problem) else Path(path).stem
    t0 = time.perf_counter()
    try:
        problem = load_problem(path)
    except ProblemError as exc:
        return "bad_input", {"problem": stem, "error": str(exc)}, None, {}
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
        return "error", {"problem": stem, "task": problem.task, "error": str(exc)}, None, {}
    d = design.to_dict()
    if shared is not None:
        d["shared_design"] = {"with": shared["with"], "digest": shared["digest"]}
    files: dict = {}
    if plots and design.values:  # before the JSON: a stored JSON means its figure is stored
        # too (a failed solve, with nothing designed, has none)
        import io

        import matplotlib.pyplot as plt

        fig = design.plot()
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110)
        plt.close(fig)
        files[f"{stem}.png"] = buf.getvalue()
    files[f"{stem}.json"] = json.dumps(d, indent=2)
    passed = None
    if lead and designed is not None:
        try:  # the followers get it through a pipe (or, in-process, as is)
            pickle.dumps(designed)
            passed = designed
        except Exception:  # artifacts that do not pickle: the followers design afresh
            passed = None
    note = f"design of {shared['with']}" if shared is not None else ""
    return "done", _row(stem, d, time.perf_counter() - t0, note=note), passed, files


def _store(out: Path, files: dict) -> None:
    """Write an item's files into ``out``, each atomically, in order (the JSON last)."""
    for name, body in files.items():
        write_atomic(out / name, body)


def _design_key(path: Path, method: str, solver: str) -> str | None:
    """:func:`~synth.tasks.contract.design_digest` of a problem file (None: not shared)."""
    from .problem import read_toml
    from .solve import check_solver
    from .tasks import get_task
    from .tasks.contract import design_digest

    try:
        raw = read_toml(path)
        return design_digest(get_task(raw["task"]), raw, method=method,
                             solver=check_solver(solver))
    except Exception:  # any bad input is reported by the item itself
        return None


def _cached(path: Path, out: Path, method: str, solver: str, evaluate: bool) -> dict | None:
    """The stored result if it matches the current problem file, method, solver and version.

    A stored result made without evaluation does not satisfy a request for one (one whose
    problem asks for nothing to evaluate does: ``evaluated``).
    """
    from . import __version__
    from .problem import load_problem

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


class SchedulerError(Exception):
    """A Dask scheduler that cannot be used (dask missing, address unreachable)."""


class _Inline:
    """Runs each item in this process, at submission (``--workers 1``)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def prepare(self, path: Path):
        return str(path)

    def share(self, designed):
        return designed

    def submit(self, *args, **kwargs) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(_design_one(*args, **kwargs))
        except Exception as exc:  # noqa: BLE001 -- reported like a worker's failure
            fut.set_exception(exc)
        return fut

    def done(self, pending) -> list:
        return list(pending)

    def terminate(self) -> None:
        """Stop what runs now (Ctrl-C, SIGTERM): nothing runs in the background here."""


class _Pool(_Inline):
    """A pool of spawned processes, each with ``blas_threads`` BLAS threads."""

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
        return self.pool.submit(_design_one, *args, **kwargs)

    def terminate(self) -> None:
        for proc in list(getattr(self.pool, "_processes", {}).values()):
            proc.terminate()
        self.pool.shutdown(wait=False, cancel_futures=True)

    def done(self, pending) -> list:
        return list(wait(pending, return_when=FIRST_COMPLETED).done)


def _dask_item(blas_threads: int, *args, **kwargs) -> tuple:
    """:func:`_design_one` on a Dask worker, with at most ``blas_threads`` BLAS threads.

    A worker's BLAS has loaded before the item arrives, so its thread count is limited at
    run time (threadpoolctl, in the ``dask`` extra); 0, or no threadpoolctl: as it is.
    """
    if blas_threads:
        try:
            from threadpoolctl import threadpool_limits
        except ImportError:
            return _design_one(*args, **kwargs)
        import numpy  # noqa: F401 -- load the BLAS / OpenMP libraries before limiting them
        import scipy.linalg  # noqa: F401

        with threadpool_limits(limits=blas_threads):
            return _design_one(*args, **kwargs)
    return _design_one(*args, **kwargs)


class _Dask(_Inline):
    """The items as tasks on a Dask cluster (``--scheduler ADDRESS``, or ``local``).

    The client loads each problem (so workers need synth, not the client's files), submits
    :func:`_dask_item`, and writes the results as they complete.  ``local`` starts a
    ``LocalCluster`` of ``workers`` single-threaded worker processes whose BLAS variables
    are set before they start (``distributed.nanny.pre-spawn-environ``).
    """

    def __init__(self, scheduler: str, workers: int, blas_threads: int, timeout: float):
        self.scheduler, self.workers = scheduler, workers
        self.blas_threads, self.timeout = blas_threads, timeout
        self._stack = contextlib.ExitStack()

    def __enter__(self):
        try:
            import dask
            from distributed import Client, LocalCluster, as_completed
        except ImportError as exc:
            raise SchedulerError(f"--scheduler needs dask.distributed ({exc}): "
                                 "pip install 'synth[dask]'") from None
        try:
            if self.scheduler == "local":
                # dask's own default pins OMP/MKL/OPENBLAS to 1: --blas-threads N sets all of
                # BLAS_VARS to N, 0 drops them (the workers inherit this process's setting)
                env = {k: v for k, v in
                       dask.config.get("distributed.nanny.pre-spawn-environ", {}).items()
                       if k not in BLAS_VARS}
                env.update({v: str(self.blas_threads) for v in BLAS_VARS if self.blas_threads})
                self._stack.enter_context(
                    dask.config.set({"distributed.nanny.pre-spawn-environ": env}))
                self._stack.enter_context(blas_environment(self.blas_threads))
                cluster = self._stack.enter_context(LocalCluster(
                    n_workers=self.workers, threads_per_worker=1, processes=True,
                    dashboard_address=None))
                self.client = self._stack.enter_context(Client(cluster))
            else:
                self.client = self._stack.enter_context(
                    Client(self.scheduler, timeout=self.timeout))
        except Exception as exc:
            self._stack.close()
            where = "start a LocalCluster" if self.scheduler == "local" else \
                f"reach the Dask scheduler at {self.scheduler}"
            raise SchedulerError(f"cannot {where}: {type(exc).__name__}: {exc}") from None
        self.completed = as_completed()
        workers = self.client.nthreads()  # {worker address: threads}
        click.echo(f"synth batch: Dask scheduler {self.client.scheduler.address}, "
                   f"{len(workers)} workers, {sum(workers.values())} threads"
                   + ("" if workers else ": the items wait for a worker to join"), err=True)
        return self

    def __exit__(self, *exc):
        return self._stack.__exit__(*exc)

    def prepare(self, path: Path):
        from .problem import load_problem

        try:
            return load_problem(path)
        except ProblemError:
            return str(path)  # the item reports it, as in the other executors

    def share(self, designed):
        return self.client.scatter(designed)  # sent once, whatever the number of followers

    def submit(self, *args, **kwargs):
        fut = self.client.submit(_dask_item, self.blas_threads, *args, pure=False, **kwargs)
        self.completed.add(fut)
        return fut

    def done(self, pending) -> list:
        return [next(self.completed)]
