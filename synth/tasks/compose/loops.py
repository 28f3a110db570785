"""The loop of one composition: filters, the RC chain and its assembly on the harness.

Both the designs (:mod:`.components`) and the certificate (:mod:`.certify`) build loops
from here, so neither imports the other's loop code.

With ``H = delay x low-pass`` (causal taps ``b_H / a_H`` advanced by ``n_H`` samples) the
RC paths are (``Stage`` chains; ``z^m`` is absorbed into the numerator delay)::

    reference injection, rc (Li et al. [1]_ Fig. 1):
        L = [filter H, delay N~-n_H-m, gain kc] [C_i] [loop H, delay N~-n_H]
          = kc z^m C_i H z^-N~ / (1 - H z^-N~)
    plant-input injection (C.-X. Li et al. [2]_ Fig. 2), E = [C_i], M = [z^-m]:
        rc : L = [filter H, delay N~-n_H-m, gain kc]                      (CRC, beta = 0)
        mrc: L = [filter H, delay N~-n_H-m, gain kc (1-beta)] [loop D, delay N~-n_D, gain beta]
           = kc (1-beta) z^-(N~-m) H / (1 - beta D z^-N~)              (eq. 7, 11)

where ``D`` is the delay filter alone (1 when rounded: exactly C.-X. Li et al. [2]_'s MRC).

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
   nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
   delay filter", IEEE/ASME Trans. Mechatronics.
.. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a
   nanopositioning stage using modified repetitive control", IEEE T-ASE, 2015.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import signal

from ...errors import ProblemError
from ...factored import factors_from_values, factors_to_values
from ...filters.lagrange import lagrange_taps
from ...filters.lowpass import family_taps
from ...filters.thiran import delay_split, thiran
from ...harness import PluginLoop, Stage
from ...harness.gain_schedule import beta_schedule
from .fractional import vfd_taps

__all__ = ["Learning", "Filter", "ONE", "Composition", "delay_filter", "lowpass_filter",
           "dc_group_delay", "assemble", "compose", "compositions", "is_complete",
           "unit_f_loop"]


@dataclass(frozen=True)
class Learning:
    """A learning filter ``z^m C_i``: causal stages, lead ``m``, what it inverts."""

    kind: str
    stages: tuple
    m: int
    inverts: str
    info: dict = field(default_factory=dict)

    def response(self, omega) -> np.ndarray:
        """``C_i(e^{j omega})`` (without the lead).

        Parameters
        ----------
        omega : array_like
            Frequencies (rad/sample).
        """
        h = np.ones(np.size(omega), dtype=complex)
        for s in self.stages:
            h = h * s.frequency_response(omega)
        return h

    def to_values(self) -> dict:
        """JSON form (the ``learning`` entry of a scheme's values)."""
        out = {"kind": self.kind, "m": self.m, "inverts": self.inverts,
               "stages": [[s.b.tolist(), s.a.tolist()] for s in self.stages],
               "info": {k: v for k, v in self.info.items() if k not in ("taps", "b", "a")}}
        if any(s.factors is not None for s in self.stages):
            out["stage_factors"] = [None if s.factors is None else factors_to_values(s.factors)
                                    for s in self.stages]
        return out

    @classmethod
    def from_values(cls, v: dict) -> Learning:
        """Inverse of :meth:`to_values` (from stored JSON): a stage stored with its factors
        (``stage_factors``) is rebuilt from them, as the design computed it.

        Parameters
        ----------
        v : dict
            The output of :meth:`to_values`.
        """
        facs = v.get("stage_factors") or [None] * len(v["stages"])
        st = tuple(Stage.filter(b, a) if f is None else
                   Stage.from_factors("filter", *factors_from_values(f))
                   for (b, a), f in zip(v["stages"], facs, strict=True))
        return cls(v["kind"], st, int(v["m"]), v["inverts"], dict(v.get("info", {})))


@dataclass(frozen=True)
class Filter:
    """Causal ``b/a`` (powers of ``z^-1``) that stands for ``z^advance b/a``."""

    b: np.ndarray
    a: np.ndarray
    advance: int
    label: str

    def cascade(self, other: Filter) -> Filter:
        """The product of ``self`` and ``other`` (advances added).

        Parameters
        ----------
        other : Filter
        """
        return Filter(np.convolve(self.b, other.b), np.convolve(self.a, other.a),
                      self.advance + other.advance, f"{self.label}*{other.label}")


ONE = Filter(np.ones(1), np.ones(1), 0, "1")


def delay_filter(scheme, period: float, G=None, n1: int = -1) -> tuple[int, float, Filter]:
    """``(N~, d, D)``: the integer delay, the fractional delay and its filter.

    Parameters
    ----------
    scheme : SchemeSpec
    period : float
        ``N`` in samples.
    G : ndarray, optional
        Farrow matrix of F(z,d) (``vfd`` delays).
    n1 : int
        Index of the first tap of F(z,d).

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> delay_filter(SimpleNamespace(delay={"kind": "round"}), 45.4545)[:2]
    (45, 0.4545...)
    """
    kind = scheme.delay["kind"]
    if kind == "round":
        n = int(round(period))
        return n, period - n, ONE
    if kind == "lagrange":
        order = scheme.delay["order"]
        n = int(np.floor(period)) - (order - 1) // 2
        d = period - n
        return n, d, Filter(lagrange_taps(d, order), np.ones(1), 0, f"Lagrange{order}")
    if kind == "vfd":
        n = int(np.floor(period))
        d = period - n
        return n, d, Filter(vfd_taps(G, d), np.ones(1), -n1, "F(z,d)")
    order = scheme.delay["order"]
    n, d = delay_split(period, order)
    b, a = thiran(d, order)
    return int(n), float(d), Filter(np.asarray(b, float), np.asarray(a, float), 0,
                                    f"Thiran{order}")


def lowpass_filter(scheme, fs_hz: float) -> Filter:
    """The low-pass of ``scheme`` as a causal filter with its advance.

    Parameters
    ----------
    scheme : SchemeSpec
    fs_hz : float
        Sampling rate (Hz).
    """
    lp = scheme.lowpass
    kind = lp["kind"]
    if kind == "none":
        return ONE
    if kind == "family":
        return Filter(family_taps(lp["a"], lp["i"]), np.ones(1), lp["i"], "q")
    if kind == "fir":
        half = np.asarray(lp["half_taps"], dtype=float)
        return Filter(np.concatenate([half[:0:-1], half]), np.ones(1), half.size - 1, "q_fir")
    if lp["cutoff_hz"] >= fs_hz / 2:
        raise ProblemError(f"expected a cutoff below fs/2 = {fs_hz / 2:g} Hz, got "
                           f"{lp['cutoff_hz']:g}", key=f"{scheme.key}.lowpass.cutoff_hz")
    b, a = signal.butter(lp["order"], lp["cutoff_hz"], fs=fs_hz)
    return Filter(b, a, 0, f"Butterworth{lp['order']}")


def dc_group_delay(fil: Filter) -> float:
    """``-d phase/d omega`` at DC of ``b/a`` in samples: ``sum n b_n/sum b_n - sum n a_n/sum a_n``.

    Parameters
    ----------
    fil : Filter

    Examples
    --------
    >>> dc_group_delay(Filter(np.array([0.5, 0.5]), np.ones(1), 0, "avg"))
    0.5
    """
    n_b, n_a = np.arange(fil.b.size), np.arange(fil.a.size)
    return float(n_b @ fil.b / fil.b.sum() - n_a @ fil.a / fil.a.sum())


@dataclass
class Composition:
    """One scheme at one scan frequency: the loop and the pieces its certificate needs.

    ``parts`` holds what the loop is rebuilt from: ``plant``, ``controller``, the delay
    filter ``delay_filter`` (alone: the MRC loop stage), ``lowpass``, ``fs_hz`` and the
    low-pass ``delay_offset`` (samples); ``h`` is their cascade ``H``, ``n_int`` and ``d`` the
    integer and fractional delays of the period ``N = periods fs/f_d``.
    """

    scheme: object
    scan_hz: float
    period: float
    n_int: int
    d: float
    learning: Learning
    h: Filter
    loop: PluginLoop
    parts: dict
    G: np.ndarray | None = None
    vfd_design: dict | None = None

    def build(self, n: int | None = None) -> PluginLoop:
        """The loop, with the MRC beta schedule over ``n`` samples when given.

        Parameters
        ----------
        n : int, optional
            Samples of the run.
        """
        if n is None or self.scheme.internal_model["kind"] != "mrc":
            return self.loop
        return assemble(self, n)


def _stage_defs(c: Composition, beta):
    """Stage definitions ``(kind, filter, delay, gain)`` of the RC chain."""
    sch = c.scheme
    im = sch.internal_model
    kc, m = im["kc"], c.learning.m
    h = c.h
    num_delay = c.n_int - h.advance - m
    if num_delay < 0:
        raise ProblemError(
            f"the period N~ = {c.n_int} samples at {c.scan_hz:g} Hz is shorter than the lead "
            f"m = {m} plus the filter advance {h.advance}: lower the learning delay or the "
            "filter length", key=f"{sch.key}.learning.delay")
    defs = []
    if sch.inject == "reference":
        defs.append(("filter", h, num_delay, kc))
        defs += [("raw", s, None, None) for s in c.learning.stages]
        defs.append(("loop", h, c.n_int - h.advance, 1.0))
    elif im["kind"] == "rc":
        defs.append(("filter", h, num_delay, kc))
    else:
        b = np.asarray(beta, dtype=float)
        defs.append(("filter", h, num_delay, kc * (1.0 - b)))
        dfil = c.parts["delay_filter"]
        defs.append(("loop", dfil, c.n_int - dfil.advance, b))
    return defs


def _make(defs, key="scheme"):
    """Harness stages of the definitions of :func:`_stage_defs`."""
    out = []
    for kind, fil, delay, gain in defs:
        if kind == "raw":
            out.append(fil)
            continue
        if kind == "loop" and delay < 1:
            raise ProblemError(f"the internal-model delay is {delay} < 1 sample",
                               key=f"{key}.delay")
        out.append(Stage(kind, fil.b, fil.a, delay=int(delay), gain=gain))
    return out


def assemble(c: Composition, n: int | None = None) -> PluginLoop:
    """The :class:`PluginLoop` of ``c`` (with the MRC beta schedule over ``n`` samples).

    Parameters
    ----------
    c : Composition
    n : int, optional
        Samples of the run.
    """
    sch = c.scheme
    im = sch.internal_model
    beta = im.get("beta", 0.0)
    if n is not None and im["kind"] == "mrc":
        beta = beta_schedule(n, int(round(c.period)), beta, im["schedule_cycles"])
    rc = _make(_stage_defs(c, beta), key=sch.key)
    baseline = c.parts["baseline"]
    if sch.inject == "reference":
        return baseline.with_rc(rc)
    return baseline.with_rc(rc, inject="plant_input", rc_input=list(c.learning.stages),
                            rc_feedback=[Stage.filter(delay=c.learning.m)])


def unit_f_loop(baseline: PluginLoop, scheme, learning: Learning) -> PluginLoop:
    """The scheme's loop with F(z,d) (or the delay filter) replaced by 1 and a short period.

    Its small-gain function is the F-independent factor ``g(omega)`` of the real one:
    ``|h - N_f Gamma| = |F| g`` because F multiplies both ``h`` and ``N_f`` (or ``h = 0``),
    and the period only adds a common phase.

    Parameters
    ----------
    baseline : PluginLoop
        The PI loop.
    scheme : SchemeSpec
    learning : Learning
        Its learning filter.
    """
    lp = lowpass_filter(scheme, baseline.fs_hz)
    n_int = learning.m + lp.advance + 2
    c = Composition(scheme=scheme, scan_hz=float("nan"), period=float(n_int), n_int=n_int,
                    d=0.0, learning=learning, h=lp, loop=None,
                    parts={"baseline": baseline, "delay_filter": ONE, "lowpass": lp})
    return assemble(c)


def compose(st, scheme, scan_hz: float, *, learning: Learning, G=None,
            vfd_design: dict | None = None) -> Composition:
    """Assemble ``scheme`` at ``scan_hz`` from its designed parts (see the module docstring).

    ``st`` is the task's :class:`~.setup.Setup` (its ``baseline`` and ``fs_hz``); the parts
    are designed by :mod:`.components` or read back from stored values
    (:func:`compositions`), so a design and its JSON values give the same loop.

    Parameters
    ----------
    st : Setup
    scheme : SchemeSpec
    scan_hz : float
        Scan frequency (Hz).
    learning : Learning
        The scheme's learning filter.
    G : ndarray, optional
        Farrow matrix of F(z,d) (``vfd`` delays).
    vfd_design : dict, optional
        The F(z,d) design record, kept on the composition.

    Raises
    ------
    synth.ProblemError
        A period too short for the lead and the filter advances; plant-input injection
        without a lead.
    """
    fs = st.fs_hz
    period = scheme.periods * fs / scan_hz
    if scheme.inject == "plant_input" and learning.m < 1:
        raise ProblemError("plant-input injection needs a lead m >= 1 (M = z^-m is strictly "
                           f"causal), got m = {learning.m}", key=f"{scheme.key}.learning")
    n1 = scheme.vfd.filter.n1 if scheme.vfd is not None else -1
    lp = lowpass_filter(scheme, fs)
    offset = dc_group_delay(lp) if scheme.lowpass.get("delay_offset") == "group_delay" else 0.0
    n_int, d, dfil = delay_filter(scheme, period - offset, G, n1)
    c = Composition(scheme=scheme, scan_hz=float(scan_hz), period=period, n_int=n_int, d=d,
                    learning=learning, h=dfil.cascade(lp), loop=None,
                    parts={"baseline": st.baseline, "delay_filter": dfil, "lowpass": lp,
                           "delay_offset": offset},
                    G=None if G is None else np.asarray(G, float), vfd_design=vfd_design)
    c.loop = assemble(c)
    return c


def is_complete(scheme, v: dict) -> bool:
    """Whether stored scheme values ``v`` hold every designed part (no failed solve).

    Parameters
    ----------
    scheme : SchemeSpec
    v : dict
        The scheme's stored values.
    """
    return v["learning"] is not None and (scheme.vfd is None or v["G"] is not None)


def compositions(st, values: dict) -> dict:
    """``{scheme: {scan_hz: Composition}}`` of stored ``values`` (plain JSON types).

    Schemes whose learning filter or F(z,d) failed (``None`` in ``values``) are left out.

    Parameters
    ----------
    st : Setup
    values : dict
        The designed values.
    """
    out = {}
    for sch, v in zip(st.spec.schemes, values["schemes"], strict=True):
        if not is_complete(sch, v):
            continue
        lf = Learning.from_values(v["learning"])
        G = None if v["G"] is None else np.asarray(v["G"], float)
        out[sch.name] = {scan: compose(st, sch, scan, learning=lf, G=G,
                                       vfd_design=v.get("vfd_design"))
                         for scan in st.spec.scan_hz}
    return out
