"""The README's generated tables: their cells rendered from designs or read from the record,
compared each to its printed digits."""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Iterable

from .designs import Disagreement, rel_difference

#: Columns of the certificates table and the format each number is printed with.
CERT_COLUMNS = ("grid maximum", "worst (refined)", "rise between points <=", "bound", "proven")
CERT_FORMATS = {"grid maximum": ".6g", "worst (refined)": ".6g",
                "rise between points <=": ".2g", "bound": ".3g"}
PAPER_COLUMNS = ("paper", "synth", "tolerance", "within")


def _cells(line: str) -> list[str]:
    return [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]


def _parse_certificates(text: str) -> dict[tuple, tuple[str, str | None]]:
    out: dict[tuple, tuple[str, str | None]] = {}
    body, _, tail = text.partition("\n\n")
    for line in body.splitlines()[2:]:
        stem, check, *cells = _cells(line)
        for col, cell in zip(CERT_COLUMNS, cells, strict=False):
            out[("certificates", stem, check.strip("`"), col)] = (cell, CERT_FORMATS.get(col))
    counts = " ".join(tail.split()).partition(":")[2]
    for stem, n in re.findall(r"([\w.-]+) (\d+)", counts):
        out[("certificates", stem, "sampled only", "checks")] = (n, None)
    return out


@functools.cache
def _paper_formats() -> dict[tuple[str, str], tuple[str, tuple[str, ...]]]:
    """``{(source, quantity): (fmt, needs)}`` of the paper-vs-synth rows."""
    from ..report import rows

    return {(r.source, r.quantity): (r.fmt, r.needs) for r in rows()}


def _parse_paper(text: str, formats) -> dict[tuple, tuple[str, str | None]]:
    out: dict[tuple, tuple[str, str | None]] = {}
    for line in text.splitlines()[2:]:
        source, quantity, *cells = _cells(line)
        fmt = formats.get((source, quantity), (None,))[0]
        for col, cell in zip(PAPER_COLUMNS, cells, strict=False):
            numeric = col in ("paper", "synth") and cell != "—"
            out[("paper-vs-synth", source, quantity, col)] = (cell, fmt if numeric else None)
    return out


def printed_numbers(designs: dict[str, dict]) -> dict[tuple, tuple[str, str | None]]:
    """Every cell of the README's generated tables rendered from ``designs``:
    ``{key: (text, format or None)}``; a paper-vs-synth row that needs an evaluation the
    designs lack is left out."""
    from ..report import render_certificates, render_table, rows

    made = {s: d for s, d in designs.items() if "certificate" in d}
    out = _parse_certificates(render_certificates(made))
    formats = _paper_formats()
    for r in rows():
        if not all(n in made for n in r.needs):
            continue
        try:
            text = render_table(made, [r])
        except (KeyError, IndexError, TypeError, ValueError):
            if all(made[n].get("evaluated", True) for n in r.needs):
                raise
            continue  # a row that reads the evaluation, not run (--no-evaluate)
        out.update(_parse_paper(text, formats))
    return out


def record_numbers(readme: str) -> dict[tuple, tuple[str, str | None]]:
    """The cells of the generated tables in the README text ``readme`` (the record)."""
    from ..report import CERTIFICATES, TABLE, extract_block

    out = _parse_certificates(extract_block(readme, CERTIFICATES))
    out.update(_parse_paper(extract_block(readme, TABLE), _paper_formats()))
    return out


def _unit(value: float, fmt: str) -> float:
    m = re.fullmatch(r"\.(\d+)([gef])", fmt)
    if not m:
        raise ValueError(f"expected a format such as '.7g', got {fmt!r}")
    p, kind = int(m.group(1)), m.group(2)
    if kind == "f":
        return 10.0 ** -p
    if value == 0 or not math.isfinite(value):
        return 0.0
    exponent = math.floor(math.log10(abs(value)))
    return 10.0 ** (exponent - (max(p, 1) - 1 if kind == "g" else p))


def printed_agree(a: str, b: str, fmt: str | None) -> bool:
    """Two printed cells agree: the same text, or, printed with ``fmt``, numbers at most one
    unit apart in their last printed digit (the two roundings of values closer than that
    may fall either side of a rounding boundary).

    Examples
    --------
    >>> printed_agree("0.8", "0.8000001", ".7g")    # 0.8000000 and one unit up
    True
    >>> printed_agree("0.8", "0.8000003", ".7g")
    False
    >>> printed_agree("1", "2", ".3g"), printed_agree("yes", "**no**", None)
    (False, False)
    """
    if a == b:
        return True
    if fmt is None:
        return False
    try:
        x, y = float(a), float(b)
    except ValueError:
        return False
    unit = max(_unit(x, fmt), _unit(y, fmt))
    return abs(x - y) <= unit * (1 + 1e-9)


def _key_problem(key: tuple, formats) -> str:
    if key[0] == "certificates":
        return key[1]
    return ",".join(formats.get((key[1], key[2]), ("", ("-",)))[1])


def _key_quantity(key: tuple) -> str:
    if key[0] == "certificates":
        return f"README certificates: {key[2]} [{key[3]}]"
    return f"README paper-vs-synth: {key[1]}: {key[2]} [{key[3]}]"


def compare_printed(name_a: str, a: dict, name_b: str, b: dict, *,
                    undesigned: Iterable[str] = ()) -> list[Disagreement]:
    """Disagreements between two sets of printed cells (:func:`printed_numbers`), each cell
    to its printed digits (:func:`printed_agree`); a cell on one side only is one too.  The
    cells of the ``undesigned`` problems (no design on one side: its status says so) make
    one disagreement per problem, their count.

    Examples
    --------
    >>> a = {("certificates", "p", "g", "bound"): ("1", ".3g")}
    >>> compare_printed("A", a, "B", {("certificates", "p", "g", "bound"): ("1.5", ".3g")})[0].b
    '1.5'
    """
    formats = _paper_formats()
    out = []
    undesigned = set(undesigned)
    missing: dict[str, list[int]] = {}
    for key in sorted(set(a) | set(b)):
        stems = set(_key_problem(key, formats).split(","))
        if stems & undesigned:
            count = missing.setdefault(",".join(sorted(stems)), [0, 0])
            count[0] += key in a
            count[1] += key in b
            continue
        ta, fa = a.get(key, ("absent", None))
        tb, fb = b.get(key, ("absent", None))
        if key in a and key in b and printed_agree(ta, tb, fa or fb):
            continue
        try:
            rel = rel_difference(float(ta), float(tb))
        except ValueError:
            rel = None
        out.append(Disagreement(_key_problem(key, formats), _key_quantity(key),
                                name_a, ta, name_b, tb, rel))
    for stems, (na, nb) in missing.items():
        if na != nb:
            out.append(Disagreement(stems, "README tables: cells printed", name_a, na,
                                    name_b, nb))
    return out


def record_required(record: dict, designs: dict[str, dict], run: Iterable[str]) -> set:
    """The record's cells a run of ``run`` (stems) must reproduce: certificate rows of the
    problems run, paper-vs-synth rows whose problems were all run and evaluated."""
    run = set(run)
    formats = _paper_formats()
    need = set()
    for key in record:
        if key[0] == "certificates":
            if key[1] in run:
                need.add(key)
        else:
            stems = formats.get((key[1], key[2]), ("", ()))[1]
            if stems and all(s in run and designs.get(s, {}).get("evaluated") for s in stems):
                need.add(key)
    return need

