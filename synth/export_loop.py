"""The plug-in RC loop of a stored design as C: one generic engine plus per-design tables.

``synth export --format c-loop --out DIR`` writes four files:

* ``synth_rc.h`` / ``synth_rc.c`` -- the generic engine (the same text for every design):
  the stage chains ``M``, ``E``, ``L`` of :class:`~synth.harness.PluginLoop` run sample by
  sample exactly as :func:`synth.harness.simulate` runs them (ring buffers of ``D + n_b``
  samples, IIR ``b/a`` in powers of ``z^-1``, ``filter`` and ``loop`` stages, constant gains
  or piecewise-linear schedules such as MRC's ``beta``, and ``F(z,d)`` stages whose taps
  ``b_n(d) = sum_k B[n][k] d^k`` are re-evaluated when ``d`` is set at run time);
* ``<prefix>.h`` / ``<prefix>.c`` -- the design: its stage table, coefficients, buffer
  sizes as macros, a state struct and ``<prefix>_init`` / ``_step`` / ``_plant_input`` /
  ``_set_d``.

No allocation (every buffer is a fixed-size member of the state struct), C99 and the C
standard library only (not even ``<math.h>``), ``double`` by default and ``float`` with
``-DSYNTH_FLOAT``.

A task exposes its loops through an optional ``rc_chains(design_dict, *, scan_hz=None,
n=None)`` returning ``{scheme: RCChain}`` (first entry: the default scheme); the chain is
the very :class:`~synth.harness.PluginLoop` the task simulates, so the generated C can be
checked against :func:`~synth.harness.simulate` sample by sample (tests/test_export_c.py).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .harness import PluginLoop

__all__ = ["RCChain", "CHAINS", "c_identifier", "farrow_convolve", "pack", "render_loop",
           "ENGINE_FILES", "loop_chains"]

#: The chains of a :class:`~synth.harness.PluginLoop`, in the order the harness runs them.
CHAINS = ("rc_feedback", "rc_input", "rc")
_FILTER, _LOOP = 0, 1


def c_identifier(name: str) -> str:
    """A C identifier from a design or scheme name: lower case, ``[a-z0-9_]``.

    Examples
    --------
    >>> c_identifier("seed000 fractional-RC")
    'seed000_fractional_rc'
    >>> c_identifier("FIRinv+F(z,d), kc = 0.25")
    'firinv_f_z_d_kc_0_25'
    >>> c_identifier("001 MRC")
    's_001_mrc'
    """
    s = re.sub(r"[^a-z0-9]+", "_", str(name).lower()).strip("_")
    if not s:
        raise ValueError(f"name {name!r}: no letter or digit to derive a C identifier from")
    return "s_" + s if s[0].isdigit() else s


def farrow_convolve(G, b) -> np.ndarray:
    """``B`` with ``sum_k B[:, k] d^k = conv(sum_k G[:, k] d^k, b)``: F(z,d) times a fixed FIR.

    Examples
    --------
    >>> farrow_convolve([[0.0, 1.0], [1.0, -1.0]], [1.0, 1.0]).tolist()
    [[0.0, 1.0], [1.0, 0.0], [1.0, -1.0]]
    """
    G = np.atleast_2d(np.asarray(G, dtype=float))
    b = np.asarray(b, dtype=float)
    return np.column_stack([np.convolve(G[:, k], b) for k in range(G.shape[1])])


@dataclass(frozen=True)
class RCChain:
    """One scheme's RC path at one scan frequency, as a task hands it to the exporter.

    Attributes
    ----------
    scheme : str
        The scheme's name (``FDFRC``, ``MRC``, a compose ``[[scheme]]`` name, ...).
    loop : synth.harness.PluginLoop
        The loop the task simulates (its gain schedules over ``n`` samples when asked).
    scan_hz : float
        The scan frequency the delays belong to.
    n_tilde : int
        ``N~``, the integer part of the period in samples.
    d : float or None
        The fractional delay (None when the scheme has none).
    m : int or None
        The phase lead of the learning filter.
    farrow : mapping
        ``{(chain, index): B}`` for stages whose numerator is ``b_n(d) = sum_k B[n][k] d^k``
        (``chain`` one of :data:`CHAINS`); the C engine re-evaluates it when ``d`` is set.
    schedules : mapping
        ``{(chain, index): (knots, values)}``: the stage's gain is
        ``numpy.interp(k, knots, values)`` at sample ``k`` (held outside the knots).
    notes : mapping
        ``{(chain, index): text}``: what the stage is and the paper equation it implements.
    equation : str
        The scheme's RC path as a formula with its source.
    """

    scheme: str
    loop: PluginLoop
    scan_hz: float
    n_tilde: int
    d: float | None
    m: int | None
    farrow: Mapping = field(default_factory=dict)
    schedules: Mapping = field(default_factory=dict)
    notes: Mapping = field(default_factory=dict)
    equation: str = ""

    @property
    def inject(self) -> str:
        return self.loop.inject

    def stages(self):
        """``[(chain, index, Stage)]`` in the harness's order ``M, E, L``."""
        out = []
        lp = self.loop
        chains = {"rc_feedback": lp.rc_feedback or (), "rc_input": lp.rc_input, "rc": lp.rc}
        for ch in CHAINS:
            out += [(ch, i, s) for i, s in enumerate(chains[ch])]
        return out


def loop_chains(task, design_dict: dict, *, scan_hz: float | None = None,
                n: int | None = None) -> dict[str, RCChain]:
    """``task.rc_chains(design_dict, ...)``, or a ValueError naming what is missing.

    Raises
    ------
    ValueError
        The task has no ``rc_chains`` (it designs no plug-in RC loop), or it returns none.
    """
    fn = getattr(task, "rc_chains", None)
    if fn is None:
        raise ValueError(f"task {task.TASK!r} has no RC loop to export as C (no rc_chains); "
                         "its coefficient tables are in --format c")
    chains = fn(design_dict, scan_hz=scan_hz, n=n)
    if not chains:
        raise ValueError(f"task {task.TASK!r}: the design has no complete scheme to export "
                         "(every scheme's solve failed)")
    return chains


@dataclass
class Packed:
    """The flat tables of one chain (what ``<prefix>.c`` holds)."""

    n_m: int
    n_e: int
    stages: list  # dicts: kind, delay, nb, na, b_off, a_off, buf_off, buf_len, vh_off, ...
    coef: np.ndarray
    farrow_g: np.ndarray
    farrow: list  # dicts: g_off, rows, cols, tap_off
    taps0: np.ndarray  # the Farrow stages' b at the chain's d, the harness's own numbers
    knots: np.ndarray
    knot_values: np.ndarray
    schedules: list  # dicts: off, count
    buf_len: int
    vh_len: int
    taps_len: int
    k_end: int


def pack(chain: RCChain) -> Packed:
    """The chain's stages as the flat tables of the C engine (checked against the stages).

    Raises
    ------
    ValueError
        An empty RC path ``L``; a Farrow matrix or gain schedule that does not reproduce the
        harness stage it stands for (the message names the stage); a schedule without knots.
    """
    stages = chain.stages()
    if not chain.loop.has_rc:
        raise ValueError(f"scheme {chain.scheme!r}: the loop has no RC path L to export")
    loop = chain.loop
    n_m = len(loop.rc_feedback or ())
    n_e = len(loop.rc_input)
    for key in list(chain.farrow) + list(chain.schedules):
        if key not in {(c, i) for c, i, _ in stages}:
            raise ValueError(f"scheme {chain.scheme!r}: farrow/schedules name stage {key}, "
                             "which the loop does not have")
    rows, coef, fg, fl, kn, kv, sl, t0 = [], [], [], [], [], [], [], []
    c_pos = buf_pos = vh_pos = tap_pos = g_pos = k_pos = 0
    k_end = 0
    for ch, i, s in stages:
        where = f"scheme {chain.scheme!r} stage {ch}[{i}]"
        row = {"kind": _FILTER if s.kind == "filter" else _LOOP, "delay": s.delay,
               "nb": s.b.size, "na": s.a.size, "chain": ch, "index": i,
               "note": chain.notes.get((ch, i), "")}
        fb = chain.farrow.get((ch, i))
        if fb is not None:
            B = np.atleast_2d(np.asarray(fb, dtype=float))
            if chain.d is None:
                raise ValueError(f"{where}: a Farrow stage needs the scheme's d")
            b_at_d = B @ (float(chain.d) ** np.arange(B.shape[1]))
            if B.shape[0] != s.b.size or not np.allclose(b_at_d, s.b, rtol=1e-10,
                                                         atol=1e-13 * np.max(np.abs(s.b))):
                raise ValueError(f"{where}: farrow matrix B ({B.shape[0]} taps) does not give "
                                 f"the stage's numerator b ({s.b.size} taps) at d = {chain.d}")
            row.update(farrow=len(fl), b_off=tap_pos)
            fl.append({"g_off": g_pos, "rows": B.shape[0], "cols": B.shape[1],
                       "tap_off": tap_pos})
            fg.append(B.ravel())
            t0.append(s.b)
            g_pos += B.size
            tap_pos += B.shape[0]
        else:
            row.update(farrow=-1, b_off=c_pos)
            coef.append(s.b)
            c_pos += s.b.size
        row["a_off"] = c_pos
        coef.append(s.a)
        c_pos += s.a.size
        row.update(buf_off=buf_pos, buf_len=s.delay + s.b.size, vh_off=vh_pos)
        buf_pos += s.delay + s.b.size
        vh_pos += max(s.a.size - 1, 0)
        sc = chain.schedules.get((ch, i))
        if sc is not None:
            x, y = (np.asarray(v, dtype=float).ravel() for v in sc)
            if x.size == 0 or x.shape != y.shape or np.any(np.diff(x) < 0):
                raise ValueError(f"{where}: schedule: expected non-decreasing knots and as "
                                 f"many values, got {x.size} knots and {y.size} values")
            if s.is_scheduled:
                ref = np.interp(np.arange(s.gain.size, dtype=float), x, y)
                if not np.allclose(ref, s.gain, rtol=0, atol=1e-12 * max(1, np.abs(y).max())):
                    raise ValueError(f"{where}: schedule (knots {x.tolist()}, values "
                                     f"{y.tolist()}) does not reproduce the stage's gain")
            elif abs(y[-1] - s.gain) > 1e-12 * max(1.0, abs(s.gain)):
                raise ValueError(f"{where}: schedule ends at {y[-1]}, the stage's gain is "
                                 f"{s.gain}")
            row.update(sched=len(sl), gain=float(y[-1]))
            sl.append({"off": k_pos, "count": x.size})
            kn.append(x)
            kv.append(y)
            k_pos += x.size
            k_end = max(k_end, int(np.ceil(x[-1])))
        elif s.is_scheduled:
            raise ValueError(f"{where}: the gain is a per-sample schedule; the task must give "
                             "its knots (RCChain.schedules)")
        else:
            row.update(sched=-1, gain=float(s.gain))
        rows.append(row)
    if n_m and (stages[0][2].kind != "filter" or stages[0][2].delay < 1):
        raise ValueError(f"scheme {chain.scheme!r} stage rc_feedback[0]: expected a filter "
                         "with D >= 1")

    def cat(parts):
        return np.concatenate(parts) if parts else np.zeros(0)

    return Packed(n_m=n_m, n_e=n_e, stages=rows, coef=cat(coef), farrow_g=cat(fg), farrow=fl,
                  taps0=cat(t0), knots=cat(kn), knot_values=cat(kv), schedules=sl, buf_len=buf_pos,
                  vh_len=vh_pos, taps_len=tap_pos, k_end=k_end)


# --------------------------------------------------------------------------------------------
# C text
# --------------------------------------------------------------------------------------------


def _num(x: float) -> str:
    x = float(x)
    if not np.isfinite(x):
        raise ValueError(f"coefficient {x!r}: expected a finite number")
    return repr(x)


def _array(ctype: str, name: str, values, per_line: int = 4) -> list[str]:
    vals = [_num(v) for v in values] or ["0.0"]  # C has no empty arrays
    lines = [f"static const {ctype} {name}[{len(vals)}] = {{"]
    for j in range(0, len(vals), per_line):
        lines.append("    " + ", ".join(vals[j:j + per_line])
                     + ("," if j + per_line < len(vals) else ""))
    lines.append("};")
    return lines


def _comment(text: str) -> str:
    return text.replace("*/", "* /")


def _define_real(name: str, x) -> str:
    return f"#define {name} {_num(x)}"


ENGINE_H = r"""/* synth_rc.h -- generic plug-in repetitive-control engine, generated by synth.
 *
 * Runs the stage chains of a synth PluginLoop one sample per call, exactly as the
 * harness (synth.harness.simulate) runs them: the feedback chain M on the plant input,
 * the chain E on the error, the RC path L on E e + M u_t.  A stage is
 *   filter: y(k) = g(k) [z^-D b(z)/a(z) x](k)
 *   loop:   y(k) = x(k) + g(k) [z^-D b(z)/a(z) y](k),  D >= 1
 * with b, a in powers of z^-1 and a[0] = 1; b may be F(z,d): b_n(d) = sum_k B[n][k] d^k.
 * C99, no allocation, no library call.  -DSYNTH_FLOAT computes in float.
 * Do not edit: regenerate with `synth export --format c-loop`.
 */
#ifndef SYNTH_RC_H
#define SYNTH_RC_H

#ifdef SYNTH_FLOAT
typedef float synth_real;
#else
typedef double synth_real;
#endif
typedef long synth_rc_index;

#define SYNTH_RC_FILTER 0
#define SYNTH_RC_LOOP 1

typedef struct {
    int kind;                 /* SYNTH_RC_FILTER or SYNTH_RC_LOOP */
    synth_rc_index delay;     /* D (samples) */
    int nb, na;               /* lengths of b and a */
    synth_rc_index b_off;     /* b: coef[b_off], or taps[b_off] of a Farrow stage */
    synth_rc_index a_off;     /* a: coef[a_off] (a[0] = 1) */
    synth_rc_index buf_off;   /* ring buffer of D + nb samples */
    synth_rc_index buf_len;
    synth_rc_index vh_off;    /* na - 1 past outputs of z^-D b/a */
    int farrow;               /* -1, or the Farrow block that gives b(d) */
    int sched;                /* -1: constant gain; else the gain schedule */
    synth_real gain;          /* the constant (or final) gain */
} synth_rc_stage;

typedef struct {
    synth_rc_index g_off;     /* B: rows x cols, row-major, in farrow_g */
    int rows, cols;
    synth_rc_index tap_off;   /* where b(d) goes in the work's taps */
} synth_rc_farrow;

typedef struct {
    synth_rc_index off;       /* knots and knot values */
    int count;
} synth_rc_schedule;

typedef struct {
    int n_stages, n_m, n_e;   /* stages: M (n_m), then E (n_e), then L */
    const synth_rc_stage *stages;
    const synth_real *coef;
    int n_farrow;
    const synth_rc_farrow *farrow;
    const synth_real *farrow_g;
    int n_sched;
    const synth_rc_schedule *sched;
    const synth_real *knots;        /* sample index of each knot */
    const synth_real *knot_values;
    long k_end;                     /* the sample counter stops at the last knot */
    synth_rc_index buf_len, vh_len, taps_len;
} synth_rc_design;

typedef struct {
    synth_real *buf, *vh, *taps, *past;
    synth_rc_index *head;
    long k;                   /* samples since reset (saturates at k_end) */
    synth_real d;             /* the fractional delay of the Farrow stages */
} synth_rc_work;

/* Zero every buffer and the sample counter (keeps d and the Farrow taps). */
void synth_rc_reset(const synth_rc_design *g, synth_rc_work *w);
/* Set d and evaluate b_n(d) = sum_k B[n][k] d^k (Horner) for every Farrow stage. */
void synth_rc_set_d(const synth_rc_design *g, synth_rc_work *w, synth_real d);
/* One sample: the measured error e(k) in, the RC correction u_rc(k) out. */
synth_real synth_rc_step(const synth_rc_design *g, synth_rc_work *w, synth_real e);
/* Schemes with a chain M (n_m > 0): the total plant input u_t(k) of the sample just
 * stepped, u_t = u + u_rc at plant-input injection; call after synth_rc_step. */
void synth_rc_plant_input(const synth_rc_design *g, synth_rc_work *w, synth_real u_t);

#endif /* SYNTH_RC_H */
"""

ENGINE_C = r"""/* synth_rc.c -- generic plug-in repetitive-control engine, generated by synth.
 * The order of operations is that of synth.harness.simulate's kernel; see synth_rc.h.
 * Do not edit: regenerate with `synth export --format c-loop`.
 */
#include "synth_rc.h"

void synth_rc_reset(const synth_rc_design *g, synth_rc_work *w)
{
    synth_rc_index i;
    int s;
    for (i = 0; i < g->buf_len; ++i) w->buf[i] = (synth_real)0;
    for (i = 0; i < g->vh_len; ++i) w->vh[i] = (synth_real)0;
    for (s = 0; s < g->n_stages; ++s) {
        w->head[s] = 0;
        w->past[s] = (synth_real)0;
    }
    w->k = 0;
}

void synth_rc_set_d(const synth_rc_design *g, synth_rc_work *w, synth_real d)
{
    int f, n, j;
    w->d = d;
    for (f = 0; f < g->n_farrow; ++f) {
        const synth_rc_farrow *fa = &g->farrow[f];
        for (n = 0; n < fa->rows; ++n) {
            const synth_real *row = g->farrow_g + fa->g_off + (synth_rc_index)n * fa->cols;
            synth_real acc = row[fa->cols - 1];
            for (j = fa->cols - 2; j >= 0; --j) acc = acc * d + row[j];
            w->taps[fa->tap_off + n] = acc;
        }
    }
}

static synth_real synth_rc_gain(const synth_rc_design *g, const synth_rc_stage *st, long k)
{
    const synth_rc_schedule *sc;
    const synth_real *x, *y;
    synth_real xk;
    int j;
    if (st->sched < 0) return st->gain;
    sc = &g->sched[st->sched];
    x = g->knots + sc->off;
    y = g->knot_values + sc->off;
    xk = (synth_real)k;
    if (xk <= x[0]) return y[0];
    for (j = 1; j < sc->count; ++j)
        if (xk < x[j])
            return (y[j] - y[j - 1]) / (x[j] - x[j - 1]) * (xk - x[j - 1]) + y[j - 1];
    return y[sc->count - 1];
}

synth_real synth_rc_step(const synth_rc_design *g, synth_rc_work *w, synth_real e)
{
    const int ns = g->n_stages;
    const int start_l = g->n_m + g->n_e;
    synth_real val = (synth_real)0, m = (synth_real)0;
    int s;
    /* pass 1: what every stage owes to its past (ring buffers and past outputs only) */
    for (s = 0; s < ns; ++s) {
        const synth_rc_stage *st = &g->stages[s];
        const synth_real *b = (st->farrow >= 0 ? w->taps : g->coef) + st->b_off;
        const synth_real *buf = w->buf + st->buf_off;
        const synth_rc_index ln = st->buf_len;
        const int i0 = st->delay == 0 ? 1 : 0;  /* the lag-0 tap waits for pass 2 */
        synth_rc_index idx = w->head[s] - st->delay - i0;
        synth_real acc = (synth_real)0;
        int i;
        if (idx < 0) idx += ln;
        for (i = i0; i < st->nb; ++i) {
            acc += b[i] * buf[idx];
            if (--idx < 0) idx += ln;
        }
        if (st->na > 1) {
            const synth_real *a = g->coef + st->a_off;
            const synth_real *vh = w->vh + st->vh_off;
            int j;
            for (j = 1; j < st->na; ++j) acc -= a[j] * vh[j - 1];
        }
        w->past[s] = acc;
    }
    /* pass 2: along the chains, M (input u_t, written by synth_rc_plant_input), E, L */
    for (s = 0; s < ns; ++s) {
        const synth_rc_stage *st = &g->stages[s];
        synth_real *buf = w->buf + st->buf_off;
        const synth_rc_index h = w->head[s];
        synth_real acc = w->past[s], out, gain;
        if (s == g->n_m) {
            m = val;
            val = e;
        }
        if (s == start_l) val = val + m;
        if (st->kind == SYNTH_RC_FILTER) {
            if (st->delay == 0)
                acc += ((st->farrow >= 0 ? w->taps : g->coef) + st->b_off)[0] * val;
            if (s != 0 || g->n_m == 0) buf[h] = val;
            out = acc;
        } else {
            out = val;  /* loop: y = x + g v, v from the past only (D >= 1) */
        }
        gain = synth_rc_gain(g, st, w->k);
        if (st->kind == SYNTH_RC_FILTER) {
            val = gain * out;
        } else {
            val = out + gain * acc;
            buf[h] = val;
        }
        if (st->na > 1) {
            synth_real *vh = w->vh + st->vh_off;
            int j;
            for (j = st->na - 2; j > 0; --j) vh[j] = vh[j - 1];
            vh[0] = acc;
        }
    }
    if (g->n_m > 0) w->buf[g->stages[0].buf_off + w->head[0]] = (synth_real)0;
    for (s = 0; s < ns; ++s) {
        synth_rc_index hs = w->head[s] + 1;
        if (hs == g->stages[s].buf_len) hs = 0;
        w->head[s] = hs;
    }
    if (w->k < g->k_end) ++w->k;
    return val;
}

void synth_rc_plant_input(const synth_rc_design *g, synth_rc_work *w, synth_real u_t)
{
    synth_rc_index idx;
    if (g->n_m <= 0) return;
    idx = w->head[0] - 1;
    if (idx < 0) idx += g->stages[0].buf_len;
    w->buf[g->stages[0].buf_off + idx] = u_t;
}
"""

#: The engine's files, written beside every design's pair.
ENGINE_FILES = {"synth_rc.h": ENGINE_H, "synth_rc.c": ENGINE_C}


def render_loop(chain: RCChain, prefix: str, *, title: str, fs_hz: float) -> dict[str, str]:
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

    Raises
    ------
    ValueError
        ``prefix`` is not a C identifier; see also :func:`pack`.
    """
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", prefix or ""):
        raise ValueError(f"prefix: expected a C identifier, got {prefix!r}")
    p = pack(chain)
    lo, up = prefix, prefix.upper()
    ns = len(p.stages)
    inject_ref = chain.inject == "reference"
    d = 0.0 if chain.d is None else float(chain.d)
    head = [f"/* {lo}.h -- {_comment(title)}, scheme {_comment(chain.scheme)}: the plug-in RC",
            " * loop, generated by synth; do not edit.",
            f" * {_comment(chain.equation)}" if chain.equation else " *",
            f" * u_rc is added to the {'reference' if inject_ref else 'plant input'}"
            f" ({chain.inject} injection).",
            " * Per sample: u_rc = " + lo + "_step(&s, e)" + (
                f"; then {lo}_plant_input(&s, u_t) with u_t = u + u_rc." if p.n_m else "."),
            " */"]
    # guard <PREFIX>_LOOP_H: the coefficient header of the same prefix (--format c) is <PREFIX>_H
    h = head + [f"#ifndef {up}_LOOP_H", f"#define {up}_LOOP_H", "", '#include "synth_rc.h"', "",
                _define_real(f"{up}_FS_HZ", fs_hz),
                _define_real(f"{up}_SCAN_HZ", chain.scan_hz),
                f"#define {up}_N_TILDE {int(chain.n_tilde)}",
                _define_real(f"{up}_D", d) + ("" if chain.d is not None
                                              else "  /* the scheme has no fractional delay */"),
                f"#define {up}_M {int(chain.m or 0)}",
                f'#define {up}_SCHEME "{_c_string(chain.scheme)}"',
                f"#define {up}_INJECT_REFERENCE {int(inject_ref)}",
                f"#define {up}_USES_PLANT_INPUT {int(p.n_m > 0)}",
                f"#define {up}_HAS_FARROW {int(bool(p.farrow))}",
                f"#define {up}_HAS_SCHEDULE {int(bool(p.schedules))}",
                f"#define {up}_STAGES {ns}",
                f"#define {up}_BUF_LEN {max(p.buf_len, 1)}",
                f"#define {up}_VH_LEN {max(p.vh_len, 1)}",
                f"#define {up}_TAPS_LEN {max(p.taps_len, 1)}",
                "",
                "typedef struct {",
                f"    synth_real buf[{up}_BUF_LEN];",
                f"    synth_real vh[{up}_VH_LEN];",
                f"    synth_real taps[{up}_TAPS_LEN];",
                f"    synth_real past[{up}_STAGES];",
                f"    synth_rc_index head[{up}_STAGES];",
                "    synth_rc_work w;",
                f"}} {lo}_state;",
                "",
                f"/* Zero the state; F(z,d) at d = {up}_D. */",
                f"void {lo}_init({lo}_state *s);",
                "/* One sample: measured error e in, RC correction u_rc out. */",
                f"synth_real {lo}_step({lo}_state *s, synth_real e);",
                "/* The total plant input u_t of the sample just stepped (no-op without M). */",
                f"void {lo}_plant_input({lo}_state *s, synth_real u_t);",
                "/* Set the fractional delay of F(z,d) at run time (designed for 0 <= d < 1);",
                " * returns 0, or -1 when the scheme has no F(z,d). */",
                f"int {lo}_set_d({lo}_state *s, synth_real d);",
                "", f"#endif /* {up}_LOOP_H */", ""]
    c = [f"/* {lo}.c -- {_comment(title)}, scheme {_comment(chain.scheme)}: tables of the",
         " * plug-in RC loop, generated by synth; do not edit. */",
         f'#include "{lo}.h"', ""]
    c += ["/* Stages in the harness's order M (rc_feedback), E (rc_input), L (rc):"]
    for k, r in enumerate(p.stages):
        kind = "filter" if r["kind"] == _FILTER else "loop"
        what = (f" *   {k}: {r['chain']}[{r['index']}] {kind}, D = {r['delay']}, "
                f"{r['nb']} b taps{' (F(z,d))' if r['farrow'] >= 0 else ''}, {r['na']} a, gain "
                + ("schedule" if r["sched"] >= 0 else repr(r["gain"])))
        c.append(_comment(what))
        if r["note"]:
            c.append(" *      " + _comment(r["note"]))
    c += [" */"]
    c += _array("synth_real", f"{lo}_coef", p.coef)
    c += ["/* F(z,d): B[n][k] of b_n(d) = sum_k B[n][k] d^k, row-major per block */"]
    c += _array("synth_real", f"{lo}_farrow_g", p.farrow_g)
    c += [f"/* F(z,d) taps at d = {up}_D as the harness computes them (loaded by init; "
          "set_d re-evaluates by Horner) */"]
    c += _array("synth_real", f"{lo}_taps0", p.taps0)
    c += ["/* gain schedules: knots (sample index) and values, numpy.interp semantics */"]
    c += _array("synth_real", f"{lo}_knots", p.knots)
    c += _array("synth_real", f"{lo}_knot_values", p.knot_values)
    c += [f"static const synth_rc_stage {lo}_stages[{up}_STAGES] = {{"]
    for k, r in enumerate(p.stages):
        c.append(f"    {{{'SYNTH_RC_FILTER' if r['kind'] == _FILTER else 'SYNTH_RC_LOOP'}, "
                 f"{r['delay']}, {r['nb']}, {r['na']}, {r['b_off']}, {r['a_off']}, "
                 f"{r['buf_off']}, {r['buf_len']}, {r['vh_off']}, {r['farrow']}, {r['sched']}, "
                 f"{_num(r['gain'])}}}" + ("," if k + 1 < ns else ""))
    c += ["};"]
    fl = p.farrow or [{"g_off": 0, "rows": 0, "cols": 0, "tap_off": 0}]
    c += [f"static const synth_rc_farrow {lo}_farrow[{len(fl)}] = {{"]
    c += [f"    {{{f['g_off']}, {f['rows']}, {f['cols']}, {f['tap_off']}}}"
          + ("," if j + 1 < len(fl) else "") for j, f in enumerate(fl)]
    c += ["};"]
    sl = p.schedules or [{"off": 0, "count": 0}]
    c += [f"static const synth_rc_schedule {lo}_sched[{len(sl)}] = {{"]
    c += [f"    {{{x['off']}, {x['count']}}}" + ("," if j + 1 < len(sl) else "")
          for j, x in enumerate(sl)]
    c += ["};"]
    c += [f"static const synth_rc_design {lo}_design = {{",
          f"    {ns}, {p.n_m}, {p.n_e}, {lo}_stages, {lo}_coef,",
          f"    {len(p.farrow)}, {lo}_farrow, {lo}_farrow_g,",
          f"    {len(p.schedules)}, {lo}_sched, {lo}_knots, {lo}_knot_values, {p.k_end}L,",
          f"    {up}_BUF_LEN, {up}_VH_LEN, {up}_TAPS_LEN",
          "};", "",
          f"void {lo}_init({lo}_state *s)",
          "{",
          "    synth_rc_index i;",
          "    s->w.buf = s->buf;",
          "    s->w.vh = s->vh;",
          "    s->w.taps = s->taps;",
          "    s->w.past = s->past;",
          "    s->w.head = s->head;",
          f"    synth_rc_reset(&{lo}_design, &s->w);",
          f"    for (i = 0; i < {up}_TAPS_LEN; ++i) s->taps[i] = {lo}_taps0[i];",
          f"    s->w.d = (synth_real){up}_D;",
          "}", "",
          f"synth_real {lo}_step({lo}_state *s, synth_real e)",
          "{",
          f"    return synth_rc_step(&{lo}_design, &s->w, e);",
          "}", "",
          f"void {lo}_plant_input({lo}_state *s, synth_real u_t)",
          "{",
          f"    synth_rc_plant_input(&{lo}_design, &s->w, u_t);",
          "}", "",
          f"int {lo}_set_d({lo}_state *s, synth_real d)",
          "{",
          f"    if ({lo}_design.n_farrow == 0) return -1;",
          f"    synth_rc_set_d(&{lo}_design, &s->w, d);",
          "    return 0;",
          "}", ""]
    return {**ENGINE_FILES, f"{lo}.h": "\n".join(h), f"{lo}.c": "\n".join(c)}


def _c_string(s: str) -> str:
    return str(s).replace("\\", "\\\\").replace('"', '\\"')


def scheme_summaries(chains: Mapping[str, RCChain]) -> list[dict]:
    """``[{scheme, scan_hz, n_tilde, d, m, inject}]`` of ``chains`` (the header's macros)."""
    return [{"scheme": c.scheme, "scan_hz": c.scan_hz, "n_tilde": c.n_tilde, "d": c.d,
             "m": c.m, "inject": c.inject} for c in chains.values()]


def export_files(task, design_dict: dict, *, scheme: str | None = None,
                 scan_hz: float | None = None, prefix: str | None = None) -> dict[str, str]:
    """The C files of one scheme of a stored design (``synth export --format c-loop``).

    Parameters
    ----------
    task : module
        The design's task (:func:`synth.tasks.get_task`).
    design_dict : dict
    scheme : str, optional
        Default: the task's first scheme (FDFRC, MRC, the first ``[[scheme]]``, ...).
    scan_hz : float, optional
        Default: the task's first evaluation scan.
    prefix : str, optional
        Default: :func:`c_identifier` of ``<design name>_<scheme>``.

    Raises
    ------
    ValueError
        The task has no RC loop, an unknown scheme (the message lists the known ones), a
        bad prefix.
    """
    chains = loop_chains(task, design_dict, scan_hz=scan_hz)
    name = next(iter(chains)) if scheme is None else scheme
    if name not in chains:
        raise ValueError(f"scheme: expected one of {', '.join(map(repr, chains))}, got "
                         f"{scheme!r}")
    ch = chains[name]
    title = design_dict["problem"]["name"]
    pre = c_identifier(f"{title}_{name}") if prefix is None else prefix
    return render_loop(ch, pre, title=title, fs_hz=ch.loop.fs_hz)
