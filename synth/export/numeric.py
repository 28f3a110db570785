"""The numeric formats of an exported loop and its coefficients as they will be stored.

``synth export --numeric``: ``float64`` (the default), ``float32``, ``q31`` or ``q15``.

* Floating point: every coefficient rounded to nearest in the format; every operation one
  IEEE operation (unit roundoff ``u = 2^-53`` or ``2^-24``).
* Fixed point (``q31``: 32-bit words, ``q15``: 16-bit words): every signal is a word with
  ``F`` fraction bits, one ``F`` for the whole loop, chosen so that the largest signal of the
  harness's run at the evaluation's scan (every stage's input, FIR output, section output and
  output) uses at most half the range; per stage, the FIR taps, the sections' coefficients and
  the gain each have their own fraction bits (their Q format), chosen as large as the word
  and a 64-bit accumulator without overflow allow.  Products are exact in a 64-bit
  accumulator; the FIR output, each section output and each gain product are rounded half up
  (add half an LSB, arithmetic shift right) and saturated to the word; the section states
  keep the accumulator's precision (direct form II transposed with 64-bit states).  A gain
  schedule's knots are kept in 1/256 of a sample and interpolated in integers (C's
  division, truncating toward zero).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Format", "FORMATS", "Target", "quantise", "get_format"]


@dataclass(frozen=True)
class Format:
    """A numeric format of the exported engine.

    Attributes
    ----------
    name : str
        ``float64``, ``float32``, ``q31`` or ``q15``.
    kind : {"float", "fixed"}
    bits : int
        The word size.
    ctype : str
        The C type of a signal or coefficient word.
    """

    name: str
    kind: str
    bits: int
    ctype: str

    @property
    def unit_roundoff(self) -> float:
        """``u``: half the spacing of the format's numbers at 1 (floating point), or half
        an LSB of a word with ``bits - 1`` fraction bits (fixed point)."""
        return {"float64": 2.0 ** -53, "float32": 2.0 ** -24}.get(self.name,
                                                                 2.0 ** -self.bits)

    @property
    def dtype(self):
        return {"float64": np.float64, "float32": np.float32}.get(self.name, np.int64)

    @property
    def word_range(self) -> tuple[int, int]:
        """The smallest and largest word of a fixed-point format."""
        return -(2 ** (self.bits - 1)), 2 ** (self.bits - 1) - 1


FORMATS = {f.name: f for f in (Format("float64", "float", 64, "double"),
                               Format("float32", "float", 32, "float"),
                               Format("q31", "fixed", 32, "int32_t"),
                               Format("q15", "fixed", 16, "int16_t"))}


def get_format(name: str) -> Format:
    """The format called ``name``.

    Parameters
    ----------
    name : str

    Examples
    --------
    >>> get_format("q31").word_range
    (-2147483648, 2147483647)
    """
    if name not in FORMATS:
        raise ValueError(f"numeric: expected one of {', '.join(FORMATS)}, got {name!r}")
    return FORMATS[name]


@dataclass
class Target:
    """A program's coefficients in one format.

    Attributes
    ----------
    fmt : Format
    tables : dict of str to ndarray
        ``coef``, ``taps``, ``sos``, ``gain``, ``knot_values``, ``farrow_g`` as stored
        (floats of the format, or integer words).
    q : ndarray, shape (n_stages, 3)
        Fixed point: the fraction bits of each stage's FIR taps, sections and gain.
    frac : int
        Fixed point: the signals' fraction bits ``F`` (a word ``x`` is ``x 2^-F``).
    rounded : dict of str to ndarray
        The stored coefficients as float64 values (for the rounded-coefficient certificate).
    """

    fmt: Format
    tables: dict
    q: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int64))
    frac: int = 0
    rounded: dict = field(default_factory=dict)

    def to_words(self, x) -> np.ndarray:
        """Signal values as the engine's words: ``round(x 2^F)``, saturated."""
        lo, hi = self.fmt.word_range
        return np.clip(np.round(np.asarray(x, float) * 2.0 ** self.frac), lo, hi).astype(
            np.int64)

    def from_words(self, w) -> np.ndarray:
        """The engine's words as values ``w 2^-F``."""
        return np.asarray(w, np.float64) * 2.0 ** -self.frac


#: Fixed point: gain-schedule knots are stored in 1/KNOT_STEPS of a sample.
KNOT_STEPS = 256


def _frac_bits(peak: float, limit: float) -> int:
    """The largest ``q`` with ``peak 2^q <= limit`` (``limit`` for a zero peak)."""
    if peak <= 0:
        return 0
    return int(np.floor(np.log2(limit / peak)))


def quantise(program, fmt: Format, signal_peak: float = 1.0) -> Target:
    """The program's coefficients rounded to ``fmt`` (see the module docstring).

    Parameters
    ----------
    program : synth.export.program.Program
    fmt : Format
    signal_peak : float
        Fixed point: the largest signal magnitude of the loop (the words' full scale is
        at least twice it).

    Examples
    --------
    >>> import numpy as np
    >>> from synth.export.program import build_program
    >>> from synth.export.rc_chain import RCChain
    >>> from synth.harness import PluginLoop, Stage, pi_state_space
    >>> loop = PluginLoop(([0.5], [1.0, -0.5]), pi_state_space(0.1, 6000.0, 50e3),
    ...                   rc=[Stage.filter([0.3, 0.2], delay=2), Stage.loop(delay=3)],
    ...                   fs_hz=50e3)
    >>> t = quantise(build_program(RCChain("RC", loop, 1e3, 3, None, None)), FORMATS["q15"])
    >>> t.frac, t.tables["coef"][:2].tolist(), t.rounded["coef"][:2].tolist()
    (14, [19661, 13107], [0.3000030517578125, 0.1999969482421875])
    """
    src = {"coef": program.coef, "taps0": program.taps0, "sos": program.sos,
           "farrow_g": program.farrow_g, "knot_values": program.knot_values,
           "gain": program.stages["gain"]}
    if fmt.kind == "float":
        src["knots"] = program.knots
        tables = {k: np.asarray(v, float).astype(fmt.dtype) for k, v in src.items()}
        tables["taps"] = tables.pop("taps0")
        rounded = {k: v.astype(np.float64) for k, v in tables.items()}
        return Target(fmt, tables, rounded=rounded)
    return _fixed(program, fmt, src, signal_peak)


def _fixed(program, fmt: Format, src: dict, signal_peak: float) -> Target:
    bits = fmt.bits
    hi = 2.0 ** (bits - 1) - 1
    frac = _frac_bits(2.0 * signal_peak, 2.0 ** (bits - 1))
    st = program.stages
    ns = program.n_stages
    q = np.zeros((ns, 3), np.int64)
    tables = {k: np.zeros(np.size(v), np.int64) for k, v in src.items()}
    rounded = {k: np.zeros(np.size(v)) for k, v in src.items()}
    for s in range(ns):
        far = st["farrow"][s] >= 0
        key = "taps0" if far else "coef"
        sl = slice(int(st["b_off"][s]), int(st["b_off"][s] + st["nb"][s]))
        b = src[key][sl]
        q[s, 0] = min(_frac_bits(np.max(np.abs(b), initial=0), hi),
                      _frac_bits(np.sum(np.abs(b)), 2.0 ** (63 - bits)))
        ss = slice(int(st["sec_off"][s]), int(st["sec_off"][s] + 5 * st["nsec"][s]))
        q[s, 1] = _frac_bits(np.max(np.abs(src["sos"][ss]), initial=0), 2.0 ** (bits - 3))
        g = [abs(src["gain"][s])]
        if st["sched"][s] >= 0:
            o, c = int(program.sched_off[st["sched"][s]]), int(program.sched_cnt[st["sched"][s]])
            g += list(np.abs(src["knot_values"][o:o + c]))
        q[s, 2] = _frac_bits(max(g), hi)
        _put(tables, rounded, key, sl, src, q[s, 0])
        _put(tables, rounded, "sos", ss, src, q[s, 1])
        _put(tables, rounded, "gain", slice(s, s + 1), src, q[s, 2])
        if st["sched"][s] >= 0:
            _put(tables, rounded, "knot_values", slice(o, o + c), src, q[s, 2])
    tables["taps"] = tables.pop("taps0")
    rounded["taps"] = rounded.pop("taps0")
    tables["knots"] = np.round(np.asarray(program.knots, float) * KNOT_STEPS).astype(np.int64)
    rounded["knots"] = tables["knots"] / KNOT_STEPS
    return Target(fmt, tables, q=q, frac=frac, rounded=rounded)


def _put(tables, rounded, key, sl, src, q_bits) -> None:
    words = np.round(np.asarray(src[key][sl], float) * 2.0 ** q_bits).astype(np.int64)
    tables[key][sl] = words
    rounded[key][sl] = words * 2.0 ** -int(q_bits)
