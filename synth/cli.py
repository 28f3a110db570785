"""The ``synth`` command line: ``design``, ``batch``, ``check``, ``export``.

Exit codes: 0 when every design is ``optimal`` and certified, 1 when any is
not, 2 for bad input (a bad problem file, an unreadable design file), 130 for a batch
stopped by Ctrl-C or SIGTERM (its workers stopped, its temporary files removed, a partial
summary printed).

``batch`` runs its items in a process pool (``--workers``; spawned processes, each with
``--blas-threads`` BLAS threads, default 1, so workers do not fight over the cores) or on a
Dask cluster (``--scheduler ADDRESS`` or ``local``; the optional ``dask`` extra), skips
problems whose stored result matches (content digest, method, solver, version), and
designs once for problem files that differ only in what the task's evaluation reads
(:func:`synth.tasks.contract.design_digest`): the others say
``"shared_design": {"with": <stem>, "digest": ...}`` and are otherwise complete.  Every
executor runs the one item function :func:`_design_one`; the command's own process writes
each item's files atomically (:func:`write_atomic`) as the item completes.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import pickle
import signal
import sys
import tempfile
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path

import click

from .errors import ProblemError, SynthesisError

__all__ = ["main", "write_atomic", "find_problem_files"]

EXIT_OK, EXIT_NOT_CERTIFIED, EXIT_BAD_INPUT = 0, 1, 2
#: Exit status of a batch stopped by Ctrl-C or SIGTERM (128 + SIGINT, the shell's convention).
EXIT_INTERRUPTED = 130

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
    skips the design and the certificate: those of the item ``with``.
    """
    import matplotlib

    matplotlib.use("Agg")
    from .problem import Problem, load_problem
    from .solve import check_solver
    from .tasks import get_task
    from .tasks.contract import check_method, check_options, design_step, finish_step

    stem = path.stem if isinstance(path, Problem) else Path(path).stem
    t0 = time.perf_counter()
    try:
        problem = load_problem(path)
    except ProblemError as exc:
        return "bad_input", {"problem": stem, "error": str(exc)}, None, {}
    task = get_task(problem.task)
    try:
        solver = check_solver(solver)
        check_method(task, method)
        st = task.setup(problem.spec, **check_options(task, {}))
        designed = (design_step(task, st, method=method, solver=solver, solver_options=None)
                    if shared is None else shared["designed"])
        design = finish_step(task, problem, st, designed, method=method, solver=solver,
                             evaluate=evaluate)
    except (SynthesisError, ProblemError, ValueError, TypeError) as exc:
        return "error", {"problem": stem, "task": problem.task, "error": str(exc)}, None, {}
    d = design.to_dict()
    if shared is not None:
        d["shared_design"] = {"with": shared["with"], "digest": shared["digest"]}
    files: dict = {}
    if plots:  # before the JSON: a stored JSON means its figure is stored too
        import io

        import matplotlib.pyplot as plt

        fig = design.plot()
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110)
        plt.close(fig)
        files[f"{stem}.png"] = buf.getvalue()
    files[f"{stem}.json"] = json.dumps(d, indent=2)
    passed = None
    if lead:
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

    A stored result without an evaluation does not satisfy a request for one.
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
            and (bool(stored.get("evaluation")) or not evaluate)):
        return stored
    return None


def _set_memory_limit(ctx, param, value):
    """``--max-memory-gb``: the limit of :mod:`synth.guards`, passed on through the environment
    (so the worker processes of ``synth batch`` see it too)."""
    from .guards import ENV

    if value is not None:
        if not value >= 0:
            raise click.BadParameter(f"expected a number of GB >= 0, got {value}")
        os.environ[ENV] = repr(float(value))
    return value


memory_option = click.option(
    "--max-memory-gb", type=float, default=None, expose_value=False, is_eager=True,
    callback=_set_memory_limit,
    help="Largest memory a problem may imply (synth.guards; default $SYNTH_MAX_MEMORY_GB "
         "or 4 GB; 0 disables): above it the problem is bad input (exit 2), before any "
         "allocation.")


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


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="synth")
def main():
    """Design, certify and simulate repetitive-control filters."""


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--method", default="cvxpy", show_default=True,
              help="cvxpy, closed_form, or a task extra such as paper.")
@click.option("--solver", default="CLARABEL", show_default=True, help="cvxpy solver name.")
@click.option("--json", "as_json", is_flag=True, help="Print Design.to_dict() as JSON only.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None,
              help="Write the design's figure to this PNG file.")
@click.option("--no-evaluate", is_flag=True, help="Skip the evaluation (simulation).")
@memory_option
def design(file, method, solver, as_json, plot_path, no_evaluate):
    """Design one problem FILE and print a summary (or its JSON)."""
    from .synthesize import synthesize

    try:
        result = synthesize(file, method=method, solver=solver, evaluate=not no_evaluate)
    except ProblemError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    except (ValueError, TypeError) as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    except SynthesisError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(EXIT_NOT_CERTIFIED)
    d = result.to_dict()
    if plot_path:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig = result.plot()
        fig.savefig(plot_path, dpi=110)
        plt.close(fig)
    if as_json:
        click.echo(json.dumps(d, indent=2))
    else:
        click.echo(format_table([_row(Path(file).stem, d, result.solve_seconds)]))
        for c in d["certificate"]["checks"]:
            click.echo(f"  {c['name']}: {c['value']:.6g} <= {c['bound']:.6g} "
                       f"(margin {c['margin']:.4g}, worst at {_fmt(c['worst_frequency_hz'], '.1f')}"
                       f" Hz, {c['grid_points']} points) {'ok' if c['passed'] else 'FAILED'}")
        if d["message"]:
            click.echo(f"  note: {d['message']}")
    sys.exit(EXIT_OK if _is_ok(d) else EXIT_NOT_CERTIFIED)


@main.command()
@click.argument("paths", nargs=-1, required=True, type=click.Path())
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="Directory for one <problem>.json per problem.")
@click.option("--workers", default=1, show_default=True, type=click.IntRange(1, 64),
              help="Worker processes: the pool's, or those of --scheduler local.")
@click.option("--method", default="cvxpy", show_default=True)
@click.option("--solver", default="CLARABEL", show_default=True)
@click.option("--plots", is_flag=True, help="Also write <problem>.png beside each JSON.")
@click.option("--force", is_flag=True, help="Redesign even when a stored result matches.")
@click.option("--no-evaluate", is_flag=True, help="Skip the evaluation (simulation).")
@click.option("--blas-threads", default=1, show_default=True, type=click.IntRange(0, 1024),
              envvar=BLAS_THREADS_ENV, show_envvar=True,
              help="BLAS/OpenMP threads of each worker process (--workers > 1, or "
                   "--scheduler); 0 leaves the environment's setting.")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Run the items on the Dask cluster of this scheduler (tcp://host:8786), "
                   "or 'local': a LocalCluster of --workers processes. Needs synth[dask].")
@click.option("--scheduler-timeout", default=30.0, show_default=True,
              type=click.FloatRange(0, min_open=True),
              help="Seconds to wait for the --scheduler to answer.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
@memory_option
def batch(paths, out_dir, workers, method, solver, plots, force, no_evaluate, blas_threads,
          scheduler, scheduler_timeout, quiet):
    """Redesign every problem file found in PATHS; store results in --out."""
    from tqdm import tqdm

    t_start = time.perf_counter()
    files = find_problem_files(paths)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows, bad, todo = [], [], []
    for f in files:
        stored = None if force else _cached(f, out, method, solver, not no_evaluate)
        if stored is not None:
            rows.append(_row(f.stem, stored, 0.0, note="cached"))
        else:
            todo.append(f)
    # design once per design digest: the first file of each digest leads, the rest follow
    first, followers, leader = [], {}, {}
    for f in todo:
        key = _design_key(f, method, solver)
        if key is not None and key in leader:
            followers[key].append(f)
        else:
            if key is not None:
                leader[key], followers[key] = f, []
            first.append((f, key))
    count = {"not_ok": sum(not r["ok"] for r in rows), "shared": 0}

    def record(kind, payload):
        if kind == "done":
            rows.append(payload)
            count["shared"] += bool(payload["note"])
        elif kind == "bad_input":
            bad.append(payload)
            click.echo(f"error: {payload['error']}", err=True)
        else:
            rows.append({"problem": payload["problem"], "task": payload.get("task", "?"),
                         "status": "solver_error", "objective": None, "certificate": "-",
                         "worst_margin": None, "seconds": None, "note": "", "ok": False})
            click.echo(f"error: {payload['problem']}: {payload['error']}", err=True)
        if kind != "done" or not payload["ok"]:
            count["not_ok"] += 1

    bar = tqdm(total=len(todo), desc="synth batch", unit="problem", file=sys.stderr,
               disable=quiet or not todo)

    def finished(f, key, result) -> list:
        """Record one item; the followers it releases, as ``(file, shared)`` pairs."""
        kind, payload, designed = result
        record(kind, payload)
        bar.set_postfix_str(f"not certified {count['not_ok']}, shared {count['shared']}",
                            refresh=False)
        bar.update()
        if key is None or leader.get(key) != f:
            return []
        shared = None if designed is None else {"with": f.stem, "digest": key,
                                                "designed": designed}
        return [(g, shared) for g in followers[key]]

    args = (method, solver, plots, not no_evaluate)
    if scheduler is not None and todo:
        executor = _Dask(scheduler, workers, blas_threads, scheduler_timeout)
    elif workers == 1 or len(todo) <= 1:
        executor = _Inline()
    else:
        executor = _Pool(workers, blas_threads)
    tag = f"b{os.getpid()}"
    saved_tag = os.environ.get(TMP_TAG_ENV)
    os.environ[TMP_TAG_ENV] = tag          # the client's temporary files carry it

    def stop(signum, frame):               # SIGTERM: the same clean stop as Ctrl-C
        raise KeyboardInterrupt

    saved_term = signal.signal(signal.SIGTERM, stop)
    interrupted = False
    try:
        with executor as ex:
            pending = {}

            def submit(f, key, shared=None):
                lead = key is not None and leader[key] == f and bool(followers[key])
                fut = ex.submit(ex.prepare(f), *args, shared=shared, lead=lead)
                pending[fut] = (f, key)

            try:
                for f, key in first:
                    submit(f, key)
                while pending:
                    for fut in ex.done(pending):
                        f, key = pending.pop(fut)
                        try:
                            res = fut.result()
                        except Exception:  # a bug in a task: report it, keep going
                            res = ("error", {"problem": f.stem,
                                             "error": traceback.format_exc()}, None, {})
                        kind, payload, designed, written = res
                        _store(out, written)  # here, as each item completes: atomically
                        released = finished(f, key, (kind, payload, designed))
                        if released and released[0][1] is not None:  # one copy for them all
                            shared = {**released[0][1], "designed": ex.share(designed)}
                            released = [(g, shared) for g, _ in released]
                        for g, shared in released:
                            submit(g, key, shared)
            except KeyboardInterrupt:
                ex.terminate()  # stop the workers now (a running design would finish first)
                raise
    except SchedulerError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
        signal.signal(signal.SIGTERM, saved_term)
        if saved_tag is None:
            os.environ.pop(TMP_TAG_ENV, None)
        else:
            os.environ[TMP_TAG_ENV] = saved_tag
        for tmp in out.glob(f".*.{tag}.*"):    # a worker stopped mid-write
            tmp.unlink(missing_ok=True)
    if interrupted:
        order = {f.stem: i for i, f in enumerate(files)}
        rows.sort(key=lambda r: order.get(r["problem"], 0))
        if rows:
            click.echo(format_table(rows))
        click.echo(f"interrupted: {len(rows) + len(bad)}/{len(files)} problems done in "
                   f"{time.perf_counter() - t_start:.1f} s ({len(files) - len(todo)} cached, "
                   f"{count['not_ok']} not optimal and certified, {len(bad)} bad input); "
                   "the rest were not run", err=True)
        sys.exit(EXIT_INTERRUPTED)
    order = {f.stem: i for i, f in enumerate(files)}
    rows.sort(key=lambda r: order.get(r["problem"], 0))
    click.echo(format_table(rows))
    elapsed = time.perf_counter() - t_start
    n_run = len(todo)
    rate = f", {n_run / elapsed:.3g} problems/s" if n_run and elapsed > 0 else ""
    click.echo(f"{len(files) - len(todo) + n_run}/{len(files)} problems in {elapsed:.1f} s"
               f"{rate}: {count['not_ok']} not optimal and certified, "
               f"{len(files) - len(todo)} cached, {count['shared']} with a shared design, "
               f"{len(bad)} bad input")
    if bad:
        sys.exit(EXIT_BAD_INPUT)
    sys.exit(EXIT_OK if all(r["ok"] for r in rows) else EXIT_NOT_CERTIFIED)


def _read_design(path: str) -> dict:
    try:
        d = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise click.ClickException(f"{path}: cannot read a design JSON: {exc}") from None
    for key in ("task", "design", "problem"):
        if key not in d:
            raise click.ClickException(f"{path}: not a synth design (missing key {key!r})")
    return d


@main.command()
@click.argument("design_json", type=click.Path(dir_okay=False))
@memory_option
def check(design_json):
    """Re-evaluate the certificate of a stored DESIGN_JSON."""
    from .problem import load_problem
    from .tasks import get_task
    from .tasks.contract import recertify

    try:
        d = _read_design(design_json)
        problem = load_problem(d["problem"]["raw"], source=d["problem"].get("source"))
        cert = recertify(get_task(d["task"]), problem, d["design"])
    except click.ClickException as exc:
        click.echo(f"error: {exc.message}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    except (ProblemError, ValueError, KeyError) as exc:
        click.echo(f"error: {design_json}: {exc}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    stored = {c["name"]: c for c in d.get("certificate", {}).get("checks", [])}
    for c in cert.checks:
        prev = stored.get(c.name, {}).get("value")
        click.echo(f"{c.name}: {c.value:.6g} <= {c.bound:.6g} margin {c.margin:.4g} "
                   f"(stored {_fmt(prev, '.6g')}) {'ok' if c.passed else 'FAILED'}")
    click.echo("certificate " + ("passed" if cert.passed else "FAILED"))
    sys.exit(EXIT_OK if cert.passed else EXIT_NOT_CERTIFIED)


@main.command()
@click.argument("design_json", type=click.Path(dir_okay=False))
@click.option("--format", "fmt", type=click.Choice(["json", "csv", "c", "c-loop"]),
              default="json", show_default=True,
              help="c: a header of coefficient tables; c-loop: the RC loop as C (needs --out).")
@click.option("--out", "out_path", type=click.Path(), default=None,
              help="Write here (atomically) instead of stdout; a directory for c-loop.")
@click.option("--prefix", default=None,
              help="C identifier prefixed to every C symbol (default: from the design name).")
@click.option("--scheme", default=None,
              help="c-loop: the scheme to export (default: the task's first).")
@click.option("--scan-hz", type=float, default=None,
              help="Scan frequency of N~ and d (default: the first evaluation scan).")
def export(design_json, fmt, out_path, prefix, scheme, scan_hz):
    """Export the coefficient tables or the RC loop of DESIGN_JSON for a real-time target."""
    from .errors import ProblemError
    from .export import render
    from .export_loop import c_identifier, export_files, loop_chains, scheme_summaries
    from .tasks import get_task

    try:
        d = _read_design(design_json)
        task = get_task(d["task"])
        if fmt == "c-loop":
            if not out_path:
                raise click.ClickException("--format c-loop writes several files: pass --out "
                                           "DIR")
            if Path(out_path).is_file():
                raise click.ClickException(f"--out {out_path}: expected a directory for "
                                           "c-loop, got a file")
            files = export_files(task, d, scheme=scheme, scan_hz=scan_hz, prefix=prefix)
        else:
            tables, meta = task.export_tables(d)
            schemes = None
            if fmt != "csv" and hasattr(task, "rc_chains"):
                try:
                    schemes = scheme_summaries(loop_chains(task, d, scan_hz=scan_hz))
                except (ValueError, ProblemError):
                    if scan_hz is not None:
                        raise
            title = f"{d['problem']['name']} ({d['task']})"
            text = render(tables, meta, fmt, title=title, schemes=schemes,
                          prefix=c_identifier(d["problem"]["name"]) if prefix is None
                          else prefix)
    except click.ClickException as exc:
        click.echo(f"error: {exc.message}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    except (ValueError, KeyError, ProblemError) as exc:
        click.echo(f"error: {design_json}: {exc}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    if fmt == "c-loop":
        for name, body in files.items():
            write_atomic(Path(out_path) / name, body)
        click.echo(f"wrote {', '.join(sorted(files))} to {out_path}")
    elif out_path:
        write_atomic(Path(out_path), text + "\n")
    else:
        click.echo(text)


if __name__ == "__main__":  # pragma: no cover
    main()
