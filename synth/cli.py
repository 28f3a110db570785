"""The ``synth`` command line: ``design``, ``batch``, ``check``, ``export``.

Exit codes, a contract scripts branch on: 0 when every design is ``optimal`` and
certified, 1 when any is not (or its status is another), 2 for bad input (a bad problem
file, an unreadable design file, an output path that cannot be written -- checked before any
design runs), 3 for an internal error (one line naming the command and the exception;
``synth --debug`` or ``SYNTH_DEBUG=1`` adds the traceback), 130 for a batch stopped by
Ctrl-C or SIGTERM (its workers stopped, its temporary files removed, a partial summary
printed).

``batch`` runs its items in a process pool (``--workers``; spawned processes, each with
``--blas-threads`` BLAS threads, default 1, so workers do not fight over the cores) or on a
Dask cluster (``--scheduler ADDRESS`` or ``local``; the optional ``dask`` extra), skips
problems whose stored result matches (content digest, method, solver, version), and
designs once for problem files that differ only in what the task's evaluation reads
(:func:`synth.tasks.runner.design_digest`): the others say
``"shared_design": {"with": <stem>, "digest": ...}`` and are otherwise complete.  It is
:func:`synth.batch.run_batch` (the same batch from Python) with a progress bar, the summary
and the exit code of its :class:`~synth.batch.BatchReport`.
"""

from __future__ import annotations

import json
import os
import sys
import traceback
from pathlib import Path

import click

from .batch import (
    BLAS_THREADS_ENV,
    EXIT_BAD_INPUT,
    EXIT_INTERNAL,
    EXIT_NOT_CERTIFIED,
    EXIT_OK,
    BatchInterrupted,
    SchedulerError,
    design_warnings,
    find_problem_files,
    format_table,
    format_value,
    is_certified,
    run_batch,
    summary_row,
)
from .batch.progress import BarProgress
from .cli_export import export, verify
from .cli_io import read_design as _read_design
from .cli_io import writable_dir as _writable_dir
from .cli_io import writable_file as _writable_file
from .errors import ProblemError, SynthesisError

__all__ = ["DEBUG_ENV", "main"]

#: Set to a non-empty value other than ``0``: an internal error prints its traceback.
DEBUG_ENV = "SYNTH_DEBUG"



def _set_memory_limit(ctx, param, value):
    """``--max-memory-gb``: the limit of :mod:`synth.problem.guards`, passed on through the
    environment (so the worker processes of ``synth batch`` see it too)."""
    from .problem.guards import ENV

    if value is not None:
        if not value >= 0:
            raise click.BadParameter(f"expected a number of GB >= 0, got {value}")
        os.environ[ENV] = repr(float(value))
    return value


memory_option = click.option(
    "--max-memory-gb", type=float, default=None, expose_value=False, is_eager=True,
    callback=_set_memory_limit,
    help="Largest memory a problem may imply (synth.problem.guards; default $SYNTH_MAX_MEMORY_GB "
         "or 4 GB; 0 disables): above it the problem is bad input (exit 2), before any "
         "allocation.")


class _Synth(click.Group):
    """The command group: an exception no command handles is an internal error (exit 3, one
    line), never a failed certificate; ``--debug`` or ``SYNTH_DEBUG`` shows its traceback."""

    def parse_args(self, ctx, args):
        ctx.meta["synth.argv"] = list(args)  # the command line, for the one-line report
        return super().parse_args(ctx, args)

    def invoke(self, ctx):
        args = ctx.meta.get("synth.argv", [])
        try:
            return super().invoke(ctx)
        except (click.exceptions.Exit, click.ClickException, click.Abort, SystemExit,
                KeyboardInterrupt):
            raise
        except Exception as exc:  # noqa: BLE001 -- the contract's exit 3
            debug = ctx.params.get("debug") or os.environ.get(DEBUG_ENV, "") not in ("", "0")
            if debug:
                traceback.print_exc()
            hint = "" if debug else f" (synth --debug or {DEBUG_ENV}=1 shows the traceback)"
            click.echo(f"internal error: synth {' '.join(args)}: {type(exc).__name__}: "
                       f"{exc}{hint}", err=True)
            ctx.exit(EXIT_INTERNAL)


@click.group(cls=_Synth, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="synth")
@click.option("--debug", is_flag=True, envvar=DEBUG_ENV,
              help="On an internal error (exit 3), print its traceback (also SYNTH_DEBUG=1).")
def main(debug):
    """Design, certify and simulate repetitive-control filters.

    Exit codes: 0 optimal and certified, 1 not certified (or not optimal), 2 bad input
    (including output paths that cannot be written), 3 internal error, 130 interrupted.
    """


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--method", default="cvxpy", show_default=True,
              help="cvxpy, closed_form, or a task extra such as paper.")
@click.option("--solver", default="CLARABEL", show_default=True, help="cvxpy solver name.")
@click.option("--json", "as_json", is_flag=True, help="Print Design.to_dict() as JSON only.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None,
              help="Write the design's figure to this PNG file.")
@click.option("--plot-data", "plot_data_path", type=click.Path(dir_okay=False), default=None,
              help="Write the figure of the plant's measurements against the design's "
                   "rational fit (synth.measured.plot) to this PNG file.")
@click.option("--no-evaluate", is_flag=True, help="Skip the evaluation (simulation).")
@memory_option
def design(file, method, solver, as_json, plot_path, plot_data_path, no_evaluate):
    """Design one problem FILE and print a summary (or its JSON)."""
    from .synthesize import synthesize

    _writable_file(plot_path, "--plot")
    _writable_file(plot_data_path, "--plot-data")
    try:
        problem, measured = file, None
        if plot_data_path:  # refused before the design when there is nothing to draw
            from .measured.plot import measured_plant
            from .problem import load_problem

            problem = load_problem(file)
            measured = measured_plant(problem)
            if measured is None:
                click.echo(f"error: --plot-data: the plant of {file} has no measurement "
                           "(a model only): nothing to draw", err=True)
                sys.exit(EXIT_BAD_INPUT)
        result = synthesize(problem, method=method, solver=solver, evaluate=not no_evaluate)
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
    if plot_data_path:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from .measured.plot import design_fit, plot_measured

        fit, model = design_fit(result), getattr(measured, "model", None)
        fig = plot_measured(measured, fit=fit, model=model)
        fig.savefig(plot_data_path, dpi=110)
        plt.close(fig)
        if fit is None and model is None and no_evaluate:
            click.echo("note: --plot-data: the data alone, no fit drawn: the design fitted "
                       "no model, and the evaluation, where continuous_rc fits one for its "
                       "simulation, was skipped (run without --no-evaluate to draw it)",
                       err=True)
    if as_json:
        click.echo(json.dumps(d, indent=2))
    else:
        click.echo(format_table([summary_row(Path(file).stem, d, result.solve_seconds)]))
        for c in d["certificate"]["checks"]:
            click.echo(f"  {c['name']}: {c['value']:.6g} <= {c['bound']:.6g} "
                       f"(margin {c['margin']:.4g}, worst at "
                       f"{format_value(c['worst_frequency_hz'], '.1f')} Hz, "
                       f"{c['grid_points']} points) {'ok' if c['passed'] else 'FAILED'}")
        if d["message"]:
            click.echo(f"  note: {d['message']}")
        for note in d["problem"].get("notes", []):  # ignored data-file variables, clipped bands
            click.echo(f"  note: {note}")
        for line in design_warnings(d):
            click.echo(f"  {line}")
    sys.exit(EXIT_OK if is_certified(d) else EXIT_NOT_CERTIFIED)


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
              type=click.FloatRange(0, 3600, min_open=True),
              help="Seconds (at most an hour) to wait for the --scheduler to answer.")
@click.option("--threads-per-worker", default=1, show_default=True, type=click.IntRange(1, 64),
              help="Threads of each worker process of --scheduler local.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
@memory_option
def batch(paths, out_dir, workers, method, solver, plots, force, no_evaluate, blas_threads,
          scheduler, scheduler_timeout, threads_per_worker, quiet):
    """Redesign every problem file found in PATHS; store results in --out."""
    try:
        files = find_problem_files(paths)
    except FileNotFoundError as exc:
        raise click.BadParameter(str(exc), param_hint="PATHS") from None
    if not files:
        raise click.BadParameter(f"no *.toml problem file under {', '.join(paths)}",
                                 param_hint="PATHS")
    _writable_dir(out_dir, "--out")
    progress = BarProgress(quiet)
    try:
        report = run_batch(files, out_dir, method=method, solver=solver, workers=workers,
                           blas_threads=blas_threads, scheduler=scheduler,
                           scheduler_timeout=scheduler_timeout,
                           threads_per_worker=threads_per_worker, plots=plots,
                           evaluate=not no_evaluate, force=force, progress=progress,
                           sigterm=True)
    except SchedulerError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    except BatchInterrupted as exc:
        report = exc.report
    finally:
        progress.close()
    if report.rows or not report.interrupted:
        click.echo(report.table())
    click.echo(report.summary(), err=report.interrupted)
    sys.exit(report.exit_code)


def _stored_source(stored: dict, json_path: Path) -> str | None:
    """The problem file a stored design names, found from anywhere: as written (relative to
    the current directory), or relative to the JSON's directory and its parents (a batch's
    ``--out`` beside ``problems/``), or beside the JSON; as written when none exists."""
    src = stored.get("source")
    if not src or src == "<dict>" or Path(src).is_file():
        return src
    here = json_path.absolute().parent
    for base in (here, *list(here.parents)[:3]):
        for cand in (base / src, base / Path(src).name):
            if cand.is_file():
                return str(cand)
    return src


def _same_data(stored: dict, problem, design_json: str) -> None:
    """A data file whose content changed since the design was stored is bad input, named."""
    old = {tuple(f[:2]): f[2] for f in stored.get("data_files", []) if len(f) == 3}
    changed = [f"{key} = {path!r}" for key, path, sha in problem.data_files
               if old.get((key, path)) not in (None, sha)]
    if changed or (not old and stored.get("digest") and problem.data_files
                   and stored["digest"] != problem.digest):
        what = ", ".join(changed) if changed else "a data file"
        raise ProblemError(f"{design_json}: {what} changed since the design was stored "
                           "(its content digest differs): redesign, or check against the "
                           "data it was made with", key="problem.data_files")


@main.command()
@click.argument("design_json", type=click.Path(dir_okay=False))
@memory_option
def check(design_json):
    """Re-evaluate the certificate of a stored DESIGN_JSON."""
    from .problem import load_problem
    from .tasks import get_task
    from .tasks.runner import recertify

    try:
        d = _read_design(design_json)
        problem = load_problem(d["problem"]["raw"],
                               source=_stored_source(d["problem"], Path(design_json)))
        _same_data(d["problem"], problem, design_json)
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
                   f"(stored {format_value(prev, '.6g')}) {'ok' if c.passed else 'FAILED'}")
    click.echo("certificate " + ("passed" if cert.passed else "FAILED"))
    sys.exit(EXIT_OK if cert.passed else EXIT_NOT_CERTIFIED)


main.add_command(export)
main.add_command(verify)


if __name__ == "__main__":  # pragma: no cover
    main()
