"""``synth export`` and ``synth verify``: a stored design's tables or RC loop for a real-time
target, and the check of an exported loop against its reference vectors.

Exit codes as every command's: 0 written (and verified) and certified; 1 an export whose
rounded coefficients fail the certificate or whose correction deviates beyond its tolerance
(refused, or written with ``--force`` and marked uncertified), or a verification that
fails; 2 bad input (including no C compiler for ``--verify``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import click

from .batch import EXIT_BAD_INPUT, EXIT_NOT_CERTIFIED, EXIT_OK, write_atomic
from .cli_io import read_design, writable_dir, writable_file
from .errors import ProblemError

__all__ = ["export", "verify"]

NUMERIC = ("float64", "float32", "q31", "q15")


@click.command()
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
@click.option("--numeric", type=click.Choice(NUMERIC), default="float64", show_default=True,
              help="c-loop: the target's arithmetic (fixed point: q31, q15).")
@click.option("--force", is_flag=True,
              help="c-loop: write an export that fails its check, marked uncertified (exit 1).")
@click.option("--verify", "do_verify", is_flag=True,
              help="c-loop: write reference vectors and check the compiled loop against them.")
@click.option("--cmsis", is_flag=True,
              help="c-loop: also write the biquads in CMSIS-DSP's layout (float32, q31).")
def export(design_json, fmt, out_path, prefix, scheme, scan_hz, numeric, force, do_verify,
           cmsis):
    """Export the coefficient tables or the RC loop of DESIGN_JSON for a real-time target."""
    if fmt != "c-loop" and (numeric != "float64" or force or do_verify or cmsis):
        _bad("--numeric, --force, --verify and --cmsis are options of --format c-loop")
    if out_path is not None:
        try:
            (writable_dir if fmt == "c-loop" else writable_file)(out_path, "--out")
        except click.BadParameter as exc:
            _bad(exc.format_message())
    try:
        d = read_design(design_json)
        if fmt == "c-loop":
            if not out_path:
                raise click.ClickException("--format c-loop writes several files: pass --out "
                                           "DIR")
            sys.exit(_export_loop(d, out_path, prefix=prefix, scheme=scheme, scan_hz=scan_hz,
                                  numeric=numeric, force=force, do_verify=do_verify,
                                  cmsis=cmsis))
        text = _tables(d, fmt, prefix=prefix, scan_hz=scan_hz)
    except click.ClickException as exc:
        _bad(exc.message)
    except (ValueError, KeyError, ProblemError) as exc:
        _bad(f"{design_json}: {exc}")
    if out_path:
        write_atomic(Path(out_path), text + "\n")
    else:
        click.echo(text)


def _bad(message: str):
    click.echo(f"error: {message}", err=True)
    sys.exit(EXIT_BAD_INPUT)


def _tables(d: dict, fmt: str, *, prefix, scan_hz) -> str:
    from .export.rc_chain import c_identifier, scheme_summaries
    from .export.tables import render
    from .tasks import get_task
    from .tasks.runner import export_tables, rc_chains

    task = get_task(d["task"])
    tables, meta = export_tables(task, d)
    schemes = None
    if fmt != "csv" and task.provides("rc_chains"):
        try:
            schemes = scheme_summaries(rc_chains(task, d, scan_hz=scan_hz))
        except (ValueError, ProblemError):
            if scan_hz is not None:
                raise
    title = f"{d['problem']['name']} ({d['task']})"
    return render(tables, meta, fmt, title=title, schemes=schemes,
                  prefix=c_identifier(d["problem"]["name"]) if prefix is None else prefix)


def _export_loop(d: dict, out_path: str, *, prefix, scheme, scan_hz, numeric, force,
                 do_verify, cmsis) -> int:
    """Export, report, write (unless refused), verify; the exit code."""
    from .export.firmware import export_loop, report_lines
    from .export.host import compiler
    from .export.verify import check_dir, vectors_csv
    from .tasks import get_task

    if do_verify and compiler() is None:
        raise click.ClickException("--verify compiles the exported loop on this host: no C "
                                   "compiler (cc or gcc) on PATH")
    x = export_loop(get_task(d["task"]), d, scheme=scheme, scan_hz=scan_hz, prefix=prefix,
                    numeric=numeric, cmsis=cmsis, force=force)
    for line in report_lines(x.fidelity, x.scheme, x.scan_hz):
        click.echo(line)
    if x.refused and not force:
        click.echo(f"refused: {x.refused} (--force writes it, marked uncertified)", err=True)
        return EXIT_NOT_CERTIFIED
    files = dict(x.files)
    if do_verify:
        files[f"{x.prefix}_vectors.csv"] = vectors_csv(x, x.samples_per_period)
    for name, body in files.items():
        write_atomic(Path(out_path) / name, body)
    click.echo(f"wrote {', '.join(sorted(files))} to {out_path}"
               + (" (UNCERTIFIED: --force)" if x.refused else ""))
    code = EXIT_NOT_CERTIFIED if x.refused else EXIT_OK
    if do_verify:
        for r in check_dir(out_path, prefix=x.prefix):
            click.echo(_verify_line(r))
            code = code if r.passed else EXIT_NOT_CERTIFIED
    return code


def _verify_line(r) -> str:
    return (f"verify {r.prefix} ({r.numeric}): compiled on the host, worst deviation "
            f"{r.deviation_abs:.3g} against the vectors' tolerance {r.tolerance_abs:.3g}: "
            + ("passed" if r.passed else "FAILED"))


@click.command()
@click.argument("directory", type=click.Path(file_okay=False))
def verify(directory):
    """Compile each exported loop in DIRECTORY on the host and check it against its
    reference vectors (<prefix>_vectors.csv, written by export --verify)."""
    from .export.verify import check_dir

    try:
        results = check_dir(directory)
    except (ValueError, OSError) as exc:
        _bad(str(exc))
    except RuntimeError as exc:
        if "no C compiler" in str(exc):
            _bad(str(exc))
        click.echo(f"verify FAILED: {exc}", err=True)  # the exported C does not compile
        sys.exit(EXIT_NOT_CERTIFIED)
    for r in results:
        click.echo(_verify_line(r))
    sys.exit(EXIT_OK if all(r.passed for r in results) else EXIT_NOT_CERTIFIED)
