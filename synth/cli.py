"""The ``synth`` command line: ``design``, ``batch``, ``check``, ``export``.

Exit codes: 0 when every design is ``optimal`` and certified, 1 when any is
not, 2 for bad input (a bad problem file, an unreadable design file).
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import click

from .errors import ProblemError, SynthesisError

__all__ = ["main", "write_atomic", "find_problem_files"]

EXIT_OK, EXIT_NOT_CERTIFIED, EXIT_BAD_INPUT = 0, 1, 2


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file and a rename (never a truncated file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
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


def _design_one(path: str, out_dir: str, method: str, solver: str, plots: bool,
                evaluate: bool = True) -> tuple:
    """Worker: design one problem file and store its JSON. Returns (kind, payload)."""
    import matplotlib

    matplotlib.use("Agg")
    from .problem import load_problem
    from .synthesize import synthesize

    stem = Path(path).stem
    t0 = time.perf_counter()
    try:
        problem = load_problem(path)
    except ProblemError as exc:
        return "bad_input", {"problem": stem, "error": str(exc)}
    try:
        design = synthesize(problem, method=method, solver=solver, evaluate=evaluate)
    except (SynthesisError, ProblemError, ValueError, TypeError) as exc:
        return "error", {"problem": stem, "task": problem.task, "error": str(exc)}
    d = design.to_dict()
    text = json.dumps(d, indent=2)
    write_atomic(Path(out_dir) / f"{stem}.json", text)
    if plots:
        import matplotlib.pyplot as plt

        fig = design.plot()
        tmp = Path(out_dir) / f".{stem}.png.tmp.png"
        fig.savefig(tmp, dpi=110)
        plt.close(fig)
        os.replace(tmp, Path(out_dir) / f"{stem}.png")
    return "done", _row(stem, d, time.perf_counter() - t0)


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
@click.option("--workers", default=1, show_default=True, type=click.IntRange(1, 64))
@click.option("--method", default="cvxpy", show_default=True)
@click.option("--solver", default="CLARABEL", show_default=True)
@click.option("--plots", is_flag=True, help="Also write <problem>.png beside each JSON.")
@click.option("--force", is_flag=True, help="Redesign even when a stored result matches.")
@click.option("--no-evaluate", is_flag=True, help="Skip the evaluation (simulation).")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def batch(paths, out_dir, workers, method, solver, plots, force, no_evaluate, quiet):
    """Redesign every problem file found in PATHS; store results in --out."""
    from tqdm import tqdm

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

    def record(kind, payload):
        if kind == "done":
            rows.append(payload)
        elif kind == "bad_input":
            bad.append(payload)
            click.echo(f"error: {payload['error']}", err=True)
        else:
            rows.append({"problem": payload["problem"], "task": payload.get("task", "?"),
                         "status": "solver_error", "objective": None, "certificate": "-",
                         "worst_margin": None, "seconds": None, "note": "", "ok": False})
            click.echo(f"error: {payload['problem']}: {payload['error']}", err=True)

    bar = tqdm(total=len(todo), desc="synth batch", unit="problem", file=sys.stderr,
               disable=quiet or not todo)
    try:
        if workers == 1 or len(todo) <= 1:
            for f in todo:
                bar.set_postfix_str(f.stem)
                record(*_design_one(str(f), str(out), method, solver, plots, not no_evaluate))
                bar.update()
        else:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                futs = {pool.submit(_design_one, str(f), str(out), method, solver, plots,
                                    not no_evaluate): f for f in todo}
                for fut in as_completed(futs):
                    try:
                        record(*fut.result())
                    except Exception:  # a bug in a task: report it, keep the batch going
                        f = futs[fut]
                        record("error", {"problem": f.stem, "error": traceback.format_exc()})
                    bar.update()
    finally:
        bar.close()
    order = {f.stem: i for i, f in enumerate(files)}
    rows.sort(key=lambda r: order.get(r["problem"], 0))
    click.echo(format_table(rows))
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
