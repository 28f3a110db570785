"""A scheme's RC path as the C exporter takes it from a task, checked and packed into tables.

A task exposes its loops through an optional ``rc_chains(design_dict, *, scan_hz=None,
n=None)`` returning ``{scheme: RCChain}`` (first entry: the default scheme); the chain is
the very :class:`~synth.harness.PluginLoop` the task simulates, so the generated C
(:mod:`synth.export_loop`) can be checked against :func:`~synth.harness.simulate` sample by
sample (tests/test_export_c.py).  :func:`pack` lays the chain's stages out as the flat
tables of the C engine (:mod:`synth.c_engine`), checking every Farrow matrix and gain
schedule against the harness stage it stands for.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .harness import PluginLoop

__all__ = ["RCChain", "CHAINS", "Packed", "c_identifier", "farrow_convolve", 
           "pack", "scheme_summaries"]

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


def scheme_summaries(chains: Mapping[str, RCChain]) -> list[dict]:
    """``[{scheme, scan_hz, n_tilde, d, m, inject}]`` of ``chains`` (the header's macros)."""
    return [{"scheme": c.scheme, "scan_hz": c.scan_hz, "n_tilde": c.n_tilde, "d": c.d,
             "m": c.m, "inject": c.inject} for c in chains.values()]

