"""The README's generated tables: "paper vs synth", certificates, the problem keys.

Every row pairs a number the seed publishes (with its table, figure or
equation) with the same quantity computed by synth from the shipped problem
files, and the tolerance the tests hold it to.  The table in README.md is
produced by::

    python -m synth.report --write README.md

and ``tests/test_readme.py`` regenerates it and compares, so the README can
never disagree with the code.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import textwrap
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Row", "rows", "render_table", "render_certificates",
           "render_keys", "replace_block", "compute_designs", "resolve", "row_from_data"]

TABLE = "paper-vs-synth"
CERTIFICATES = "certificates"
KEYS = "problem-keys"
_UNITS = {"_hz": "Hz", "_rad_s": "rad/s", "_um": "µm", "_nm": "nm", "_s": "s", "_pct": "%",
          "_db": "dB", "_ms": "ms"}


@dataclass(frozen=True)
class Row:
    """One comparison.

    Attributes
    ----------
    needs : tuple of str
        Problem-file stems whose designs the row reads (the row is shown when all are present).
    source : str
        Seed file and table / figure / equation.
    quantity : str
    paper : float or None
        The seed's number (``None`` when the seed gives a relation, not a number).
    get : callable
        ``designs -> float``: the same quantity from the designs' ``to_dict()``.
    tolerance : str
        How close it must be, in words.
    within : callable or None
        ``(paper, ours, designs) -> bool``; ``None`` for a comparison with no tolerance
        (the seed's number depends on data it does not publish).
    fmt : str
        Format of both numbers.
    """

    needs: tuple[str, ...]
    source: str
    quantity: str
    paper: float | None
    get: Callable[[dict], float]
    tolerance: str
    within: Callable[[float | None, float, dict], bool] | None
    fmt: str = ".3g"


def rel(x: float):
    """Within ``x`` relative of the paper's number."""
    return lambda p, o, _: abs(o - p) <= x * abs(p)


def absol(x: float):
    """Within ``x`` of the paper's number."""
    return lambda p, o, _: abs(o - p) <= x


def factor(x: float):
    """Within a factor ``x`` of the paper's number (hardware against a model)."""
    return lambda p, o, _: p / x <= o <= p * x


def _select(items: list, selector: dict):
    """The entry of ``items`` a path's selector names (see :func:`resolve`)."""
    if set(selector) == {"nearest"}:
        ((key, target),) = selector["nearest"].items()
        return min(items, key=lambda x: abs(x[key] - target))
    for x in items:
        if all(x.get(k) == v for k, v in selector.items()):
            return x
    raise KeyError(f"no entry with {selector}")


def resolve(ref, designs: dict) -> float:
    """The number a row's ``synth`` reference names in ``designs`` (keyed by file stem).

    A reference is a path ``[stem, key, key, ...]`` into the design's ``to_dict()``, or
    ``{"path": [...], "scale": x}`` (the number times ``x``).  A key that is a dict selects
    an entry of a list: the first whose items all equal it, or with ``{"nearest": {k: v}}``
    the entry whose ``k`` is nearest ``v``.

    Examples
    --------
    >>> ds = {"a": {"scans": [{"scan_hz": 10.0, "e": 1.0}, {"scan_hz": 20.0, "e": 2.0}]}}
    >>> resolve(["a", "scans", {"nearest": {"scan_hz": 19.0}}, "e"], ds)
    2.0
    >>> resolve({"path": ["a", "scans", {"scan_hz": 10.0}, "e"], "scale": 1e3}, ds)
    1000.0
    """
    path, scale = (ref["path"], ref.get("scale", 1.0)) if isinstance(ref, dict) else (ref, 1.0)
    x = designs[path[0]]
    for key in path[1:]:
        x = _select(x, key) if isinstance(key, dict) else x[key]
    return scale * x if scale != 1.0 else x


#: The tolerance kinds of a data row: ``[kind, x]`` -> ``(paper, ours, designs) -> bool``;
#: ``x`` of the comparisons is a number or a ``synth`` reference (:func:`resolve`).
WITHIN = {"rel": rel, "abs": absol, "factor": factor}
_COMPARE = {"<": lambda o, x: o < x, "<=": lambda o, x: o <= x, ">=": lambda o, x: o >= x}


def _within(spec) -> Callable | None:
    if spec is None:
        return None
    kind, x = spec
    if kind in WITHIN:
        return WITHIN[kind](x)
    if kind not in _COMPARE:
        raise ValueError(f"within: expected one of {', '.join([*WITHIN, *_COMPARE])}, "
                         f"got {kind!r}")
    cmp = _COMPARE[kind]
    if isinstance(x, int | float):
        return lambda p, o, _: cmp(o, x)
    return lambda p, o, ds: cmp(o, resolve(x, ds))


def row_from_data(d: dict) -> Row:
    """The :class:`Row` of one data row of a task's ``paper.ROWS``.

    Keys: ``needs`` (stems), ``source``, ``quantity``, ``paper`` (number or ``None``),
    ``synth`` (a reference, :func:`resolve`), ``tolerance`` (words), ``within``
    (``None``, ``["rel" | "abs" | "factor", x]`` or ``["<" | "<=" | ">=", number or
    reference]``) and optionally ``fmt``.

    Examples
    --------
    >>> r = row_from_data({"needs": ["t"], "source": "s", "quantity": "q", "paper": 2.0,
    ...                    "synth": ["t", "x"], "tolerance": "±10 %", "within": ["rel", 0.1]})
    >>> r.get({"t": {"x": 2.1}}), r.within(r.paper, 2.1, {})
    (2.1, True)
    """
    ref = d["synth"]
    return Row(tuple(d["needs"]), d["source"], d["quantity"], d["paper"],
               lambda ds: resolve(ref, ds), d["tolerance"], _within(d["within"]),
               d.get("fmt", ".3g"))


def rows() -> list[Row]:
    """The rows of every task that has a ``paper`` module (``<task package>.paper``), in the
    order of :func:`synth.tasks.available_tasks`: discovered, not listed.

    A ``paper`` module holds ``ROWS``, plain data (:func:`row_from_data`): tasks never
    import this generator.
    """
    import importlib

    from .tasks import available_tasks, get_task

    out: list[Row] = []
    for name in available_tasks():
        package = type(get_task(name)).__module__
        try:
            mod = importlib.import_module(f"{package}.paper")
        except ModuleNotFoundError as exc:
            if exc.name != f"{package}.paper":
                raise
            continue
        out += [row_from_data(d) for d in mod.ROWS]
    return out


def render_table(designs: dict[str, dict], rows: list[Row] | None = None) -> str:
    """Markdown table of ``rows`` for the designs present (keyed by problem-file stem).

    Examples
    --------
    >>> row = Row(("toy",), "seed 000 eq. (0)", "answer", 42.0, lambda ds: ds["toy"]["x"],
    ...           "±1", absol(1.0))
    >>> print(render_table({"toy": {"x": 42.5}}, [row]).splitlines()[2])
    | seed 000 eq. (0) | answer | 42 | 42.5 | ±1 | yes |
    """
    rows = globals()["rows"]() if rows is None else rows
    lines = ["| source | quantity | paper | synth | tolerance | within |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        if not all(n in designs for n in r.needs):
            continue
        ours = float(r.get(designs))
        paper = "—" if r.paper is None else format(r.paper, r.fmt)
        if r.within is None:
            ok = "n/a"
        else:
            ok = "yes" if r.within(r.paper, ours, designs) else "**no**"
        lines.append(f"| {r.source} | {r.quantity} | {paper} | {format(ours, r.fmt)} | "
                     f"{r.tolerance} | {ok} |")
    return "\n".join(lines)


def render_certificates(designs: dict[str, dict]) -> str:
    """Markdown table of every check proven over the continuum, with its grid value.

    One row per check whose ``coverage`` is ``"continuum"``: the maximum on the verification
    grid, the refined worst value (``value``), how far above the grid maximum the function
    can rise between grid points (``bound_between_points``), the bound, and whether the
    check is proven; then, per problem, how many checks are sampled only.

    Values are printed to 6 significant digits: a check whose worst case sits on a solve's
    active constraint (vfd's ``small_gain_margin``, ``max_gain``) moves with the solver's
    path by up to 3e-7 between BLAS kernels and thread counts, and a 7th digit would too
    (docs/design-notes.md, *Printed digits*).

    Examples
    --------
    >>> chk = {"name": "g", "coverage": "continuum", "grid_value": 0.5, "value": 0.5000001,
    ...        "bound_between_points": 0.01, "bound": 1.0, "proven": True}
    >>> print(render_certificates({"toy": {"certificate": {"checks": [chk]}}}).splitlines()[2])
    | toy | `g` | 0.5 | 0.5 | 0.01 | 1 | yes |
    """
    lines = ["| problem | check | grid maximum | worst (refined) | rise between points <= | "
             "bound | proven |", "|---|---|---|---|---|---|---|"]
    sampled = []
    for stem in sorted(designs):
        checks = designs[stem].get("certificate", {}).get("checks", [])
        cont = [c for c in checks if c.get("coverage") == "continuum"]
        for c in cont:
            rise = c.get("bound_between_points")
            lines.append(f"| {stem} | `{c['name']}` | {c['grid_value']:.6g} | {c['value']:.6g} | "
                         f"{'—' if rise is None else format(rise, '.2g')} | {c['bound']:.3g} | "
                         f"{'yes' if c.get('proven') else '**no**'} |")
        rest = len(checks) - len(cont)
        if rest:
            sampled.append(f"{stem} {rest}")
    tail = textwrap.fill("Sampled only (checks per problem): " + ", ".join(sampled) + ".", 96)
    return "\n".join(lines) + "\n\n" + tail


def _unit(key: str) -> str:
    leaf = key.rsplit(".", 1)[-1]
    for suffix, unit in _UNITS.items():
        if leaf.endswith(suffix):
            return unit
    return ""


def _show(v) -> str:
    if isinstance(v, str) and v != "required":
        return repr(v)
    if isinstance(v, float):
        return format(v, "g")
    return "none" if v is None else str(v)


def render_keys(problems_dir: Path) -> str:
    """Markdown reference of every key the shipped problem files are read with.

    Generated by logging each :class:`~synth.problem.reader.Reader` access while loading every
    ``*.toml`` in ``problems_dir``, grouped by task: the key path, type, unit (from the
    key's suffix), default (``required`` when it must be given) and constraints.
    """
    from .problem import load_problem

    by_task: dict[str, dict[str, tuple]] = {}
    files: dict[str, list[str]] = {}
    for f in sorted(Path(problems_dir).glob("*.toml")):
        log: list = []
        prob = load_problem(f, log=log)
        files.setdefault(prob.task, []).append(f.name)
        keys = by_task.setdefault(prob.task, {})
        for key, kind, default, constraint in log:
            keys.setdefault(key, (kind, default, constraint))
    out = []
    for task in sorted(by_task):
        out.append(f"**`{task}`** ({', '.join(f'`problems/{n}`' for n in files[task])})\n")
        out.append("| key | type | unit | default | constraint |")
        out.append("|---|---|---|---|---|")
        for key, (kind, default, constraint) in by_task[task].items():
            out.append(f"| `{key}` | {kind} | {_unit(key)} | {_show(default)} | {constraint} |")
        out.append("")
    return "\n".join(out).rstrip()


def _markers(name: str) -> tuple[str, str]:
    return (f"<!-- {name}:start (generated by `python -m synth.report --write README.md`) -->",
            f"<!-- {name}:end -->")


def replace_block(text: str, name: str, content: str) -> str:
    """Put ``content`` between the ``name`` generated-block markers of ``text``.

    Examples
    --------
    >>> t = "a\\n" + "\\n".join(_markers("x")) + "\\nb"
    >>> replace_block(t, "x", "NEW").splitlines()[2]
    'NEW'
    """
    start, end = _markers(name)
    pattern = re.compile(re.escape(start) + r".*?" + re.escape(end), re.S)
    if not pattern.search(text):
        raise ValueError(f"README has no {name} block markers")
    return pattern.sub(lambda _: f"{start}\n{content}\n{end}", text)


def extract_block(text: str, name: str) -> str:
    """The content of the ``name`` generated block of ``text``."""
    start, end = _markers(name)
    m = re.search(re.escape(start) + r"\n(.*?)\n" + re.escape(end), text, re.S)
    if not m:
        raise ValueError(f"README has no {name} block markers")
    return m.group(1)


def compute_designs(problems_dir: Path) -> dict[str, dict]:
    """Design every problem file (with evaluation) and return ``{stem: to_dict()}``."""
    from .synthesize import synthesize

    return {p.stem: synthesize(p).to_dict() for p in sorted(Path(problems_dir).glob("*.toml"))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m synth.report", description=__doc__.split("\n")[0])
    ap.add_argument("--problems", default="problems", help="directory of problem files")
    ap.add_argument("--designs", default=None,
                    help="read stored designs (synth batch --out DIR) instead of designing")
    ap.add_argument("--write", default=None, help="rewrite the block in this README")
    args = ap.parse_args(argv)
    if args.designs:
        designs = {p.stem: json.loads(p.read_text()) for p in Path(args.designs).glob("*.json")}
    else:
        designs = compute_designs(Path(args.problems))
    blocks = {TABLE: render_table(designs), CERTIFICATES: render_certificates(designs),
              KEYS: render_keys(Path(args.problems))}
    if args.write:
        path = Path(args.write)
        text = path.read_text()
        for name, content in blocks.items():
            text = replace_block(text, name, content)
        path.write_text(text)
    else:
        sys.stdout.write("\n\n".join(blocks.values()) + "\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
