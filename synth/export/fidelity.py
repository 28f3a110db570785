"""Does an export in a given format still realise the certified loop?  Two answers.

1. **The rounded-coefficient certificate.**  The small-gain function ``rho`` of the plug-in
   loop (:func:`synth.harness.small_gain`) evaluated with every stage as the engine stores it:
   its sections and taps rounded to the format, on 65 537 frequencies in ``[0, pi]``, beside
   the same ``rho`` of the unrounded stages; and every rounded section's poles inside the
   unit circle.  A scheme with ``F(z,d)`` is certified at the exported ``d``.
2. **The deviation of the correction.**  The engine in the format is run on the harness's own
   error (and plant input) over the evaluation's scan -- the compiled C where a compiler is
   present, else its emulation (:mod:`synth.export.emulate`) -- and compared with the
   harness's ``u_rc``, against a tolerance derived from the format's precision and the loop's
   gains, the sum of three terms: the effect of the stored coefficients, computed exactly
   (the loop with the rounded coefficients run in double precision: the change the
   certificate above has judged); :data:`NOISE_SIGMAS` standard deviations of the rounding
   noise of the format's arithmetic, each rounding propagated to ``u_rc`` through the l2
   norm of the loop's impulse response from where it is made (:func:`roundoff_noise`); and
   twice the distance between the double-precision realisation and the harness itself (the
   harness runs direct forms: no export can be checked more finely than the harness agrees
   with exact arithmetic).  A tolerance above :data:`TOLERANCE_CAP` of the correction's peak
   is a refusal: the format cannot realise that loop.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from ..harness import Stage
from ..harness.small_gain import rc_parts
from .emulate import points, run_fixed, run_float
from .numeric import Format, Target, quantise
from .program import Program, build_program

__all__ = ["Fidelity", "loop_peaks", "roundoff_noise", "rounded_certificate", "assess", "CERT_GRID",
           "NOISE_SIGMAS", "TOLERANCE_CAP"]

#: Frequencies of the rounded-coefficient certificate (denser than any task's design grid).
CERT_GRID = np.linspace(0.0, np.pi, 65537)


class _Rounded(Stage):
    """A harness stage whose response is its realisation's, with stored coefficients."""

    def __init__(self, kind, r, fir, sos, gain, delay):
        super().__init__(kind, delay=delay, gain=gain)
        self._r, self._fir, self._sos = r, fir, sos

    def _open(self, omega, gain):
        g = self.final_gain if gain is None else float(gain)
        return g * self._r.response(omega, fir=self._fir, sos=self._sos)


def _stage_tables(program: Program, rounded: dict, s: int):
    st = program.stages
    key = "taps" if st["farrow"][s] >= 0 else "coef"
    b0, nb = int(st["b_off"][s]), int(st["nb"][s])
    c0, nsec = int(st["sec_off"][s]), int(st["nsec"][s])
    fir = rounded[key][b0:b0 + nb]
    sos = rounded["sos"][c0:c0 + 5 * nsec].reshape(-1, 5)
    sch = int(st["sched"][s])
    if sch >= 0:
        o, c = int(program.sched_off[sch]), int(program.sched_cnt[sch])
        gain = float(rounded["knot_values"][o + c - 1])
    else:
        gain = float(rounded["gain"][s])
    return fir, sos, gain


def rounded_loop(chain, program: Program, rounded: dict, only: int | None = None):
    """The chain's :class:`~synth.harness.PluginLoop` with its stages as the engine stores
    them (``rounded``: :attr:`synth.export.numeric.Target.rounded`); ``only``: round that
    stage alone."""
    chains = {"rc_feedback": [], "rc_input": [], "rc": []}
    exact = {"coef": program.coef, "taps": program.taps0, "sos": program.sos,
             "gain": program.stages["gain"], "knot_values": program.knot_values}
    for s, (name, r) in enumerate(zip(program.names, program.realisations, strict=False)):
        tab = rounded if only is None or only == s else exact
        fir, sos, gain = _stage_tables(program, tab, s)
        chains[name.split("[")[0]].append(_Rounded(r.kind, r, fir, sos, gain, r.delay))
    loop = copy.copy(chain.loop)
    loop.rc, loop.rc_input = tuple(chains["rc"]), tuple(chains["rc_input"])
    loop.rc_feedback = tuple(chains["rc_feedback"]) if chain.loop.rc_feedback else None
    return loop


def rounded_certificate(chain, program: Program, target: Target) -> dict:
    """``rho`` of the loop as stored in ``target`` beside ``rho`` of the design's stages.

    Parameters
    ----------
    chain : synth.export.rc_chain.RCChain
    program : Program
    target : Target

    Returns
    -------
    dict
        ``rho_design``, ``rho_rounded`` (worst values), ``omega`` (where the rounded one is
        worst, rad/sample), ``max_pole`` (largest rounded section pole radius),
        ``passed`` (``rho_rounded < 1`` and every pole inside), ``stage`` (for a failed
        certificate, the name of the stage whose rounding alone raises ``rho`` most; else
        None).
    """
    w = CERT_GRID
    b = chain.loop.baseline_responses(w)  # the baseline is not rounded: computed once
    yw, uw = (b["T0"], b["U0"]) if chain.loop.inject == "reference" else (b["Pd"], b["Su"])

    def rho(loop):
        h, nf, e, m = rc_parts(loop, w)
        return np.abs(h - nf * (e * yw - m * uw))

    rho0 = rho(chain.loop)
    rho_r = rho(rounded_loop(chain, program, target.rounded))
    sos = target.rounded["sos"].reshape(-1, 5)
    radii = [np.max(np.abs(np.roots([1.0, a1, a2]))) for _, _, _, a1, a2 in sos
             if (a1, a2) != (0.0, 0.0)]
    max_pole = float(max(radii, default=0.0))
    i = int(np.argmax(rho_r))
    passed = bool(rho_r[i] < 1.0 and max_pole < 1.0)
    stage = None
    if not passed:  # the stage whose rounding alone raises rho most: what a refusal names
        worst = [float(np.max(rho(rounded_loop(chain, program, target.rounded, s))))
                 for s in range(program.n_stages)]
        stage = program.names[int(np.argmax(worst))]
    return {"rho_design": float(np.max(rho0)), "rho_rounded": float(rho_r[i]),
            "omega": float(w[i]), "max_pole": max_pole, "passed": passed, "stage": stage}


def _impulse_norms(program: Program, n: int) -> dict:
    """``{(stage, point): l2 norm}`` of the response of ``u_rc`` to a unit impulse at each
    rounding point (and ``"input"``: at the error), over ``n`` samples, every scheduled gain
    held at its largest value."""
    held = program.knot_values.copy()
    for s, c in zip(program.sched_off, program.sched_cnt, strict=False):
        held[s:s + c] = np.max(np.abs(held[s:s + c]))
    zero = np.zeros(n)
    tab = {"knot_values": held}
    out = {p: float(np.linalg.norm(run_float(program, zero, inject=p, tables=tab)))
           for p in points(program)}
    out["input"] = float(np.linalg.norm(run_float(program, np.r_[1.0, zero[1:]], tables=tab)))
    return out


def loop_peaks(program: Program, e, u_t=None):
    """``(peaks, signal_peak)``: :func:`~synth.export.emulate.run_float`'s ``peaks`` on the
    excitation, and the largest signal of the loop, the excitation included.

    Parameters
    ----------
    program : Program
    e, u_t : array_like
        The excitation.
    """
    _, peaks = run_float(program, e, u_t, track=True)
    top = float(max(np.max(peaks[:, :, 1]), np.max(np.abs(e)),
                    0.0 if u_t is None else np.max(np.abs(u_t))))
    return peaks, top


def roundoff_noise(program: Program, target: Target, e, u_t=None, *, peaks=None) -> dict:
    """The standard deviation of ``u_rc``'s error from the format's arithmetic.

    The rounding-noise model of fixed- and floating-point filters (Jackson; Oppenheim and
    Schafer, *Discrete-Time Signal Processing*, sec. 6.9): each rounding an independent
    error, uniform over one unit of the result -- fixed point: variance ``2^-2F / 12`` at
    each FIR output, section output and gain product; floating point: at most ``u |x|`` for
    each of the ``n_p`` operations at a point, ``|x|`` bounded by ``S_p`` the largest sum of
    the magnitudes of the terms rounded there, variance ``n_p (u S_p)^2 / 3`` -- reaching
    ``u_rc`` through the l2 norm ``g_p`` of the impulse response from the point:
    ``sigma^2 = sum_p g_p^2 var_p``, plus the input's rounding.

    Parameters
    ----------
    program : Program
    target : Target
    e, u_t : array_like
        The excitation (the harness's error and plant input).
    peaks : ndarray, optional
        :func:`loop_peaks`'s on that excitation (computed when not given).

    Returns
    -------
    dict
        ``sigma`` and ``stage`` (the name of the stage contributing most).
    """
    fmt = target.fmt
    e = np.asarray(e, float)
    if peaks is None:
        peaks = loop_peaks(program, e, u_t)[0]
    norms = _impulse_norms(program, e.size)
    nb = program.stages["nb"]
    u = fmt.unit_roundoff
    fixed_var = 2.0 ** (-2 * target.frac) / 12.0
    per_stage = np.zeros(program.n_stages)
    for (s, p), g in ((k, v) for k, v in norms.items() if k != "input"):
        col = 0 if p == -1 else (1 if p == -2 else 2 + p)
        n_ops = {0: max(int(nb[s]), 1), 1: 2}.get(col, 7)
        var = n_ops * (u * peaks[s, col, 0]) ** 2 / 3.0 if fmt.kind == "float" else fixed_var
        per_stage[s] += g * g * var
    var_in = (u * np.max(np.abs(e))) ** 2 / 3.0 if fmt.kind == "float" else fixed_var
    sigma = float(np.sqrt(per_stage.sum() + norms["input"] ** 2 * var_in))
    return {"sigma": sigma, "stage": program.names[int(np.argmax(per_stage))]}


#: The rounding noise allowed: this many standard deviations of :func:`roundoff_noise`.
NOISE_SIGMAS = 8.0
#: A format whose tolerance exceeds this fraction of the correction's peak is refused: it
#: cannot realise the loop to within 1 %, whatever one run happens to show.
TOLERANCE_CAP = 1e-2


@dataclass
class Fidelity:
    """One export's numbers (see the module docstring).

    Attributes
    ----------
    fmt : str
    certificate : dict
        :func:`rounded_certificate`.
    deviation_abs, deviation_rel : float
        The worst ``|u_rc(export) - u_rc(harness)|``, and over ``max |u_rc(harness)|``.
    tolerance_abs, tolerance_rel : float
    reference_abs : float
        The double-precision realisation against the harness.
    coefficients_abs : float
        The rounded coefficients' own effect (in double precision) against the harness.
    sigma_abs : float
        :func:`roundoff_noise`'s standard deviation.
    bound_stage : str
        The stage contributing most to the rounding noise.
    saturated : dict
        Fixed point: ``{stage: samples}`` that saturated.
    engine : str
        ``"C (cc)"`` or ``"emulation"``: what produced the deviation.
    emulation_abs : float
        The emulation's deviation (equal to ``deviation_abs`` when the C ran: bit-true).
    program, target : Program, Target
        The realised loop and its stored coefficients.
    """

    fmt: str
    certificate: dict
    deviation_abs: float
    deviation_rel: float
    tolerance_abs: float
    tolerance_rel: float
    reference_abs: float
    coefficients_abs: float
    sigma_abs: float
    bound_stage: str
    saturated: dict
    engine: str
    emulation_abs: float = float("nan")
    program: Program | None = None
    target: Target | None = None

    @property
    def passed(self) -> bool:
        return self.refusal() is None

    def refusal(self) -> str | None:
        """Why the export is refused (naming the stage and the number), or None."""
        c = self.certificate
        if not c["passed"]:
            return (f"{self.fmt}: the rounded coefficients fail the certificate: rho = "
                    f"{c['rho_rounded']:.6g} (design {c['rho_design']:.6g}), largest section "
                    f"pole {c['max_pole']:.6g}; stage {c['stage']} moves it most")
        if self.saturated:
            s, n = next(iter(self.saturated.items()))
            return f"{self.fmt}: stage {s} saturates at {n} samples of the evaluation's scan"
        if self.tolerance_rel > TOLERANCE_CAP:
            return (f"{self.fmt}: the format cannot realise this loop to "
                    f"{TOLERANCE_CAP:g} of its correction: the tolerance from its rounding "
                    f"is {self.tolerance_rel:.3g} relative; stage {self.bound_stage} "
                    "contributes most to the rounding noise")
        if self.deviation_abs > self.tolerance_abs:
            return (f"{self.fmt}: the correction deviates from the harness by "
                    f"{self.deviation_rel:.3g} relative ({self.deviation_abs:.3g} absolute), "
                    f"above the tolerance {self.tolerance_rel:.3g}; stage {self.bound_stage} "
                    "contributes most to the rounding")
        return None


def prepare(chain, fmt: Format, e, u_t=None):
    """``(program, target, noise)``: the chain realised, quantised to ``fmt`` for the
    excitation's signal levels, and :func:`roundoff_noise`.

    Parameters
    ----------
    chain : synth.export.rc_chain.RCChain
    fmt : Format
    e, u_t : array_like
        The excitation.
    """
    program = build_program(chain)
    peaks, top = loop_peaks(program, np.asarray(e, float), u_t)
    target = quantise(program, fmt, signal_peak=top if fmt.kind == "fixed" else 1.0)
    return program, target, roundoff_noise(program, target, e, u_t, peaks=peaks)


def _emulated(program: Program, target: Target, e, u_t=None):
    """``(u_rc, saturated)`` of the engine in ``target``'s format, by emulation."""
    if target.fmt.kind == "float":
        return run_float(program, e, u_t, dtype=target.fmt.dtype, tables=target.tables), {}
    out, sat = run_fixed(program, target, target.to_words(e),
                         None if u_t is None else target.to_words(u_t))
    return target.from_words(out), {program.names[s]: int(n) for s, n in enumerate(sat) if n}


def assess(chain, fmt: Format, e, u_t, u_rc, *, engine=None) -> Fidelity:
    """The :class:`Fidelity` of ``chain`` exported in ``fmt``, on the harness's run.

    Parameters
    ----------
    chain : synth.export.rc_chain.RCChain
    fmt : Format
    e, u_t, u_rc : array_like
        The harness's error, plant input and correction over the evaluation's scan.
    engine : callable, optional
        ``(program, target, e, u_t) -> (u_rc, saturated)`` of the compiled C; default the
        emulation (which runs in any case: ``emulation_abs`` is its deviation, and the
        saturation counts are its).
    """
    program, target, b = prepare(chain, fmt, e, u_t)
    emu, sat = _emulated(program, target, e, u_t)
    out = emu if engine is None else engine(program, target, e, u_t)[0]
    u_rc = np.asarray(u_rc, float)
    scale = float(np.max(np.abs(u_rc))) or 1.0
    ref = float(np.max(np.abs(run_float(program, e, u_t) - u_rc)))
    coef = float(np.max(np.abs(run_float(program, e, u_t, tables=target.rounded) - u_rc)))
    dev = float(np.max(np.abs(np.asarray(out, float) - u_rc)))
    tol = coef + 2.0 * ref + NOISE_SIGMAS * b["sigma"]
    f = Fidelity(fmt.name, rounded_certificate(chain, program, target), dev, dev / scale,
                 tol, tol / scale, ref, coef, b["sigma"], b["stage"], sat,
                 "emulation" if engine is None else "C")
    f.program, f.target = program, target
    f.emulation_abs = float(np.max(np.abs(np.asarray(emu, float) - u_rc)))
    return f
