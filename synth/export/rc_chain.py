"""A scheme's RC path as the C exporter takes it from a task, checked and packed into tables.

A task exposes its loops through an optional ``rc_chains(design_dict, *, scan_hz=None,
n=None)`` returning ``{scheme: RCChain}`` (first entry: the default scheme); the chain is
the very :class:`~synth.harness.PluginLoop` the task simulates, so the generated C
(:mod:`synth.export.loop`) can be checked against :func:`~synth.harness.simulate` sample by
sample (tests/test_export_c.py).  :func:`pack` lays the chain's stages out as the flat
tables of the C engine (:mod:`synth.export.c_engine`), checking every Farrow matrix and gain
schedule against the harness stage it stands for.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..harness import PluginLoop

__all__ = ["RCChain", "CHAINS", "Packed", "c_identifier", "farrow_convolve", 
           "pack", "scheme_summaries"]

#: The chains of a :class:`~synth.harness.PluginLoop`, in the order the harness runs them.
CHAINS = ("rc_feedback", "rc_input", "rc")
STAGE_FILTER, STAGE_LOOP = 0, 1
# A Farrow matrix must give the stage's b at the scheme's d to these tolerances (relative,
# and absolute relative to the largest tap): it is the same polynomial evaluated two ways.
_FARROW_RTOL, _FARROW_ATOL = 1e-10, 1e-13
# A gain schedule must reproduce the stage's gain to this, relative to max(1, |gain|).
_SCHEDULE_TOL = 1e-12


def c_identifier(name: str) -> str:
    """A C identifier from a design or scheme name: lower case, ``[a-z0-9_]``.

    Parameters
    ----------
    name : str
        The name (with at least one letter or digit).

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

    Parameters
    ----------
    G : array_like, shape (n_taps, K + 1)
        Farrow coefficients, ``G[n, k]`` of ``d^k z^-n``.
    b : array_like
        The FIR's taps.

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

    Parameters
    ----------
    chain : RCChain
        One scheme's RC path.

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
    t = _Tables()
    for ch, i, s in stages:
        t.add(chain, ch, i, s)
    if n_m and (stages[0][2].kind != "filter" or stages[0][2].delay < 1):
        raise ValueError(f"scheme {chain.scheme!r} stage rc_feedback[0]: expected a filter "
                         "with D >= 1")

    def cat(parts):
        return np.concatenate(parts) if parts else np.zeros(0)

    return Packed(n_m=n_m, n_e=n_e, stages=t.rows, coef=cat(t.coef), farrow_g=cat(t.fg),
                  farrow=t.fl, taps0=cat(t.t0), knots=cat(t.kn), knot_values=cat(t.kv),
                  schedules=t.sl, buf_len=t.buf_pos, vh_len=t.vh_pos, taps_len=t.tap_pos,
                  k_end=t.k_end)


class _Tables:
    """The flat tables of :func:`pack` as they grow, stage by stage, and their write positions."""

    def __init__(self):
        self.rows, self.coef, self.fg, self.fl = [], [], [], []
        self.kn, self.kv, self.sl, self.t0 = [], [], [], []
        self.c_pos = self.buf_pos = self.vh_pos = self.tap_pos = self.g_pos = self.k_pos = 0
        self.k_end = 0

    def add(self, chain: RCChain, ch: str, i: int, s) -> None:
        """Stage ``ch[i]`` (a harness ``Stage``): its numerator, denominator, buffers, gain."""
        where = f"scheme {chain.scheme!r} stage {ch}[{i}]"
        row = {"kind": STAGE_FILTER if s.kind == "filter" else STAGE_LOOP, "delay": s.delay,
               "nb": s.b.size, "na": s.a.size, "chain": ch, "index": i,
               "note": chain.notes.get((ch, i), "")}
        fb = chain.farrow.get((ch, i))
        if fb is not None:
            self._farrow(where, row, fb, s, chain.d)
        else:
            row.update(farrow=-1, b_off=self.c_pos)
            self.coef.append(s.b)
            self.c_pos += s.b.size
        row["a_off"] = self.c_pos
        self.coef.append(s.a)
        self.c_pos += s.a.size
        row.update(buf_off=self.buf_pos, buf_len=s.delay + s.b.size, vh_off=self.vh_pos)
        self.buf_pos += s.delay + s.b.size
        self.vh_pos += max(s.a.size - 1, 0)
        sc = chain.schedules.get((ch, i))
        if sc is not None:
            self._schedule(where, row, sc, s)
        elif s.is_scheduled:
            raise ValueError(f"{where}: the gain is a per-sample schedule; the task must give "
                             "its knots (RCChain.schedules)")
        else:
            row.update(sched=-1, gain=float(s.gain))
        self.rows.append(row)

    def _farrow(self, where: str, row: dict, fb, s, d) -> None:
        """A Farrow numerator ``b(d) = B d^k``, checked to give the stage's ``b`` at ``d``."""
        B = np.atleast_2d(np.asarray(fb, dtype=float))
        if d is None:
            raise ValueError(f"{where}: a Farrow stage needs the scheme's d")
        b_at_d = B @ (float(d) ** np.arange(B.shape[1]))
        if B.shape[0] != s.b.size or not np.allclose(b_at_d, s.b, rtol=_FARROW_RTOL,
                                                     atol=_FARROW_ATOL * np.max(np.abs(s.b))):
            raise ValueError(f"{where}: farrow matrix B ({B.shape[0]} taps) does not give "
                             f"the stage's numerator b ({s.b.size} taps) at d = {d}")
        row.update(farrow=len(self.fl), b_off=self.tap_pos)
        self.fl.append({"g_off": self.g_pos, "rows": B.shape[0], "cols": B.shape[1],
                        "tap_off": self.tap_pos})
        self.fg.append(B.ravel())
        self.t0.append(s.b)
        self.g_pos += B.size
        self.tap_pos += B.shape[0]

    def _schedule(self, where: str, row: dict, sc, s) -> None:
        """A gain schedule (knots, values), checked to reproduce the stage's gain."""
        x, y = (np.asarray(v, dtype=float).ravel() for v in sc)
        if x.size == 0 or x.shape != y.shape or np.any(np.diff(x) < 0):
            raise ValueError(f"{where}: schedule: expected non-decreasing knots and as "
                             f"many values, got {x.size} knots and {y.size} values")
        if s.is_scheduled:
            ref = np.interp(np.arange(s.gain.size, dtype=float), x, y)
            if not np.allclose(ref, s.gain, rtol=0, atol=_SCHEDULE_TOL * max(1, np.abs(y).max())):
                raise ValueError(f"{where}: schedule (knots {x.tolist()}, values "
                                 f"{y.tolist()}) does not reproduce the stage's gain")
        elif abs(y[-1] - s.gain) > _SCHEDULE_TOL * max(1.0, abs(s.gain)):
            raise ValueError(f"{where}: schedule ends at {y[-1]}, the stage's gain is "
                             f"{s.gain}")
        row.update(sched=len(self.sl), gain=float(y[-1]))
        self.sl.append({"off": self.k_pos, "count": x.size})
        self.kn.append(x)
        self.kv.append(y)
        self.k_pos += x.size
        self.k_end = max(self.k_end, int(np.ceil(x[-1])))


def scheme_summaries(chains: Mapping[str, RCChain]) -> list[dict]:
    """``[{scheme, scan_hz, n_tilde, d, m, inject}]`` of ``chains`` (the header's macros).

    Parameters
    ----------
    chains : mapping of str to RCChain
        The exported chains.
    """
    return [{"scheme": c.scheme, "scan_hz": c.scan_hz, "n_tilde": c.n_tilde, "d": c.d,
             "m": c.m, "inject": c.inject} for c in chains.values()]

