"""Builders that turn named components into harness :class:`~synth.harness.Stage` chains.

Four kinds of part, each interchangeable:

* **learning filter** -- ``zpetc`` (seed 000 eq. 17-18 on the closed loop ``T`` with the
  ``beta`` normalisation, seed 001 eq. 5 on the plant ``P`` with the ``B_u(1)^2`` one) or
  ``fir_inverse`` (seed 004: an FIR fitted to the ETFE of a white-noise experiment on the
  baseline closed loop -- ``T`` for reference injection, ``P = (y/d)/(u_t/d)`` from a
  plant-input experiment for plant-input injection).  Either gives causal stages ``C_i``
  and the phase lead ``m`` of ``z^m C_i``.
* **delay** (the fractional part of the period ``N = periods fs/f_d``) -- ``round``
  (``N~ = round(N)``), ``lagrange`` (eq. 24-25, ``N~ = floor(N) - floor((M-1)/2)``),
  ``vfd`` (F(z,d) of the ``vfd`` task, ``N~ = floor(N)``), ``thiran`` (all-pass, seed 003
  Sec. 4.2.2 / ref. 45).
* **low-pass** -- ``none``, ``family`` (``(a z^-1 + b + a z)^i``, seed 001 eq. 10),
  ``fir`` (zero-phase, mrc_lowpass's general FIR), ``butterworth`` (seed 003's ``Q(s)``,
  digital by the bilinear transform with prewarping at its cutoff; with ``delay_offset =
  "group_delay"`` the delay line is shortened by its DC group delay ``delta``, seed 003
  Sec. 4.2.2's ``tau_p - delta``, and the delay part splits ``N - delta``).
* **internal model** -- ``rc`` and ``mrc``.

With ``H = delay x low-pass`` (causal taps ``b_H / a_H`` advanced by ``n_H`` samples) the
RC paths are (``Stage`` chains; ``z^m`` is absorbed into the numerator delay)::

    reference injection, rc (seed 000 Fig. 1):
        L = [filter H, delay N~-n_H-m, gain kc] [C_i] [loop H, delay N~-n_H]
          = kc z^m C_i H z^-N~ / (1 - H z^-N~)
    plant-input injection (seed 001 Fig. 2), E = [C_i], M = [z^-m]:
        rc : L = [filter H, delay N~-n_H-m, gain kc]                      (CRC, beta = 0)
        mrc: L = [filter H, delay N~-n_H-m, gain kc (1-beta)] [loop D, delay N~-n_D, gain beta]
           = kc (1-beta) z^-(N~-m) H / (1 - beta D z^-N~)              (eq. 7, 11)

where ``D`` is the delay filter alone (1 when rounded: exactly seed 001's MRC).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import signal

from ...errors import ProblemError
from ...harness import PluginLoop, Stage, simulate
from ...lti import feedback, fir_response, zpetc
from ..continuous_rc.digital import delay_split, thiran
from ..fir_inverse.fit import (
    fit_elementwise,
    fit_elementwise_cvxpy,
    fit_joint,
    fit_joint_cvxpy,
    window_taps,
)
from ..fir_inverse.identify import etfe
from ..mrc_lowpass.core import family_taps
from ..mrc_lowpass.spec import beta_schedule
from ..vfd.schemes import lagrange_taps
from .fractional import design_combined, design_wls, vfd_taps

__all__ = ["Learning", "Filter", "Composition", "learning_filter", "delay_filter",
           "lowpass_filter", "compose"]


@dataclass(frozen=True)
class Learning:
    """A learning filter ``z^m C_i``: causal stages, lead ``m``, what it inverts."""

    kind: str
    stages: tuple
    m: int
    inverts: str
    info: dict = field(default_factory=dict)

    def response(self, omega) -> np.ndarray:
        """``C_i(e^{j omega})`` (without the lead)."""
        h = np.ones(np.size(omega), dtype=complex)
        for s in self.stages:
            h = h * s.frequency_response(omega)
        return h


@dataclass(frozen=True)
class Filter:
    """Causal ``b/a`` (powers of ``z^-1``) that stands for ``z^advance b/a``."""

    b: np.ndarray
    a: np.ndarray
    advance: int
    label: str

    def cascade(self, other: Filter) -> Filter:
        return Filter(np.convolve(self.b, other.b), np.convolve(self.a, other.a),
                      self.advance + other.advance, f"{self.label}*{other.label}")


ONE = Filter(np.ones(1), np.ones(1), 0, "1")


# -- learning filters ----------------------------------------------------------------------
def _identify(loop: PluginLoop, learn: dict, inverts: str):
    """White-noise experiment on the baseline loop and its ETFE (seed 004 Sec. IV, eq. 4-6)."""
    rng = np.random.default_rng(learn["seed"])
    n = learn["record_samples"]
    x = rng.standard_normal(n)
    fs = loop.fs_hz
    if inverts == "T":
        clean = simulate(loop, x).y
        sigma = np.std(clean) / 10 ** (learn["snr_db"] / 20)
        noise = sigma * rng.standard_normal(n)
        res = simulate(loop, x, noise=noise)
        est = etfe(x[None, :, None], (res.y + noise)[None, :, None], fs_hz=fs,
                   frequency_samples=learn["frequency_samples"])
        return est.omega, est.G[:, 0, 0]
    clean = simulate(loop, np.zeros(n), d_in=x).y
    sigma = np.std(clean) / 10 ** (learn["snr_db"] / 20)
    noise = sigma * rng.standard_normal(n)
    res = simulate(loop, np.zeros(n), d_in=x, noise=noise)
    k = learn["frequency_samples"]
    ey = etfe(x[None, :, None], (res.y + noise)[None, :, None], fs_hz=fs, frequency_samples=k)
    eu = etfe(x[None, :, None], (res.u + x)[None, :, None], fs_hz=fs, frequency_samples=k)
    return ey.omega, ey.G[:, 0, 0] / eu.G[:, 0, 0]


def learning_filter(spec, scheme, baseline: PluginLoop, *, method: str = "cvxpy",
                    solver: str = "CLARABEL", solver_options=None) -> Learning:
    """The learning filter of ``scheme`` (see the module docstring).

    The FIR fit is seed 004's least squares through CVXPY (``method="cvxpy"``) or its QR /
    Cholesky closed form (``"closed_form"``) -- the ``fir_inverse`` task's functions.
    """
    learn = scheme.learning
    inverts = "T" if scheme.inject == "reference" else "P"
    if learn["kind"] == "zpetc":
        target = feedback(spec.plant, _pi(spec)) if inverts == "T" else spec.plant
        inv = zpetc(target, normalisation=learn["normalisation"])
        return Learning("zpetc", (Stage.filter(inv.b, inv.a),), inv.m, inverts,
                        {"n_u": inv.n_u, "r": inv.r, "scale": inv.scale,
                         "normalisation": inv.normalisation,
                         "b": inv.b.tolist(), "a": inv.a.tolist()})
    omega, g = _identify(baseline, learn, inverts)
    p, q = learn["taps"], learn["delay"]
    cvx = dict(solver=solver, solver_options=solver_options)
    if learn["fit"] == "joint":
        fit = (fit_joint_cvxpy(omega, g[:, None, None], p, q, **cvx) if method == "cvxpy"
               else fit_joint(omega, g[:, None, None], p, q))
    else:
        h = (1.0 / g)[:, None, None]
        fit = (fit_elementwise_cvxpy(omega, h, p, q, **cvx) if method == "cvxpy"
               else fit_elementwise(omega, h, p, q))
    if fit.taps is None:
        raise ProblemError(f"the FIR fit returned {fit.status}", key=f"{scheme.key}.learning")
    taps = window_taps(fit.taps[0, 0], q, learn["window"])
    resid = np.abs(1.0 - np.exp(1j * omega * q) * fir_response(taps, omega) * g)
    return Learning("fir_inverse", (Stage.filter(taps),), q, inverts,
                    {"taps": taps.tolist(), "delay": q, "fit": learn["fit"],
                     "window": learn["window"], "etfe_points": int(omega.size),
                     "estimate_residual_max": float(np.max(resid))})


def _pi(spec):
    from ...lti import pi_controller

    return pi_controller(spec.kp, spec.ki, spec.fs_hz)


# -- delay and low-pass ----------------------------------------------------------------------
def delay_filter(scheme, period: float, G=None, n1: int = -1) -> tuple[int, float, Filter]:
    """``(N~, d, D)``: the integer delay, the fractional delay and its filter."""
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
    """The low-pass of ``scheme`` as a causal filter with its advance."""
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

    Examples
    --------
    >>> dc_group_delay(Filter(np.array([0.5, 0.5]), np.ones(1), 0, "avg"))
    0.5
    """
    n_b, n_a = np.arange(fil.b.size), np.arange(fil.a.size)
    return float(n_b @ fil.b / fil.b.sum() - n_a @ fil.a / fil.a.sum())


# -- the loop ----------------------------------------------------------------------------------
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
        """The loop, with the MRC beta schedule over ``n`` samples when given."""
        if n is None or self.scheme.internal_model["kind"] != "mrc":
            return self.loop
        return _assemble(self, n)


def _stage_defs(c: Composition, beta):
    """Stage definitions ``(kind, filter, delay, gain, has_F)`` of the RC chain."""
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
    has_f = sch.delay["kind"] == "vfd"
    defs = []
    if sch.inject == "reference":
        defs.append(("filter", h, num_delay, kc, has_f))
        defs += [("raw", s, None, None, False) for s in c.learning.stages]
        defs.append(("loop", h, c.n_int - h.advance, 1.0, has_f))
    elif im["kind"] == "rc":
        defs.append(("filter", h, num_delay, kc, has_f))
    else:
        b = np.asarray(beta, dtype=float)
        defs.append(("filter", h, num_delay, kc * (1.0 - b), has_f))
        dfil = c.parts["delay_filter"]
        defs.append(("loop", dfil, c.n_int - dfil.advance, b, has_f))
    return defs


def _make(defs, key="scheme"):
    """Harness stages of the definitions of :func:`_stage_defs`."""
    out = []
    for kind, fil, delay, gain, _has_f in defs:
        if kind == "raw":
            out.append(fil)
            continue
        b = fil.b
        if kind == "loop" and delay < 1:
            raise ProblemError(f"the internal-model delay is {delay} < 1 sample",
                               key=f"{key}.delay")
        out.append(Stage(kind, b, fil.a, delay=int(delay), gain=gain))
    return out


def _assemble(c: Composition, n: int | None = None) -> PluginLoop:
    sch = c.scheme
    im = sch.internal_model
    beta = im.get("beta", 0.0)
    if n is not None and im["kind"] == "mrc":
        per = int(round(c.period))
        beta = beta_schedule(n, per, beta, im["schedule_cycles"])
    defs = _stage_defs(c, beta)
    rc = _make(defs, key=sch.key)
    base = dict(fs_hz=c.parts["fs_hz"])
    if sch.inject == "reference":
        return PluginLoop(c.parts["plant"], c.parts["controller"], rc, **base)
    return PluginLoop(c.parts["plant"], c.parts["controller"], rc, inject="plant_input",
                      rc_input=list(c.learning.stages),
                      rc_feedback=[Stage.filter(delay=c.learning.m)], **base)


def compose(spec, scheme, scan_hz: float, *, baseline: PluginLoop, learning: Learning,
            solver: str = "CLARABEL", solver_options=None, vfd_cache: dict | None = None
            ) -> Composition:
    """Assemble ``scheme`` at ``scan_hz`` (see the module docstring)."""
    fs = spec.fs_hz
    period = scheme.periods * fs / scan_hz
    if scheme.inject == "plant_input" and learning.m < 1:
        raise ProblemError("plant-input injection needs a lead m >= 1 (M = z^-m is strictly "
                           f"causal), got m = {learning.m}", key=f"{scheme.key}.learning")
    G, vdesign, n1 = None, None, -1
    if scheme.delay["kind"] == "vfd":
        from .certify import f_independent_factor

        n1 = scheme.vfd.n1
        G, vdesign = _vfd_filter(spec, scheme, learning, baseline, period,
                                 f_independent_factor, solver, solver_options, vfd_cache)
    lp = lowpass_filter(scheme, fs)
    offset = dc_group_delay(lp) if scheme.lowpass.get("delay_offset") == "group_delay" else 0.0
    n_int, d, dfil = delay_filter(scheme, period - offset, G, n1)
    h = dfil.cascade(lp)
    c = Composition(scheme=scheme, scan_hz=float(scan_hz), period=period, n_int=n_int, d=d,
                    learning=learning, h=h, loop=None,
                    parts={"plant": spec.plant, "controller": _pi(spec), "delay_filter": dfil,
                           "lowpass": lp, "fs_hz": fs, "delay_offset": offset},
                    G=G, vfd_design=vdesign)
    c.loop = _assemble(c)
    return c


def unit_f_loop(spec, scheme, learning: Learning) -> PluginLoop:
    """The scheme's loop with F(z,d) (or the delay filter) replaced by 1 and a short period.

    Its small-gain function is the F-independent factor ``g(omega)`` of the real one:
    ``|h - N_f Gamma| = |F| g`` because F multiplies both ``h`` and ``N_f`` (or ``h = 0``),
    and the period only adds a common phase.
    """
    lp = lowpass_filter(scheme, spec.fs_hz)
    n_int = learning.m + lp.advance + 2
    c = Composition(scheme=scheme, scan_hz=float("nan"), period=float(n_int), n_int=n_int,
                    d=0.0, learning=learning, h=lp, loop=None,
                    parts={"plant": spec.plant, "controller": _pi(spec), "delay_filter": ONE,
                           "lowpass": lp, "fs_hz": spec.fs_hz})
    return _assemble(c)


def _vfd_filter(spec, scheme, learning, baseline, period, factor_fn, solver, solver_options,
                cache):
    """F(z,d): the seed 000 WLS design (task ``vfd``) or the combined-loop redesign."""
    v = scheme.vfd
    key = (scheme.name, v)
    if cache is not None and key in cache:
        return cache[key]
    if v.design == "wls":
        G = design_wls(v)
        out = (G, {"design": "wls", "status": "optimal"})
    else:
        fac = factor_fn(spec, scheme, learning)
        res = design_combined(v, fac, solver=solver, solver_options=solver_options)
        if res["G"] is None:
            raise ProblemError(f"the combined F(z,d) design is {res['status']}: no filter of "
                               f"length {v.length} meets small_gain_bound = "
                               f"{v.small_gain_bound}", key=f"{scheme.key}.delay")
        out = (res["G"], {k: res[k] for k in ("status", "objective", "rounds", "converged",
                                               "constrained_points", "worst", "seconds")}
               | {"design": "combined"})
    if cache is not None:
        cache[key] = out
    return out
