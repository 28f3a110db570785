"""What a stored ``compose`` design exports: coefficient tables and RC chains for C.

:func:`export_tables` and :func:`rc_chains` are the task's export hooks
(:meth:`synth.tasks.contract.Task.export_tables`, :meth:`~synth.tasks.contract.Task.rc_chains`);
both read the task's :class:`~.setup.Setup` and the designed values (plain JSON types),
never the problem file again.

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Trans. Mechatronics.
.. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a
   nanopositioning stage using modified repetitive control", IEEE T-ASE, 2015.
"""

from __future__ import annotations

import re

import numpy as np

from ...export.rc_chain import FarrowProduct, RCChain
from .loops import Learning, compose, is_complete

__all__ = ["export_tables", "rc_chains"]

_ZPETC = "the ZPETC (seed 000 eq. 17-18, seed 001 eq. 5)"
_FIR_INVERSE = "the FIR inverse (seed 004 eq. 8-11)"


def _table_key(name: str) -> str:
    """A scheme's name as a C identifier prefix (non-word characters ``_``, no leading digit)."""
    key = re.sub(r"\W", "_", name)
    return "s_" + key if key[:1].isdigit() else key


def _learning_tables(s: dict, key: str, tables: dict, notes: dict) -> None:
    """The numerator and denominator of every stage of scheme ``s``'s learning filter."""
    what = _ZPETC if s["learning"]["kind"] == "zpetc" else _FIR_INVERSE
    for j, (b, a) in enumerate(s["learning"]["stages"]):
        tables[f"{key}_learning{j}_b"] = np.asarray(b, float)
        tables[f"{key}_learning{j}_a"] = np.asarray(a, float)
        for part in ("b", "a"):
            notes[f"{key}_learning{j}_{part}"] = (
                f"scheme {s['name']!r}: {'numerator' if part == 'b' else 'denominator'}"
                f" of stage {j} of the learning filter C_i of z^m C_i, {what}, "
                "powers of z^-1")


def export_tables(st, values: dict) -> tuple[dict, dict]:
    """Coefficient tables: per scheme the learning filter and, with F(z,d), its ``G``.

    Parameters
    ----------
    st : Setup
        The task's setup (its ``fs_hz``).
    values : dict
        The designed values (``Design.values``, or the ``design`` section of its JSON).

    Returns
    -------
    tables : dict
        ``{name: array}``: ``<scheme>_learning<j>_b`` / ``_a`` per learning stage and
        ``<scheme>_G`` (rows ``n = n1..``) where the scheme has F(z,d).
    meta : dict
        ``fs_hz``, per scheme the lead ``<scheme>_m`` and ``<scheme>_n1``, and
        ``table_notes`` (one line per table).
    """
    tables, meta, notes = {}, {"fs_hz": st.fs_hz}, {}
    for s in values["schemes"]:
        key = _table_key(s["name"])
        if s["learning"] is not None:
            _learning_tables(s, key, tables, notes)
            meta[f"{key}_m"] = s["learning"]["m"]
        if s["G"] is not None:
            tables[f"{key}_G"] = np.asarray(s["G"], float)
            meta[f"{key}_n1"] = s["n1"]
            notes[f"{key}_G"] = (f"scheme {s['name']!r}: g(n, k) of F(z, d) = sum_n sum_k "
                                 "g(n, k) d^k z^-n, rows n = n1.. (seed 000 eq. 2-3)")
    meta["table_notes"] = notes
    return tables, meta


def _reference_chain(c, loop, h_note: str, learn: str):
    """Notes, Farrow stages and equation of a reference-injection RC path (Li et al.
    [1]_ Fig. 1)."""
    im = c.scheme.internal_model
    n_l = len(loop.rc)
    notes = {("rc", 0): f"kc z^m {h_note} z^-N~, kc = {im['kc']:g}"}
    for j in range(1, n_l - 1):
        notes[("rc", j)] = f"C_i stage {j - 1}: {learn}"
    notes[("rc", n_l - 1)] = "internal model 1/(1 - H z^-N~) (seed 000 Fig. 1)"
    eq = "L = kc z^m C_i H z^-N~ / (1 - H z^-N~) (seed 000 Fig. 1; compose loops)"
    farrow = {}
    if c.G is not None:
        lp = c.parts["lowpass"]
        farrow = {("rc", 0): FarrowProduct(c.G, lp.b),
                  ("rc", n_l - 1): FarrowProduct(c.G, lp.b)}
    return notes, farrow, {}, eq


def _plant_input_chain(c, loop, h_note: str, learn: str):
    """Notes, Farrow stages, ``beta`` schedules and equation of a plant-input RC path
    (C.-X. Li et al. [2]_ Fig. 2: CRC, or MRC with its ``beta(k)`` knots)."""
    im = c.scheme.internal_model
    notes, farrow, schedules = {}, {}, {}
    for j in range(len(loop.rc_input)):
        notes[("rc_input", j)] = f"E = C_i stage {j}: {learn}"
    notes[("rc_feedback", 0)] = f"M = z^-m, m = {c.learning.m} (seed 001 eq. 6)"
    if c.G is not None:
        farrow[("rc", 0)] = FarrowProduct(c.G, c.parts["lowpass"].b)
    if im["kind"] != "mrc":
        notes[("rc", 0)] = f"kc z^-(N~-m) {h_note}, kc = {im['kc']:g} (CRC)"
        eq = "L = kc z^-(N~-m) H (seed 001 Fig. 2 with beta = 0; compose loops)"
        return notes, farrow, schedules, eq
    notes[("rc", 0)] = (f"kc (1 - beta(k)) z^-(N~-m) {h_note}, kc = {im['kc']:g} "
                        "(seed 001 eq. 7, 11)")
    notes[("rc", 1)] = (f"1/(1 - beta(k) D z^-N~), D = {c.parts['delay_filter'].label}"
                        ", beta ramped as seed 001 Sec. III-C")
    eq = ("L = kc (1 - beta) z^-(N~-m) H / (1 - beta D z^-N~) (seed 001 eq. 7, 11; "
          "compose loops)")
    period = int(round(c.period))
    knots = [im["schedule_cycles"][0] * period, im["schedule_cycles"][1] * period]
    beta, kc = float(im["beta"]), float(im["kc"])
    schedules = {("rc", 0): (knots, [kc, kc * (1.0 - beta)]),
                 ("rc", 1): (knots, [0.0, beta])}
    if c.G is not None:
        farrow[("rc", 1)] = c.G
    return notes, farrow, schedules, eq


def _chain(c, n: int | None) -> RCChain:
    """The :class:`~synth.export.rc_chain.RCChain` of one composition ``c`` (loop built for
    ``n``)."""
    sch = c.scheme
    loop = c.build(n)
    learn = _ZPETC if c.learning.kind == "zpetc" else _FIR_INVERSE
    h_note = (f"H = {c.h.label} (delay x low-pass, {c.h.advance} samples advanced)"
              + (", F(z,d) of seed 000 eq. 2-3" if sch.vfd is not None else ""))
    parts = _reference_chain if sch.inject == "reference" else _plant_input_chain
    notes, farrow, schedules, eq = parts(c, loop, h_note, learn)
    return RCChain(scheme=sch.name, loop=loop, scan_hz=c.scan_hz, n_tilde=c.n_int, d=c.d,
                   m=c.learning.m, farrow=farrow, schedules=schedules, notes=notes,
                   equation=eq)


def rc_chains(st, values: dict, *, scan_hz: float | None = None,
              n: int | None = None) -> dict:
    """Every complete scheme's RC path at ``scan_hz`` (:class:`synth.export.rc_chain.RCChain`).

    The loops are :func:`.loops.compose` of the stored parts (what :func:`.evaluate.evaluate`
    simulates); where the delay is ``vfd`` the stages holding F(z,d) carry their Farrow
    matrices (``G``, convolved with the low-pass numerator where the stage is ``H = F q``),
    and MRC's ``beta(k)`` schedule is handed over as its knots.

    Parameters
    ----------
    st : Setup
        The task's setup.
    values : dict
        The designed values (plain JSON types).
    scan_hz : float, optional
        Default: the first ``scan_hz`` of the problem.
    n : int, optional
        Build MRC loops with the ``beta`` schedule over ``n`` samples (a simulation of ``n``
        samples); default: the final ``beta``.

    Returns
    -------
    dict
        ``{scheme name: RCChain}`` in the problem's order, schemes whose solve failed left
        out.
    """
    scan = float(st.spec.scan_hz[0] if scan_hz is None else scan_hz)
    out = {}
    for sch, v in zip(st.spec.schemes, values["schemes"], strict=True):
        if not is_complete(sch, v):
            continue
        G = None if v["G"] is None else np.asarray(v["G"], float)
        c = compose(st, sch, scan, learning=Learning.from_values(v["learning"]), G=G,
                    vfd_design=v.get("vfd_design"))
        out[sch.name] = _chain(c, n)
    return out
