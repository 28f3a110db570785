"""The exported C engine's arithmetic, emulated: the same operations in the same order.

:func:`run_float` runs a :class:`~synth.export.program.Program` in ``float64`` or ``float32``
(numba, no fast-math: IEEE operations one by one, as the C compiled with ``-std=c99``, which
forbids contracting ``a*b + c`` into one fused operation); :func:`run_fixed` in the integer
arithmetic of the ``q31``/``q15`` engines (64-bit accumulators, round half up, saturation),
bit-true.  Where a C compiler is present the generated C itself is run
(:mod:`synth.export.verify`); the emulation is what a machine without one runs, and the
suite holds the two equal.

Both kernels take ``e`` (the measured error) and ``u_t`` (the plant input, read by the chain
``M`` one sample late) and return ``u_rc``.  :func:`run_float` can also add a unit impulse at
one point of the loop (a stage's FIR output, a section's output, a stage's output) at sample
0, for the roundoff bound of :mod:`synth.export.fidelity`, and record the peak magnitude of
the terms summed at each point.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["run_float", "run_fixed", "points"]

_FILTER = 0


@njit(cache=True)
def _advance(buf, head, si, n_m, u_t):
    """After a sample: the plant input into the chain M's ring buffer (what
    ``plant_input`` writes), then every ring buffer's head one place on."""
    if n_m > 0:
        buf[si[0, 5] + head[0]] = u_t
    for s in range(si.shape[0]):
        hs = head[s] + 1
        if hs == si[s, 6]:
            hs = 0
        head[s] = hs


@njit(cache=True)
def _gain_float(sched, off, cnt, knots, kv, gain, kx, k):
    if sched < 0:
        return gain
    x0 = knots[off]
    if kx[k] <= x0:
        return kv[off]
    for j in range(1, cnt):
        if kx[k] < knots[off + j]:
            return ((kv[off + j] - kv[off + j - 1]) / (knots[off + j] - knots[off + j - 1])
                    * (kx[k] - knots[off + j - 1]) + kv[off + j - 1])
    return kv[off + cnt - 1]


@njit(cache=True)
def _float_kernel(si, gain, coef, taps, sos, s_off, s_cnt, knots, kv, kx, k_end, n_m, n_e,
                  buf_len, st_len, e, ut, inj, peaks, unit):
    """``si`` rows: kind, delay, nb, b_off, farrow, buf_off, buf_len, nsec, sec_off, st_off,
    sched.  ``inj = (stage, point)``: point -1 the FIR output, j >= 0 section j, -2 the
    stage's output; stage -1: none.  ``peaks[stage, point, 0]``: the largest sum of the
    magnitudes of the terms rounded at a point (column 0 the FIR, 1 the gain, 2 + j section j),
    ``peaks[stage, point, 1]``: the largest magnitude of its signal (column 0: the stage's
    input and FIR output), recorded when ``peaks.size > 0``."""
    ns = si.shape[0]
    one = unit[0]
    zero = one - one
    buf = np.zeros(buf_len, e.dtype)
    st = np.zeros(max(st_len, 1), e.dtype)
    head = np.zeros(ns, np.int64)
    out = np.empty(e.size, e.dtype)
    track = peaks.size > 0
    k = 0
    for t in range(e.size):
        val = zero
        m = zero
        for s in range(ns):
            kind, delay, nb, b_off, far, bo, ln, nsec, sec, sto, sch = si[s]
            if s == n_m:
                m = val
                val = e[t]
            if s == n_m + n_e:
                val = val + m
            h = head[s]
            if kind == _FILTER and not (s == 0 and n_m > 0):
                buf[bo + h] = val
            idx = h - delay
            if idx < 0:
                idx += ln
            acc = zero
            mag = zero
            for i in range(nb):
                bi = taps[b_off + i] if far >= 0 else coef[b_off + i]
                acc += bi * buf[bo + idx]
                if track:
                    mag += abs(bi * buf[bo + idx])
                idx -= 1
                if idx < 0:
                    idx += ln
            if inj[0] == s and inj[1] == -1 and t == 0:
                acc += one
            if track:
                peaks[s, 0, 0] = max(peaks[s, 0, 0], mag)
                peaks[s, 0, 1] = max(peaks[s, 0, 1], abs(acc), abs(val))
            w = acc
            for j in range(nsec):
                c = sec + 5 * j
                q = sto + 2 * j
                y = sos[c] * w + st[q]
                if inj[0] == s and inj[1] == j and t == 0:
                    y += one
                if track:
                    mag = (abs(sos[c] * w) + abs(sos[c + 1] * w) + abs(sos[c + 2] * w)
                           + abs(sos[c + 3] * y) + abs(sos[c + 4] * y) + abs(st[q])
                           + abs(st[q + 1]))
                    peaks[s, 2 + j, 0] = max(peaks[s, 2 + j, 0], mag)
                    peaks[s, 2 + j, 1] = max(peaks[s, 2 + j, 1], abs(y))
                st[q] = sos[c + 1] * w - sos[c + 3] * y + st[q + 1]
                st[q + 1] = sos[c + 2] * w - sos[c + 4] * y
                w = y
            g = _gain_float(sch, s_off[max(sch, 0)], s_cnt[max(sch, 0)], knots, kv, gain[s],
                            kx, k)
            if kind == _FILTER:
                val = g * w
            else:
                val = val + g * w
                buf[bo + h] = val
            if inj[0] == s and inj[1] == -2 and t == 0:
                val += one
            if track:
                peaks[s, 1, 0] = max(peaks[s, 1, 0], abs(g * w))
                peaks[s, 1, 1] = max(peaks[s, 1, 1], abs(val))
        _advance(buf, head, si, n_m, ut[t])
        if k < k_end:
            k += 1
        out[t] = val
    return out


def _stage_rows(program) -> np.ndarray:
    st = program.stages
    return np.column_stack([st[k] for k in ("kind", "delay", "nb", "b_off", "farrow",
                                            "buf_off", "buf_len", "nsec", "sec_off", "st_off",
                                            "sched")]).astype(np.int64)


def _nonempty(a, dtype):
    a = np.asarray(a, dtype=dtype)
    return a if a.size else np.zeros(1, dtype)


def run_float(program, e, u_t=None, *, dtype=np.float64, tables=None, inject=None,
              track: bool = False):
    """``u_rc`` of the loop on the error ``e`` (and plant input ``u_t``), in ``dtype``.

    Parameters
    ----------
    program : synth.export.program.Program
    e : array_like
        The measured error, one value per sample.
    u_t : array_like, optional
        The plant input (needed by schemes with a chain ``M``; zeros otherwise).
    dtype : {numpy.float64, numpy.float32}
    tables : dict, optional
        ``coef``, ``taps``, ``sos``, ``gain``, ``knots``, ``knot_values`` to use instead of the
        program's (e.g. rounded to the target's format); cast to ``dtype``.
    inject : tuple of int, optional
        ``(stage, point)``: add 1 there at sample 0 (see the kernel's docstring).
    track : bool
        Also return ``peaks[stage, point, what]`` (see the kernel's docstring): per stage,
        column 0 the FIR, 1 the gain and output, 2 + j section j; ``what`` 0 the largest sum
        of the magnitudes rounded there, 1 the largest signal.

    Examples
    --------
    >>> import numpy as np
    >>> from synth.export.program import build_program
    >>> from synth.export.rc_chain import RCChain
    >>> from synth.harness import PluginLoop, Stage, pi_state_space
    >>> loop = PluginLoop(([0.5], [1.0, -0.5]), pi_state_space(0.1, 6000.0, 50e3),
    ...                   rc=[Stage.filter(delay=2, gain=0.5), Stage.loop(delay=3)],
    ...                   fs_hz=50e3)
    >>> prog = build_program(RCChain("RC", loop, 1e3, 3, None, None))
    >>> run_float(prog, np.ones(7)).tolist()   # 0.5 z^-2 / (1 - z^-3) on a step
    [0.0, 0.0, 0.5, 0.5, 0.5, 1.0, 1.0]
    """
    e = np.ascontiguousarray(e, dtype=dtype)
    ut = np.zeros(e.size, dtype) if u_t is None else np.ascontiguousarray(u_t, dtype=dtype)
    t = dict(coef=program.coef, taps=program.taps0, sos=program.sos,
             gain=program.stages["gain"], knot_values=program.knot_values, knots=program.knots)
    t.update(tables or {})
    nsec_max = int(program.stages["nsec"].max(initial=0))
    peaks = np.zeros((program.n_stages, 2 + nsec_max, 2) if track else (0, 0, 0), dtype)
    kx = np.arange(program.k_end + 1, dtype=dtype)
    out = _float_kernel(_stage_rows(program), np.asarray(t["gain"], dtype),
                        _nonempty(t["coef"], dtype), _nonempty(t["taps"], dtype),
                        _nonempty(t["sos"], dtype), _nonempty(program.sched_off, np.int64),
                        _nonempty(program.sched_cnt, np.int64),
                        _nonempty(t["knots"], dtype), _nonempty(t["knot_values"], dtype),
                        kx, program.k_end, program.n_m, program.n_e, max(program.buf_len, 1),
                        program.st_len, e, ut,
                        np.asarray(inject if inject is not None else (-1, 0), np.int64), peaks,
                        np.ones(1, dtype))
    return (out, peaks) if track else out


def points(program) -> list[tuple[int, int]]:
    """Every rounding point ``(stage, point)`` of the loop (see :func:`run_float`).

    Parameters
    ----------
    program : synth.export.program.Program
    """
    out = []
    for s in range(program.n_stages):
        out.append((s, -1))
        out += [(s, j) for j in range(int(program.stages["nsec"][s]))]
        out.append((s, -2))
    return out


@njit(cache=True)
def _rs(x, sh):
    """``x / 2^sh`` rounded half up (an arithmetic shift after adding half an LSB)."""
    if sh <= 0:
        return x << (-sh)
    return (x + (np.int64(1) << (sh - 1))) >> sh


@njit(cache=True)
def _sat(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


@njit(cache=True)
def _tdiv(a, b):
    """C's integer division (truncation toward zero)."""
    q = abs(a) // abs(b)
    return q if (a >= 0) == (b > 0) else -q


@njit(cache=True)
def _fixed_kernel(si, q, gain, coef, taps, sos, s_off, s_cnt, knots, kv, k_end, n_m, n_e,
                  buf_len, st_len, e, ut, lo, hi, sat):
    """``q`` rows: the FIR's, the sections' and the gain's fraction bits of each stage;
    ``knots`` in 1/256 sample;
    ``sat[stage]`` counts the samples at which a word of the stage saturated."""
    ns = si.shape[0]
    buf = np.zeros(buf_len, np.int64)
    st = np.zeros(max(st_len, 1), np.int64)
    head = np.zeros(ns, np.int64)
    out = np.empty(e.size, np.int64)
    k = 0
    for t in range(e.size):
        val = np.int64(0)
        m = np.int64(0)
        for s in range(ns):
            kind, delay, nb, b_off, far, bo, ln, nsec, sec, sto, sch = si[s]
            if s == n_m:
                m = val
                val = e[t]
            if s == n_m + n_e:
                val = _sat(val + m, lo, hi)
            h = head[s]
            if kind == _FILTER and not (s == 0 and n_m > 0):
                buf[bo + h] = val
            idx = h - delay
            if idx < 0:
                idx += ln
            acc = np.int64(0)
            for i in range(nb):
                bi = taps[b_off + i] if far >= 0 else coef[b_off + i]
                acc += bi * buf[bo + idx]
                idx -= 1
                if idx < 0:
                    idx += ln
            w = _rs(acc, q[s, 0])
            if w < lo or w > hi:
                sat[s] += 1
                w = _sat(w, lo, hi)
            for j in range(nsec):
                c = sec + 5 * j
                p = sto + 2 * j
                y = _rs(sos[c] * w + st[p], q[s, 1])
                if y < lo or y > hi:
                    sat[s] += 1
                    y = _sat(y, lo, hi)
                st[p] = sos[c + 1] * w - sos[c + 3] * y + st[p + 1]
                st[p + 1] = sos[c + 2] * w - sos[c + 4] * y
                w = y
            g = gain[s]
            if sch >= 0:
                off, cnt = s_off[sch], s_cnt[sch]
                kk = k * 256  # knots in 1/256 sample
                if kk <= knots[off]:
                    g = kv[off]
                else:
                    g = kv[off + cnt - 1]
                    for jj in range(1, cnt):
                        if kk < knots[off + jj]:
                            g = kv[off + jj - 1] + _tdiv(
                                (kv[off + jj] - kv[off + jj - 1]) * (kk - knots[off + jj - 1]),
                                knots[off + jj] - knots[off + jj - 1])
                            break
            gw = _rs(g * w, q[s, 2])
            if kind != _FILTER:
                gw = val + gw
            if gw < lo or gw > hi:
                sat[s] += 1
            val = _sat(gw, lo, hi)
            if kind != _FILTER:
                buf[bo + h] = val
        _advance(buf, head, si, n_m, ut[t])
        if k < k_end:
            k += 1
        out[t] = val
    return out


def run_fixed(program, target, e_int, ut_int=None):
    """``u_rc`` (integers) of the fixed-point engine on integer inputs, bit-true, and the
    number of saturated samples of each stage.

    Parameters
    ----------
    program : synth.export.program.Program
        Its integer tables: ``target.tables``.
    target : synth.export.numeric.Target
        A ``q31`` or ``q15`` target (:func:`synth.export.numeric.quantise`).
    e_int, ut_int : array_like of int
        The error and the plant input as the engine's words (``round(x 2^F)``).
    """
    e = np.ascontiguousarray(e_int, dtype=np.int64)
    ut = np.zeros(e.size, np.int64) if ut_int is None else np.ascontiguousarray(ut_int,
                                                                              np.int64)
    t = target.tables
    lo, hi = target.fmt.word_range
    sat = np.zeros(program.n_stages, np.int64)
    out = _fixed_kernel(_stage_rows(program), np.asarray(target.q, np.int64),
                         np.asarray(t["gain"], np.int64), _nonempty(t["coef"], np.int64),
                         _nonempty(t["taps"], np.int64), _nonempty(t["sos"], np.int64),
                         _nonempty(program.sched_off, np.int64),
                         _nonempty(program.sched_cnt, np.int64),
                         _nonempty(t["knots"], np.int64),
                         _nonempty(t["knot_values"], np.int64), program.k_end, program.n_m,
                         program.n_e, max(program.buf_len, 1), program.st_len, e, ut,
                         np.int64(lo), np.int64(hi), sat)
    return out, sat
