"""An exported RC loop as flat tables: its stages realised (:mod:`~synth.export.realise`) and
packed the way the C engine (:mod:`~synth.export.c_engine`) and its emulation
(:mod:`~synth.export.emulate`) read them.

Per stage ``s`` of the chains ``M, E, L`` (the harness's order): a ring buffer of
``D + n_b`` samples, ``n_b`` FIR taps (``coef``, or the work's ``taps`` for an ``F(z,d)``
stage, re-evaluated when ``d`` is set), ``n_sec`` biquads ``b0 b1 b2 a1 a2`` (``sos``) with
two states each, and a gain (constant, or a piecewise-linear schedule over the sample
counter).  Every Farrow matrix and gain schedule is checked against the harness stage it
stands for (:class:`synth.export.rc_chain.RCChain`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .rc_chain import FarrowProduct, RCChain, check_farrow, check_schedule, farrow_convolve
from .realise import merge_stages, mergeable, realise_stage

__all__ = ["Program", "build_program", "STAGE_FILTER", "STAGE_LOOP"]

STAGE_FILTER, STAGE_LOOP = 0, 1
_INT = ("kind", "delay", "nb", "b_off", "farrow", "buf_off", "buf_len", "nsec", "sec_off",
        "st_off", "sched")


@dataclass
class Program:
    """The flat tables of one exported chain, in double precision.

    Attributes
    ----------
    stages : dict of str to ndarray
        Per-stage integers (``kind``, ``delay``, ``nb``, ``b_off``, ``farrow`` (-1 or the
        Farrow block), ``buf_off``, ``buf_len``, ``nsec``, ``sec_off``, ``st_off``, ``sched``
        (-1 or the schedule)) and ``gain`` (the constant, or final, gain).
    coef, taps0, sos : ndarray
        Fixed FIR taps; the Farrow stages' taps at the chain's ``d``; the sections, five
        numbers each.
    farrow : list of dict
        ``g_off, rows, cols, tap_off`` of each Farrow block (``B`` row-major in ``farrow_g``).
    farrow_g : ndarray
    sched_off, sched_cnt, knots, knot_values : ndarray
        The gain schedules (``numpy.interp`` on the sample counter, held outside the knots).
    n_m, n_e, k_end, buf_len, st_len, taps_len : int
    realisations : list of Realisation
    names : list of str
        ``chain[index]`` of each stage, for messages.
    notes : list of str
    """

    stages: dict
    coef: np.ndarray
    taps0: np.ndarray
    sos: np.ndarray
    farrow: list
    farrow_g: np.ndarray
    sched_off: np.ndarray
    sched_cnt: np.ndarray
    knots: np.ndarray
    knot_values: np.ndarray
    n_m: int
    n_e: int
    k_end: int
    buf_len: int
    st_len: int
    taps_len: int
    realisations: list = field(default_factory=list)
    names: list = field(default_factory=list)
    notes: list = field(default_factory=list)

    @property
    def n_stages(self) -> int:
        return int(self.stages["kind"].size)


def build_program(chain: RCChain) -> Program:
    """Realise and pack every stage of ``chain``.

    Parameters
    ----------
    chain : RCChain
        One scheme's RC path.

    Raises
    ------
    ValueError
        An empty RC path; a Farrow matrix or schedule that does not reproduce its stage; a
        stage whose realisation does not reproduce it (each message names the stage).
    """
    if not chain.loop.has_rc:
        raise ValueError(f"scheme {chain.scheme!r}: the loop has no RC path L to export")
    stages = chain.stages()
    known = {(c, i) for c, i, _ in stages}
    for key in list(chain.farrow) + list(chain.schedules) + list(chain.products):
        if key not in known:
            raise ValueError(f"scheme {chain.scheme!r}: farrow/schedules name stage {key}, "
                             "which the loop does not have")
    n_m = len(chain.loop.rc_feedback or ())
    if n_m and (stages[0][2].kind != "filter" or stages[0][2].delay < 1):
        raise ValueError(f"scheme {chain.scheme!r} stage rc_feedback[0]: expected a filter "
                         "with D >= 1")
    t = _Tables()
    for name, s, fb, group in _groups(chain, stages, n_m):
        t.add(chain, name, s, fb, group)
    cat = _cat
    st = {k: np.asarray(v, dtype=np.int64) for k, v in t.cols.items() if k != "gain"}
    st["gain"] = np.asarray(t.cols["gain"], dtype=float)
    return Program(stages=st, coef=cat(t.coef), taps0=cat(t.taps0), sos=cat(t.sos),
                   farrow=t.farrow, farrow_g=cat(t.fg), sched_off=np.asarray(t.s_off, np.int64),
                   sched_cnt=np.asarray(t.s_cnt, np.int64), knots=cat(t.kn),
                   knot_values=cat(t.kv), n_m=n_m, n_e=len(chain.loop.rc_input),
                   k_end=t.k_end, buf_len=t.pos["buf"], st_len=t.pos["st"],
                   taps_len=t.pos["taps"], realisations=t.reals, names=t.names, notes=t.notes)


class _Tables:
    """The flat tables of :func:`build_program` as they grow, stage by stage."""

    def __init__(self):
        self.cols = {k: [] for k in _INT + ("gain",)}
        self.coef, self.taps0, self.sos, self.fg, self.farrow = [], [], [], [], []
        self.s_off, self.s_cnt, self.kn, self.kv = [], [], [], []
        self.reals, self.names, self.notes = [], [], []
        self.pos = dict(coef=0, taps=0, buf=0, sec=0, st=0, g=0, k=0)
        self.k_end = 0

    def add(self, chain: RCChain, name: str, s, fb, group) -> None:
        """One program stage: realised, its taps, sections, buffer and gain appended."""
        where = f"scheme {chain.scheme!r} stage {name}"
        factor = None
        if isinstance(fb, _Pair):  # the taps and the fixed FIR of one stage
            G = np.atleast_2d(np.asarray(fb.product.G, float))
            d = float(chain.d) if fb.variable else 0.0
            factor = (G @ (d ** np.arange(G.shape[1])), fb.product.b)
            fb = fb if fb.variable else None
        r = realise_stage(s, variable=fb is not None, where=where,
                          reference=None if len(group) == 1 else _product(group), factor=factor)
        if factor is not None and fb is not None:
            fb = farrow_convolve(G, r.fir_factor)
        self.reals.append(r)
        self.names.append(name)
        self.notes.append(_notes(chain, name))
        pos = self.pos
        row = {"kind": STAGE_FILTER if s.kind == "filter" else STAGE_LOOP, "delay": s.delay,
               "nb": r.fir.size, "buf_off": pos["buf"], "buf_len": s.delay + r.fir.size,
               "nsec": r.n_sections, "sec_off": pos["sec"], "st_off": pos["st"]}
        if fb is not None:
            B = np.atleast_2d(np.asarray(fb, float))
            if factor is None:
                B = check_farrow(where, fb, s, chain.d)
            elif not np.allclose(B @ (float(chain.d) ** np.arange(B.shape[1])), r.fir,
                                 rtol=1e-12, atol=1e-15 * np.max(np.abs(r.fir))):
                raise ValueError(f"{where}: the scaled Farrow matrix does not give the FIR")
            row.update(farrow=len(self.farrow), b_off=pos["taps"])
            self.farrow.append({"g_off": pos["g"], "rows": B.shape[0], "cols": B.shape[1],
                                "tap_off": pos["taps"]})
            self.fg.append(B.ravel())
            self.taps0.append(r.fir)
            pos["g"] += B.size
            pos["taps"] += r.fir.size
        else:
            row.update(farrow=-1, b_off=pos["coef"])
            self.coef.append(r.fir)
            pos["coef"] += r.fir.size
        self.sos.append(r.sos.ravel())
        pos["buf"] += row["buf_len"]
        pos["sec"] += 5 * r.n_sections
        pos["st"] += 2 * r.n_sections
        self._gain(chain, name, s, where, row)
        for k in self.cols:
            self.cols[k].append(row[k])

    def _gain(self, chain: RCChain, name: str, s, where: str, row: dict) -> None:
        sc = _schedule_of(chain, name)
        if sc is not None:
            x, y = check_schedule(where, sc, s)
            row.update(sched=len(self.s_off), gain=float(y[-1]))
            self.s_off.append(self.pos["k"])
            self.s_cnt.append(x.size)
            self.kn.append(x)
            self.kv.append(y)
            self.pos["k"] += x.size
            self.k_end = max(self.k_end, int(np.ceil(x[-1])))
        elif s.is_scheduled:
            raise ValueError(f"{where}: the gain is a per-sample schedule; the task must give "
                             "its knots (RCChain.schedules)")
        else:
            row.update(sched=-1, gain=float(s.gain))


#: A Farrow stage's fixed numerator is paired with its poles when one lies at least this
#: close to the unit circle (away from it the sections gain nothing over one FIR).
PAIR_RADIUS = 0.9


def _mergeable_keys(chain: RCChain) -> list:
    """The ``(chain, index)`` of the stages :func:`mergeable` holds for."""
    return [(c, i) for c, i, s in chain.stages()
            if mergeable(s, variable=(c, i) in chain.farrow)]


@dataclass(frozen=True)
class _Pair:
    """A stage numerator ``conv(taps, b)`` to realise with ``b``'s zeros paired with the
    stage's poles; ``variable``: the taps are ``F(z,d)`` (``product.G``)."""

    product: FarrowProduct
    variable: bool


def _product_of(chain: RCChain, ch: str, i: int, s):
    """The stage's numerator as a product (a :class:`FarrowProduct` of the chain, or its
    ``products`` entry with the taps as a one-column matrix), checked; or None."""
    where = f"scheme {chain.scheme!r} stage {ch}[{i}]"
    fb = chain.farrow.get((ch, i))
    if isinstance(fb, FarrowProduct):
        check_farrow(where, fb, s, chain.d)
        return _Pair(fb, True)
    if (ch, i) in chain.products:
        taps, b = (np.asarray(v, float) for v in chain.products[(ch, i)])
        if not np.allclose(np.convolve(taps, b), s.b, rtol=1e-10,
                           atol=1e-13 * np.max(np.abs(s.b))):
            raise ValueError(f"{where}: products: conv(taps, b) is not the stage's numerator")
        return _Pair(FarrowProduct(taps[:, None], b), False)
    return None


def _split(chain: RCChain, ch: str, i: int, s) -> list:
    """``[(stage, farrow or None, part)]``: a time-invariant filter whose numerator must stay
    an FIR as that FIR and the rest, so the rest can join the neighbouring stages' cascade
    (:func:`_groups`).  A numerator given as a product (``F(z,d)`` or fixed taps times a
    fixed FIR: :class:`FarrowProduct`, ``RCChain.products``) over a pole near ``z = 1``
    (:data:`PAIR_RADIUS`): followed by a mergeable stage, the taps and the fixed FIR's zeros
    with the poles; alone, one stage whose realisation pairs them
    (:func:`~synth.export.realise.realise_stage`'s ``factor``).  Another ``F(z,d)`` or long
    numerator: the FIR and the poles."""
    from ..harness import Stage

    fb = chain.farrow.get((ch, i))
    alone = (s.kind != "filter" or s.a.size == 1 or s.is_scheduled
             or (ch == "rc_feedback" and i == 0))
    pair = _product_of(chain, ch, i, s)
    if pair is not None and s.a.size > 1 and np.max(np.abs(np.roots(s.a))) >= PAIR_RADIUS:
        if alone or (ch, i + 1) not in _mergeable_keys(chain):
            return [(s, pair, "")]
        G = np.atleast_2d(np.asarray(pair.product.G, float))
        b = np.asarray(pair.product.b, float)
        lead = int(np.argmax(b != 0))
        d = float(chain.d) if pair.variable else 0.0
        fir = Stage.filter(G @ (d ** np.arange(G.shape[1])), delay=s.delay)
        rest = Stage.from_factors("filter", np.roots(b[lead:]), np.roots(s.a), float(b[lead]),
                                  delay=lead, schedule=s.gain)
        return [(fir, G if pair.variable else None, "taps"), (rest, None, "fixed")]
    if isinstance(fb, FarrowProduct):
        fb = fb.matrix  # no pole near z = 1: nothing to pair, F(z,d) times the FIR
    if alone or not (fb is not None or (s.b.size > s.a.size and s.factors is None)):
        return [(s, fb, "")]
    fir = Stage.filter(s.b, delay=s.delay)
    poles = Stage.from_factors("filter", [], np.roots(s.a), 1.0, schedule=s.gain)
    return [(fir, fb, "fir"), (poles, None, "poles")]


def _groups(chain: RCChain, stages, n_m: int) -> list:
    """``[(name, stage, farrow or None, [stages])]``: runs of adjacent :func:`mergeable` stages
    of one chain with at least one IIR among them merged into one (:func:`merge_stages`);
    the chain ``M``'s first stage (written by the plant input) stays alone."""
    runs = []
    for ch, i, s0 in stages:
        for s, fb, part in _split(chain, ch, i, s0):
            ok = fb is None and mergeable(s) and not (ch == "rc_feedback" and i == 0)
            prev = runs[-1] if runs else None
            if ok and prev is not None and prev["ch"] == ch and prev["ok"]:
                prev["group"].append(s)
                prev["index"].append(i)
            else:
                runs.append(dict(ch=ch, index=[i], group=[s], ok=ok, fb=fb, part=part))
    out = []
    for r in runs:
        ch, idx, group = r["ch"], r["index"], r["group"]
        if len(group) > 1 and any(g.a.size > 1 for g in group):
            name = f"{ch}[{idx[0]}]" if idx[0] == idx[-1] else f"{ch}[{idx[0]}..{idx[-1]}]"
            out.append((name, merge_stages(group), None, group))
        else:
            part = f" ({r['part']})" if r["part"] and len(group) == 1 else ""
            out += [(f"{ch}[{i}]{part}", g, r["fb"], [g])
                    for i, g in zip(idx, group, strict=True)]
    return out


def _keys(name: str) -> list:
    ch, rng = name.split("]")[0].split("[")
    a, _, b = rng.partition("..")
    return [(ch, k) for k in range(int(a), int(b or a) + 1)]


def _notes(chain: RCChain, name: str) -> str:
    return "; ".join(n for n in (chain.notes.get(k, "") for k in _keys(name)) if n)


def _schedule_of(chain: RCChain, name: str):
    keys = [k for k in _keys(name) if k in chain.schedules]
    return chain.schedules[keys[0]] if keys else None


def _product(group):
    def response(omega):
        h = np.ones(np.shape(omega), complex)
        for g in group:
            h = h * g._open(omega, None)
        return h
    return response


def _cat(parts) -> np.ndarray:
    parts = [np.asarray(p, dtype=float).ravel() for p in parts]
    return np.concatenate(parts) if parts else np.zeros(0)
