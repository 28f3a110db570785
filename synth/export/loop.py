"""The plug-in RC loop of a stored design as C: one generic engine plus per-design tables.

``synth export --format c-loop --numeric FMT --out DIR`` writes four files:

* ``synth_rc_<f>.h`` / ``synth_rc_<f>.c`` -- the generic engine of the format (``f64``,
  ``f32``, ``q31``, ``q15``; :mod:`synth.export.c_engine`), the same text for every design;
* ``<prefix>.h`` / ``<prefix>.c`` -- the design: how each stage is realised and why, its
  tables (taps, sections, Farrow matrices, gain schedules), buffer sizes as macros, a state
  struct and ``<prefix>_init`` / ``_step`` / ``_plant_input`` / ``_set_d``, and in the
  header's comment the export's report (the rounded-coefficient certificate and the
  deviation against the harness, :mod:`synth.export.fidelity`).

No allocation (every buffer is a fixed-size member of the state struct), C99 and the C
standard library only (``<stdint.h>`` for fixed point).
"""

from __future__ import annotations

import re

import numpy as np

from .c_engine import SUFFIX, engine_files
from .program import STAGE_FILTER, Program
from .rc_chain import RCChain

__all__ = ["render_loop", "c_number"]


def c_number(x, numeric: str) -> str:
    """A C literal of ``x`` in the format (float32 with its ``f`` suffix, exact).

    Parameters
    ----------
    x : float or int
    numeric : str

    Examples
    --------
    >>> c_number(0.1, "float32"), c_number(-2147483648, "q31"), c_number(0.5, "float64")
    ('0.1f', '(-2147483647 - 1)', '0.5')
    """
    if numeric.startswith("q"):
        v = int(x)
        return f"({v + 1} - 1)" if v == -(2 ** ({"q31": 31, "q15": 15}[numeric])) else str(v)
    x = float(x)
    if not np.isfinite(x):
        raise ValueError(f"coefficient {x!r}: expected a finite number")
    if numeric == "float32":
        f = np.float32(x)
        if f == 0 or 1e-4 <= abs(f) < 1e7:
            s = np.format_float_positional(f, unique=True, trim="0")
        else:
            s = np.format_float_scientific(f, unique=True, trim="0")
        return s + "f"
    return repr(x)


def _array(ctype: str, name: str, values, numeric: str, per_line: int = 4) -> list[str]:
    vals = [c_number(v, numeric) for v in values] or [c_number(0, numeric)]
    lines = [f"static const {ctype} {name}[{len(vals)}] = {{"]
    for j in range(0, len(vals), per_line):
        lines.append("    " + ", ".join(vals[j:j + per_line])
                     + ("," if j + per_line < len(vals) else ""))
    lines.append("};")
    return lines


def _comment(text: str) -> str:
    return str(text).replace("*/", "* /")


def _c_string(s: str) -> str:
    return str(s).replace("\\", "\\\\").replace('"', '\\"')


def render_loop(chain: RCChain, prefix: str, *, title: str, fs_hz: float, program: Program,
                target, report_lines=(), uncertified: str | None = None,
                cmsis: bool = False) -> dict[str, str]:
    """``{file name: text}`` of the design's ``<prefix>.h`` / ``<prefix>.c`` and the engine.

    Parameters
    ----------
    chain : RCChain
    prefix : str
        A C identifier (lower case is used for functions and types, upper case for macros).
    title : str
        The design's name, for the comments.
    fs_hz : float
        The sampling rate.
    program : synth.export.program.Program
    target : synth.export.numeric.Target
        The coefficients as stored.
    report_lines : sequence of str
        The export's report, written into the header's comment.
    uncertified : str, optional
        Why the export is not certified (``--force``): written at the top of both files.
    cmsis : bool
        Also write ``<prefix>_cmsis.h``: every stage's biquads in CMSIS-DSP's layout
        (:mod:`synth.export.cmsis`).

    Raises
    ------
    ValueError
        ``prefix`` is not a C identifier.
    """
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", prefix or ""):
        raise ValueError(f"prefix: expected a C identifier, got {prefix!r}")
    numeric = target.fmt.name
    lo, up = prefix, prefix.upper()
    warn = ([f" * UNCERTIFIED (exported with --force): {_comment(uncertified)}", " *"]
            if uncertified else [])
    h = _header(chain, program, target, lo, up, title=title, fs_hz=fs_hz, warn=warn,
                report=report_lines)
    c = (_source_head(chain, program, lo, title=title, warn=warn)
         + _tables(program, target, lo, up) + _descriptors(program, target, lo, up)
         + _functions(program, target, lo, up))
    files = {**engine_files(numeric), f"{lo}.h": "\n".join(h), f"{lo}.c": "\n".join(c)}
    if cmsis:
        from .cmsis import render_cmsis

        files[f"{lo}_cmsis.h"] = render_cmsis(program, target, lo, up, title=title)
    return files


def _header(chain, p: Program, target, lo, up, *, title, fs_hz, warn, report) -> list[str]:
    """The lines of ``<prefix>.h``: the report, the loop's macros, state type and functions."""
    numeric = target.fmt.name
    s = SUFFIX[numeric]
    word = f"synth_{s}_word"
    fixed = target.fmt.kind == "fixed"
    inject_ref = chain.inject == "reference"
    d = 0.0 if chain.d is None else float(chain.d)
    head = [f"/* {lo}.h -- {_comment(title)}, scheme {_comment(chain.scheme)}: the plug-in RC",
            f" * loop in {numeric}, generated by synth; do not edit.", *warn,
            f" * {_comment(chain.equation)}" if chain.equation else " *",
            f" * u_rc is added to the {'reference' if inject_ref else 'plant input'}"
            f" ({chain.inject} injection).",
            " * Per sample: u_rc = " + lo + "_step(&s, e)" + (
                f"; then {lo}_plant_input(&s, u_t) with u_t = u + u_rc." if p.n_m else ".")]
    if fixed:
        head += [f" * Fixed point: a signal x is the word round(x * 2^{up}_FRAC_BITS),",
                 f" * saturated to {target.fmt.ctype}; full scale "
                 f"+-{2.0 ** (target.fmt.bits - 1 - target.frac):g} (at least twice the",
                 " * largest signal of the harness's run at the evaluation's scan)."]
    head += [" *", *(" * " + _comment(r) for r in report), " */"]
    macros = [f"#define {up}_FS_HZ {fs_hz!r}", f"#define {up}_SCAN_HZ {float(chain.scan_hz)!r}",
              f"#define {up}_N_TILDE {int(chain.n_tilde)}",
              f"#define {up}_D {d!r}" + ("" if chain.d is not None
                                         else "  /* the scheme has no fractional delay */"),
              f"#define {up}_M {int(chain.m or 0)}",
              f'#define {up}_SCHEME "{_c_string(chain.scheme)}"',
              f'#define {up}_NUMERIC "{numeric}"',
              f"#define {up}_CERTIFIED {0 if warn else 1}",
              f"#define {up}_INJECT_REFERENCE {int(inject_ref)}",
              f"#define {up}_USES_PLANT_INPUT {int(p.n_m > 0)}",
              f"#define {up}_HAS_FARROW {int(bool(p.farrow))}",
              f"#define {up}_HAS_SCHEDULE {int(p.sched_off.size > 0)}",
              f"#define {up}_STAGES {p.n_stages}",
              f"#define {up}_BUF_LEN {max(p.buf_len, 1)}",
              f"#define {up}_ST_LEN {max(p.st_len, 1)}",
              f"#define {up}_TAPS_LEN {max(p.taps_len, 1)}"]
    if fixed:
        macros.append(f"#define {up}_FRAC_BITS {int(target.frac)}")
    state = "int64_t" if fixed else word
    setd = ("/* Set the fractional delay of F(z,d) at run time (designed for 0 <= d < 1);",
            " * returns 0, or -1 when the scheme has no F(z,d)" + (
                " or the format is fixed point (re-export at the new d). */" if fixed
                else ". */"))
    return head + [f"#ifndef {up}_LOOP_H", f"#define {up}_LOOP_H", "",
                   f'#include "synth_rc_{s}.h"', "", *macros, "",
                   "typedef struct {",
                   f"    {word} buf[{up}_BUF_LEN];",
                   f"    {state} st[{up}_ST_LEN];",
                   f"    {word} taps[{up}_TAPS_LEN];",
                   f"    synth_{s}_index head[{up}_STAGES];",
                   f"    synth_{s}_work w;",
                   f"}} {lo}_state;",
                   "",
                   f"/* Zero the state; F(z,d) at d = {up}_D. */",
                   f"void {lo}_init({lo}_state *s);",
                   "/* One sample: measured error e in, RC correction u_rc out. */",
                   f"{word} {lo}_step({lo}_state *s, {word} e);",
                   "/* The total plant input u_t of the sample just stepped (no-op without M). */",
                   f"void {lo}_plant_input({lo}_state *s, {word} u_t);",
                   *setd,
                   f"int {lo}_set_d({lo}_state *s, {word} d);",
                   "", f"#endif /* {up}_LOOP_H */", ""]


def _source_head(chain, p: Program, lo: str, *, title: str, warn) -> list[str]:
    """The first lines of ``<prefix>.c``: its comment, include, and the stages in words."""
    c = [f"/* {lo}.c -- {_comment(title)}, scheme {_comment(chain.scheme)}: tables of the",
         " * plug-in RC loop, generated by synth; do not edit.", *warn, " */",
         f'#include "{lo}.h"', ""]
    c += ["/* Stages in the harness's order M (rc_feedback), E (rc_input), L (rc):"]
    st = p.stages
    for k, (name, r) in enumerate(zip(p.names, p.realisations, strict=False)):
        kind = "filter" if st["kind"][k] == STAGE_FILTER else "loop"
        c.append(_comment(f" *   {k}: {name} {kind}, D = {st['delay'][k]}, {r.method}: "
                          f"{st['nb'][k]} taps{' (F(z,d))' if st['farrow'][k] >= 0 else ''}, "
                          f"{r.n_sections} sections, gain "
                          + ("schedule" if st["sched"][k] >= 0 else repr(float(st["gain"][k])))))
        c.append(" *      " + _comment(r.reason))
        if p.notes[k]:
            c.append(" *      " + _comment(p.notes[k]))
    return c + [" */"]


def _tables(p: Program, target, lo: str, up: str) -> list[str]:
    """The coefficient, section, F(z,d) and gain-schedule arrays of ``<prefix>.c``."""
    numeric = target.fmt.name
    w = f"synth_{SUFFIX[numeric]}_word"
    t = target.tables
    c = ["/* FIR taps of the fixed stages */"] + _array(w, f"{lo}_coef", t["coef"], numeric)
    c += ["/* biquad sections: b0 b1 b2 a1 a2 each (1 + a1 z^-1 + a2 z^-2 below) */"]
    c += _array(w, f"{lo}_sos", t["sos"], numeric, per_line=5)
    if target.fmt.kind == "float":
        c += ["/* F(z,d): B[n][k] of b_n(d) = sum_k B[n][k] d^k, row-major per block */"]
        c += _array(w, f"{lo}_farrow_g", t["farrow_g"], numeric)
    c += [f"/* F(z,d) taps at d = {up}_D (loaded by init"
          + ("; set_d re-evaluates by Horner) */" if target.fmt.kind == "float" else ") */")]
    c += _array(w, f"{lo}_taps0", t["taps"], numeric)
    c += ["/* gain schedules: knots (sample index) and values, numpy.interp semantics */"]
    if target.fmt.kind == "fixed":
        knots = t["knots"]
        c += ["/* (knots in 1/256 sample) */", f"static const long {lo}_knots["
              f"{max(knots.size, 1)}] = {{" + (", ".join(f"{int(k)}L" for k in knots) or "0L")
              + "};"]
    else:
        c += _array(w, f"{lo}_knots", t["knots"], numeric)
    c += _array(w, f"{lo}_knot_values", t["knot_values"], numeric)
    return c


def _descriptors(p: Program, target, lo: str, up: str) -> list[str]:
    """The stage, F(z,d) and schedule descriptors of ``<prefix>.c``."""
    s = SUFFIX[target.fmt.name]
    st = p.stages
    c = [f"static const synth_{s}_stage {lo}_stages[{up}_STAGES] = {{"]
    for k in range(p.n_stages):
        kind = f"SYNTH_{s.upper()}_{'FILTER' if st['kind'][k] == STAGE_FILTER else 'LOOP'}"
        q = (", " + ", ".join(str(int(v)) for v in target.q[k])
             if target.fmt.kind == "fixed" else "")
        c.append(f"    {{{kind}, {st['delay'][k]}, {st['nb'][k]}, {st['b_off'][k]}, "
                 f"{st['farrow'][k]}, {st['buf_off'][k]}, {st['buf_len'][k]}, {st['nsec'][k]}, "
                 f"{st['sec_off'][k]}, {st['st_off'][k]}, {st['sched'][k]}, "
                 f"{c_number(target.tables['gain'][k], target.fmt.name)}{q}}}"
                 + ("," if k + 1 < p.n_stages else ""))
    c += ["};"]
    fl = p.farrow or [{"g_off": 0, "rows": 0, "cols": 0, "tap_off": 0}]
    c += [f"static const synth_{s}_farrow {lo}_farrow[{len(fl)}] = {{"]
    c += [f"    {{{f['g_off']}, {f['rows']}, {f['cols']}, {f['tap_off']}}}"
          + ("," if j + 1 < len(fl) else "") for j, f in enumerate(fl)]
    c += ["};"]
    sl = list(zip(p.sched_off.tolist(), p.sched_cnt.tolist(), strict=False)) or [(0, 0)]
    c += [f"static const synth_{s}_schedule {lo}_sched[{len(sl)}] = {{"]
    c += [f"    {{{o}, {n}}}" + ("," if j + 1 < len(sl) else "") for j, (o, n) in enumerate(sl)]
    return c + ["};"]


def _functions(p: Program, target, lo: str, up: str) -> list[str]:
    """The design descriptor and the four functions of ``<prefix>.c``."""
    s = SUFFIX[target.fmt.name]
    w = f"synth_{s}_word"
    fixed = target.fmt.kind == "fixed"
    n_far = 0 if fixed else len(p.farrow)
    setd = (["    (void)s;", "    (void)d;", "    return -1;"] if fixed else
            [f"    if ({lo}_design.n_farrow == 0) return -1;",
             f"    synth_rc_{s}_set_d(&{lo}_design, &s->w, d);", "    return 0;"])
    return [f"static const synth_{s}_design {lo}_design = {{",
            f"    {p.n_stages}, {p.n_m}, {p.n_e}, {lo}_stages, {lo}_coef, {lo}_sos,",
            f"    {n_far}, {lo}_farrow, {'0' if fixed else lo + '_farrow_g'},",
            f"    {p.sched_off.size}, {lo}_sched, {lo}_knots, {lo}_knot_values, {p.k_end}L,",
            f"    {up}_BUF_LEN, {up}_ST_LEN, {up}_TAPS_LEN",
            "};", "",
            f"void {lo}_init({lo}_state *s)",
            "{",
            "    synth_" + s + "_index i;",
            "    s->w.buf = s->buf;",
            "    s->w.st = s->st;",
            "    s->w.taps = s->taps;",
            "    s->w.head = s->head;",
            f"    synth_rc_{s}_reset(&{lo}_design, &s->w);",
            f"    for (i = 0; i < {up}_TAPS_LEN; ++i) s->taps[i] = {lo}_taps0[i];",
            "}", "",
            f"{w} {lo}_step({lo}_state *s, {w} e)",
            "{",
            f"    return synth_rc_{s}_step(&{lo}_design, &s->w, e);",
            "}", "",
            f"void {lo}_plant_input({lo}_state *s, {w} u_t)",
            "{",
            f"    synth_rc_{s}_plant_input(&{lo}_design, &s->w, u_t);",
            "}", "",
            f"int {lo}_set_d({lo}_state *s, {w} d)",
            "{", *setd, "}", ""]
