"""Task ``compose``: plug-in RC loops assembled from the parts of every seed.

A problem names the stage (plant -- discrete, or seed 003's continuous stage with its
``[digital]`` implementation, :mod:`.digital` -- and PI) and one or more ``[[scheme]]``
combinations of an internal model (``rc``, ``mrc``), a fractional-delay part (``round``,
``lagrange``, ``vfd``, ``thiran``), a low-pass (``none``, ``family``, ``fir``,
``butterworth``) and a learning filter (``zpetc``, ``fir_inverse``) -- see :mod:`.spec`,
:mod:`.components` and :mod:`.loops`.  Each is certified by the small-gain condition of the
combined loop on a verification grid 8x denser than any design grid (4x in ``d`` where
F(z,d) is involved) and by its closed-loop poles where the state dimension allows
(:mod:`.certify`), then simulated on the harness (:mod:`.evaluate`).

Methods
-------
``"cvxpy"``
    F(z,d) with ``design = "combined"`` is the CVXPY program of
    :func:`.fractional.design_combined`, the FIR-inverse fit seed 004's least squares in
    CVXPY (both through :func:`synth.solve.solve`).
``"closed_form"``
    The FIR fit by QR / Cholesky; the constrained F(z,d) has no closed form, so this method
    accepts only schemes without a combined F(z,d) (a ProblemError names the key).
    ``design = "wls"`` is seed 000's eq. (16) by QR in both methods.

Status: the worst status of the solves the design ran (:data:`synth.result.STATUSES`);
a scheme whose F(z,d) or FIR fit has no solution keeps ``None`` for it in the values,
the message names the scheme and what to relax, and the certificate holds the checks
that can still be made (the baseline, the other schemes).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ...errors import ProblemError
from ...harness import PluginLoop, small_gain
from ...lti import DiscreteTF, pi_controller
from ...plant import measurements_of
from ...result import STATUSES, Certificate, Check
from ..contract import Solution, baseline_loop
from .certify import checks as _checks
from .components import compose, delay_design, learning_filter
from .digital import dsp_plant
from .evaluate import evaluate_composition, predicted_steady_state
from .fractional import CombinedDelaySpec
from .inputs import sizes as sizes
from .inputs import validate as validate
from .loops import Learning
from .plot import plot
from .spec import ComposeSpec, SchemeSpec, parse_spec

TASK = "compose"
METHODS = ("cvxpy", "closed_form")
OPTIONS: dict[str, str] = {}

__all__ = ["TASK", "METHODS", "OPTIONS", "ComposeSpec", "SchemeSpec", "CombinedDelaySpec",
           "ComposeSetup", "parse_spec", "setup", "design", "certificate", "evaluate",
           "compositions", "plot", "export_tables", "rc_chains"]


@dataclass(frozen=True)
class ComposeSetup:
    """What every step shares: the spec, the DSP's plant, the PI law and the baseline loop.

    Attributes
    ----------
    spec : ComposeSpec
    plant : DiscreteTF
        The plant the DSP sees (:func:`.digital.dsp_plant`: the spec's plant, or seed 003's
        continuous stage sampled by a zero-order hold).
    controller : DiscreteTF
        ``C(z) = kp + ki Ts/(z - 1)``.
    baseline : PluginLoop
        The PI loop every scheme plugs into (:func:`synth.tasks.contract.baseline_loop`).
    baseline_check : Check
        ``baseline_stability``.
    measurement : synth.measured.MeasuredResponse or None
        The stage's measurement when the DSP sees the measured plant itself (a discrete
        stage) and there is exactly one (``None`` for a family).
    members : tuple of synth.measured.MeasuredResponse
        Every measurement (:func:`synth.plant.measurements_of`: one, or a family's members);
        ``learning.data = "measurement"`` fits the FIR-inverse learning filter to all of
        them at once; every scheme's small-gain checks are repeated on each
        (``..._measured``, the worst member's for a family,
        :func:`synth.harness.certify.merge_members`).
    """

    spec: ComposeSpec
    plant: DiscreteTF
    controller: DiscreteTF
    baseline: PluginLoop
    baseline_check: Check
    measurement: object = None
    members: tuple = ()

    @property
    def fs_hz(self) -> float:
        return self.spec.fs_hz


def setup(spec: ComposeSpec) -> ComposeSetup:
    """The DSP's plant, the PI law and the baseline loop of ``spec``.

    Raises
    ------
    synth.ProblemError
        The PI baseline loop is unstable.
    """
    plant = dsp_plant(spec.plant, spec.digital)
    ctrl = pi_controller(spec.kp, spec.ki, spec.fs_hz)
    loop, check = baseline_loop(plant, ctrl)
    # a continuous stage's measurement is of G(s), not of the sampled W_r G W_a the DSP sees
    members = measurements_of(spec.plant) if spec.digital is None else ()
    measurement = members[0] if len(members) == 1 else None
    for sch in spec.schemes:
        if sch.learning.get("data") != "measurement":
            continue
        if not members:
            raise ProblemError("expected a measured stage ([plant.measured] or kind = \"frd\" "
                               "on a discrete plant) for a learning filter fitted to the "
                               "measurement", key=f"{sch.key}.learning.data")
    return ComposeSetup(spec, plant, ctrl, loop, check, measurement, members)


def _worst(statuses) -> str:
    return max(statuses, key=STATUSES.index, default="optimal")


def _failure(sch: SchemeSpec, part: str, status: str) -> str:
    """The message of a non-optimal solve: the scheme, the part, what to relax."""
    what = ("the FIR fit of its learning filter" if part == "learning"
            else "the combined F(z,d) design")
    if status == "optimal_inaccurate":
        return (f"scheme {sch.name!r}: {what} is optimal_inaccurate; tighten the solver "
                "tolerances or try another solver")
    if part == "learning":
        return (f"scheme {sch.name!r}: {what} is {status}; relax {sch.key}.learning (fewer "
                "taps, another delay) or try another solver")
    return (f"scheme {sch.name!r}: {what} is {status}: no filter of length "
            f"{sch.vfd.filter.length} meets small_gain_bound = {sch.vfd.small_gain_bound:g}; "
            f"relax {sch.key}.delay.small_gain_bound (toward 1), lengthen the filter or lower "
            f"{sch.key}.internal_model.kc")


def _scheme_values(st, sch, learning, G, vrec, status, per) -> dict:
    first = next(iter(per.values())) if per else None
    return {"name": sch.name, "inject": sch.inject, "periods": sch.periods,
            "internal_model": dict(sch.internal_model), "delay": dict(sch.delay),
            "lowpass": dict(sch.lowpass), "status": status,
            "learning": None if learning is None else learning.to_values(),
            "G": None if G is None else np.asarray(G).tolist(),
            "n1": None if sch.vfd is None else sch.vfd.filter.n1,
            "vfd_design": vrec,
            "filter_lengths": None if first is None else {
                "learning": int(sum(s.b.size for s in first.learning.stages)),
                "delay_lowpass": int(first.h.b.size)},
            "per_scan": None if per is None else [
                {"scan_hz": c.scan_hz, "N": c.period, "n_int": c.n_int, "d": c.d,
                 "h_taps": c.h.b.tolist(), "h_den": c.h.a.tolist(), "h_advance": c.h.advance}
                for c in per.values()]}


def design(st: ComposeSetup, *, method: str = "cvxpy", solver: str = "CLARABEL",
           solver_options=None) -> Solution:
    """Identify the learning filters and design every F(z,d) of ``st.spec``.

    Returns
    -------
    Solution
        ``values["schemes"]``: per scheme its components, ``status``, learning filter,
        ``G`` of F(z,d) and per-scan delays (``None`` where a solve failed); ``status`` the
        worst over the solves; ``objective`` the first F(z,d) objective.

    Raises
    ------
    synth.ProblemError
        A combined F(z,d) with ``method="closed_form"``; a period too short for a scheme.
    """
    spec = st.spec
    if method == "closed_form":
        for sch in spec.schemes:
            if sch.vfd is not None and sch.vfd.design == "combined":
                raise ProblemError("the combined F(z,d) design has no closed form; use "
                                   "method='cvxpy'", key=f"{sch.key}.delay.design")
    learned, statuses, messages, entries, comps = {}, [], [], [], {}
    for sch in spec.schemes:
        key = (sch.inject, tuple(sorted(sch.learning.items())))  # same experiment, same filter
        if key not in learned:
            learned[key] = learning_filter(st, sch, method=method, solver=solver,
                                           solver_options=solver_options)
        lf, status = learned[key]
        G, vrec, per = None, None, None
        if status != "optimal":
            messages.append(_failure(sch, "learning", status))
        if lf is not None and sch.vfd is not None:
            G, vrec = delay_design(st, sch, lf, solver=solver, solver_options=solver_options)
            status = _worst([status, vrec["status"]])
            if vrec["status"] != "optimal":
                messages.append(_failure(sch, "delay", vrec["status"]))
        if lf is not None and (sch.vfd is None or G is not None):
            per = comps[sch.name] = {scan: compose(st, sch, scan, learning=lf, G=G,
                                                   vfd_design=vrec) for scan in spec.scan_hz}
        statuses.append(status)
        entries.append(_scheme_values(st, sch, lf, G, vrec, status, per))
    values = {"fs_hz": spec.fs_hz, "baseline_pole_modulus": st.baseline_check.value,
              "schemes": entries}
    objs = [e["vfd_design"]["objective"] for e in entries
            if e["vfd_design"] and e["vfd_design"].get("objective") is not None]
    return Solution(values=values, status=_worst(statuses),
                    objective=objs[0] if objs else None, message="; ".join(messages),
                    artifacts={"compositions": comps})


def compositions(st: ComposeSetup, values: dict) -> dict:
    """``{scheme: {scan_hz: Composition}}`` of stored ``values`` (plain JSON types).

    Schemes whose learning filter or F(z,d) failed (``None`` in ``values``) are left out.
    """
    out = {}
    for sch, v in zip(st.spec.schemes, values["schemes"], strict=True):
        if v["learning"] is None or (sch.vfd is not None and v["G"] is None):
            continue
        lf = Learning.from_values(v["learning"])
        G = None if v["G"] is None else np.asarray(v["G"], float)
        out[sch.name] = {scan: compose(st, sch, scan, learning=lf, G=G,
                                       vfd_design=v.get("vfd_design"))
                         for scan in st.spec.scan_hz}
    return out


def certificate(st: ComposeSetup, values: dict) -> Certificate:
    """The baseline check and every complete scheme's checks at every scan frequency (with
    their ``_measured`` twins on the stage's measurements, :func:`.certify.checks`; for a
    family each twin is the worst member's, naming it, every member's margin listed)."""
    cs = [st.baseline_check]
    for per in compositions(st, values).values():
        for c in per.values():
            cs += _checks(st.spec.certificate, c, measured=st.members)
    return Certificate(tuple(cs))


def evaluate(st: ComposeSetup, values: dict) -> tuple[dict, dict]:
    """Simulate every scheme at every scan; the exact steady state beside it.

    Returns
    -------
    evaluation : dict
        ``scans``: per scan ``{scan_hz, N, PI: {predicted_e_rms_pct}, schemes: {name:
        {e_rms_pct, e_max_pct, sensitivity_db, small_gain_max, predicted}}}``, plus
        ``reference`` and ``range_um`` (empty without an ``[evaluation]`` table).
    artifacts : dict
        ``compositions`` and the error ``traces`` per ``(scheme, scan)``.
    """
    ev = st.spec.evaluation
    comps = compositions(st, values)
    if not ev:
        return {}, {"compositions": comps}
    fs = st.fs_hz
    omega = np.linspace(0.0, np.pi, 4097)
    scans, traces = [], {}
    for scan in st.spec.scan_hz:
        pi = predicted_steady_state(st.baseline, ev, scan, fs)
        row = {"scan_hz": scan, "N": fs / scan, "schemes": {},
               "PI": {"predicted_e_rms_pct": pi["e_rms_pct"]}}
        for name, per in comps.items():
            res, traces[(name, scan)] = evaluate_composition(per[scan], ev, fs)
            res["small_gain_max"] = float(np.max(small_gain(per[scan].loop, omega)))
            row["schemes"][name] = res
        scans.append(row)
    return ({"scans": scans, "reference": ev["reference"], "range_um": ev["range_um"]},
            {"compositions": comps, "traces": traces})


def export_tables(design_dict: dict):
    """Coefficient tables: per scheme the learning filter and, with F(z,d), its ``G``."""
    v = design_dict["design"]
    tables, meta = {}, {"fs_hz": v["fs_hz"]}
    notes = {}
    for s in v["schemes"]:
        key = re.sub(r"\W", "_", s["name"])
        if key[:1].isdigit():
            key = "s_" + key
        if s["learning"] is not None:
            for j, (b, a) in enumerate(s["learning"]["stages"]):
                tables[f"{key}_learning{j}_b"] = np.asarray(b, float)
                tables[f"{key}_learning{j}_a"] = np.asarray(a, float)
                what = ("the ZPETC (seed 000 eq. 17-18, seed 001 eq. 5)"
                        if s["learning"]["kind"] == "zpetc" else
                        "the FIR inverse (seed 004 eq. 8-11)")
                for part in ("b", "a"):
                    notes[f"{key}_learning{j}_{part}"] = (
                        f"scheme {s['name']!r}: {'numerator' if part == 'b' else 'denominator'}"
                        f" of stage {j} of the learning filter C_i of z^m C_i, {what}, "
                        "powers of z^-1")
            meta[f"{key}_m"] = s["learning"]["m"]
        if s["G"] is not None:
            tables[f"{key}_G"] = np.asarray(s["G"], float)
            meta[f"{key}_n1"] = s["n1"]
            notes[f"{key}_G"] = (f"scheme {s['name']!r}: g(n, k) of F(z, d) = sum_n sum_k "
                                 "g(n, k) d^k z^-n, rows n = n1.. (seed 000 eq. 2-3)")
    meta["table_notes"] = notes
    return tables, meta


def rc_chains(design_dict: dict, *, scan_hz: float | None = None, n: int | None = None):
    """Every complete scheme's RC path at ``scan_hz`` (:class:`synth.rc_chain.RCChain`).

    The loops are :func:`.components.compose` of the stored parts (what :func:`evaluate`
    simulates); where the delay is ``vfd`` the stages holding F(z,d) carry their Farrow
    matrices (``G``, convolved with the low-pass numerator where the stage is ``H = F q``),
    and MRC's ``beta(k)`` schedule is handed over as its knots.

    Parameters
    ----------
    design_dict : dict
        ``Design.to_dict()`` (read back from JSON).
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
    from ...problem import load_problem
    from ...rc_chain import RCChain, farrow_convolve

    p = load_problem(design_dict["problem"]["raw"],
                     source=design_dict["problem"].get("source"))
    st = setup(p.spec)
    scan = float(st.spec.scan_hz[0] if scan_hz is None else scan_hz)
    out = {}
    for sch, v in zip(st.spec.schemes, design_dict["design"]["schemes"], strict=True):
        if v["learning"] is None or (sch.vfd is not None and v["G"] is None):
            continue
        G = None if v["G"] is None else np.asarray(v["G"], float)
        c = compose(st, sch, scan, learning=Learning.from_values(v["learning"]), G=G,
                    vfd_design=v.get("vfd_design"))
        loop = c.build(n)
        im = sch.internal_model
        lp = c.parts["lowpass"]
        n_l = len(loop.rc)
        learn = ("the ZPETC (seed 000 eq. 17-18, seed 001 eq. 5)"
                 if c.learning.kind == "zpetc" else "the FIR inverse (seed 004 eq. 8-11)")
        h_note = (f"H = {c.h.label} (delay x low-pass, {c.h.advance} samples advanced)"
                  + (", F(z,d) of seed 000 eq. 2-3" if sch.vfd is not None else ""))
        notes, farrow, schedules = {}, {}, {}
        if sch.inject == "reference":
            notes[("rc", 0)] = f"kc z^m {h_note} z^-N~, kc = {im['kc']:g}"
            for j in range(1, n_l - 1):
                notes[("rc", j)] = f"C_i stage {j - 1}: {learn}"
            notes[("rc", n_l - 1)] = "internal model 1/(1 - H z^-N~) (seed 000 Fig. 1)"
            eq = "L = kc z^m C_i H z^-N~ / (1 - H z^-N~) (seed 000 Fig. 1; compose loops)"
            if G is not None:
                farrow = {("rc", 0): farrow_convolve(G, lp.b),
                          ("rc", n_l - 1): farrow_convolve(G, lp.b)}
        else:
            for j in range(len(loop.rc_input)):
                notes[("rc_input", j)] = f"E = C_i stage {j}: {learn}"
            notes[("rc_feedback", 0)] = f"M = z^-m, m = {c.learning.m} (seed 001 eq. 6)"
            if G is not None:
                farrow[("rc", 0)] = farrow_convolve(G, lp.b)
            if im["kind"] == "mrc":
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
                if G is not None:
                    farrow[("rc", 1)] = G
            else:
                notes[("rc", 0)] = f"kc z^-(N~-m) {h_note}, kc = {im['kc']:g} (CRC)"
                eq = "L = kc z^-(N~-m) H (seed 001 Fig. 2 with beta = 0; compose loops)"
        out[sch.name] = RCChain(scheme=sch.name, loop=loop, scan_hz=scan, n_tilde=c.n_int,
                                d=c.d, m=c.learning.m, farrow=farrow, schedules=schedules,
                                notes=notes, equation=eq)
    return out
