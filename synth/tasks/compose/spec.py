"""Problem-file specification of the ``compose`` task: component names and parameters.

A problem names a shared stage (``[plant]``, ``[controller]``, ``[scan]``) and one or more
``[[scheme]]`` tables, each a combination of interchangeable parts of a plug-in RC loop::

    [[scheme]]
    name = "FIRinv+F(z,d)"
    inject = "reference"                 # or "plant_input" (C.-X. Li et al. (2015) Fig. 2)
    periods = 1                          # internal-model period = periods * fs/f_d
    [scheme.internal_model]  kind = "rc" (kc) | "mrc" (kc, beta, schedule_cycles)
    [scheme.delay]           kind = "round" | "lagrange" (order) | "vfd" (F(z,d)) | "thiran" (order)
    [scheme.lowpass]         kind = "none" | "family" (a, i) | "fir" (half_taps)
                                    | "butterworth" (order, cutoff_hz, delay_offset)
    [scheme.learning]        kind = "zpetc" (normalisation) | "fir_inverse" (taps, delay, ...)

``[scheme.delay] kind = "vfd"`` takes compose's ``design`` (``"wls"`` / ``"combined"``),
``small_gain_bound`` and ``weight_exponent``, then the ``vfd`` task's filter keys
(:func:`synth.tasks.vfd.spec.parse_filter`: ``length, n1, K, s_omega, s_d, band_edges,
weights, desired``, ...); compose's former ``k``, desired ``one`` / ``cos2`` and zero
weights are ProblemErrors naming the new key.  A continuous ``[plant]`` (Eielsen et al.
[3]_ eq. 3) needs a ``[digital]`` table (``fs_hz``, ``filter_order``, ``filter_cutoff_hz``;
:mod:`.digital`).

The first scheme is the design; the others are evaluated beside it.  Every key is
validated by :class:`synth.problem.reader.Reader`; a bad combination is a
:class:`~synth.errors.ProblemError` naming the key.

References
----------
.. [3] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
   repetitive control: application in nanopositioning".
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...filters.farrow import parse_filter
from ...filters.fir_inverse import parse_window
from ...problem.controller import Controller, open_loop_plant, parse_controller
from ...problem.reader import Reader
from ...problem.sections import parse_plant
from .digital import DigitalSpec
from .fractional import CombinedDelaySpec

__all__ = ["ComposeSpec", "SchemeSpec", "CombinedDelaySpec", "parse_spec", "INJECT",
           "INTERNAL_MODELS", "DELAYS", "LOWPASSES", "LEARNING"]

INJECT = ("reference", "plant_input")
INTERNAL_MODELS = ("rc", "mrc")
DELAYS = ("round", "lagrange", "vfd", "thiran")
LOWPASSES = ("none", "family", "fir", "butterworth")
LEARNING = ("zpetc", "fir_inverse")


@dataclass(frozen=True)
class SchemeSpec:
    name: str
    inject: str
    periods: int
    internal_model: dict
    delay: dict
    lowpass: dict
    learning: dict
    vfd: CombinedDelaySpec | None = None
    index: int = 0

    @property
    def key(self) -> str:
        """Key path of this scheme in the problem file (for error messages)."""
        return f"scheme[{self.index}]"


@dataclass(frozen=True)
class ComposeSpec:
    """Typed content of a ``compose`` problem.

    ``plant`` is the stage as written (discrete, or continuous with ``digital``);
    ``fs_hz`` the DSP's rate; the plant the DSP sees is made by :func:`.digital.dsp_plant`.
    """

    plant: object
    kp: float | None
    ki: float | None
    scan_hz: tuple
    schemes: tuple
    evaluation: dict
    certificate: dict
    fs_hz: float = field(default=0.0)
    digital: DigitalSpec | None = None
    controller: Controller | None = None


_RENAMED_DESIRED = {"one": "unity", "cos2": "q"}


def _vfd(r: Reader) -> CombinedDelaySpec:
    """Compose's keys (``design``, ``small_gain_bound``, ``weight_exponent``), then the
    ``vfd`` task's filter keys through :func:`synth.tasks.vfd.spec.parse_filter`."""
    design = r.str("design", "wls", choices=("wls", "combined"))
    bound = r.float("small_gain_bound", 0.95, positive=True, max=1.0)
    expo = r.float("weight_exponent", 0.0, nonneg=True)
    if design == "wls" and expo != 0.0:
        raise r.error("weight_exponent", "expected 0 for design = 'wls' (seed 000 eq. 6 has "
                                         f"band weights only), got {expo:g}")
    _old_vocabulary(r)
    filt = parse_filter(r)
    if design == "wls":
        for name, val, want in (("objective", filt.objective, "wls"),
                                ("max_gain", filt.max_gain, None)):
            if val != want:
                raise r.error(name, f"needs design = 'combined' (design = 'wls' is seed 000's "
                                    f"closed form eq. 16), got {name} = {val!r}")
    if filt.small_gain_margin is not None:
        raise r.error("small_gain_margin", "the vfd task's margin of seed 000's loop; in "
                                           "compose the combined loop's condition is "
                                           "small_gain_bound (= 1 - margin) with design = "
                                           "'combined'")
    return CombinedDelaySpec(filter=filt, design=design, small_gain_bound=bound,
                             weight_exponent=expo)


def _old_vocabulary(r: Reader) -> None:
    """ProblemErrors naming the ``vfd`` vocabulary for compose's former keys."""
    if r.has("k"):
        raise r.error("k", "renamed K (the vfd task's filter vocabulary)")
    desired = r.table.get("desired")
    if isinstance(desired, list):
        for i, x in enumerate(desired):
            if isinstance(x, str) and x in _RENAMED_DESIRED:
                raise r.error("desired", f"item {i}: {x!r} is renamed "
                                         f"{_RENAMED_DESIRED[x]!r} (the vfd vocabulary)")
    weights = r.table.get("weights")
    if isinstance(weights, list) and any(isinstance(w, int | float) and not isinstance(w, bool)
                                         and w == 0 for w in weights):
        raise r.error("weights", f"expected > 0 (the vfd vocabulary has no zero weight; "
                                 f"give a band that should be free a tiny weight such as "
                                 f"1e-30), got {weights}")


def _internal_model(im: Reader, inject: str) -> dict:
    """The ``[scheme.internal_model]`` table: ``rc`` (``kc``) or ``mrc`` (``kc``, ``beta``,
    ``schedule_cycles``; plant-input injection only)."""
    kind = im.str("kind", choices=INTERNAL_MODELS)
    internal = {"kind": kind, "kc": im.float("kc", 1.0, positive=True, below=2.0)}
    if kind == "mrc":
        if inject != "plant_input":
            raise im.error("kind", "'mrc' (seed 001 eq. 7) needs inject = 'plant_input', got "
                                   f"inject = {inject!r}")
        internal["beta"] = im.float("beta", 0.9, nonneg=True, below=1.0)
        cyc = im.floats("schedule_cycles", [2.5, 4.5], length=2, nonneg=True)
        if cyc[1] < cyc[0]:
            raise im.error("schedule_cycles", f"expected start <= end, got {cyc.tolist()}")
        internal["schedule_cycles"] = tuple(cyc.tolist())
    im.finish()
    return internal


def _delay(dl: Reader) -> tuple[dict, CombinedDelaySpec | None]:
    """The ``[scheme.delay]`` table and, for ``kind = "vfd"``, its F(z,d) (:func:`_vfd`)."""
    dkind = dl.str("kind", choices=DELAYS)
    delay = {"kind": dkind}
    vfd = None
    if dkind == "lagrange":
        delay["order"] = dl.int("order", 3, min=1, max=8)
    elif dkind == "thiran":
        delay["order"] = dl.int("order", 2, min=1, max=6)
    elif dkind == "vfd":
        vfd = _vfd(dl)
    dl.finish()
    return delay, vfd


def _lowpass(lp: Reader, model: str) -> dict:
    """The ``[scheme.lowpass]`` table (``model``: the internal model's kind, which sets the
    Butterworth's default ``delay_offset``)."""
    lkind = lp.str("kind", choices=LOWPASSES)
    low = {"kind": lkind}
    if lkind == "family":
        low["a"] = lp.float("a", min=0.0, max=0.5)
        low["i"] = lp.int("i", min=1, max=20)
    elif lkind == "fir":
        half = lp.floats("half_taps", min_length=1)
        low["half_taps"] = tuple(half.tolist())
    elif lkind == "butterworth":
        low["order"] = lp.int("order", min=1, max=10)
        low["cutoff_hz"] = lp.float("cutoff_hz", positive=True)
        default = "group_delay" if model == "rc" else "none"
        low["delay_offset"] = lp.str("delay_offset", default, choices=("group_delay", "none"))
        if model == "mrc" and low["delay_offset"] != "none":
            raise lp.error("delay_offset", "expected 'none' with internal_model.kind = 'mrc' "
                                           "(its loop holds the delay part only), got "
                                           f"{low['delay_offset']!r}")
    lp.finish()
    return low


def _fir_inverse(le: Reader, learn: dict) -> None:
    """The ``fir_inverse`` keys of ``[scheme.learning]`` (Omidbeike et al. [4]_'s fit), into
    ``learn``.

    References
    ----------
    .. [4] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
       feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
    """
    learn["taps"] = le.int("taps", 40, min=2)
    learn["delay"] = le.int("delay", learn["taps"] // 2, min=0)
    if learn["delay"] >= learn["taps"]:
        raise le.error("delay", f"expected a delay below taps = {learn['taps']}, got "
                                f"{learn['delay']}")
    learn["record_samples"] = le.int("record_samples", 2**17, min=64)
    learn["frequency_samples"] = le.int("frequency_samples", 513, min=3)
    if learn["record_samples"] < 2 * (learn["frequency_samples"] - 1):
        raise le.error("record_samples", "expected at least one Welch segment of "
                       f"2 (frequency_samples - 1) = {2 * (learn['frequency_samples'] - 1)} "
                       f"samples, got {learn['record_samples']}")
    if learn["taps"] > learn["frequency_samples"]:
        raise le.error("taps", f"expected taps <= frequency_samples = "
                               f"{learn['frequency_samples']}, got {learn['taps']}")
    # "experiment": Omidbeike et al.'s white-noise experiment on the model's loop; "measurement":
    # the loop closed on the stage's measured response (a measured stage only; a family: every
    # member's loop at once, one fit to the stacked points)
    data = le.str("data", "experiment", choices=("experiment", "measurement"))
    if data != "experiment":
        learn["data"] = data
    learn["snr_db"] = le.float("snr_db", 60.0)
    learn["seed"] = le.int("seed", 0, min=0)
    learn["fit"] = le.str("fit", "joint", choices=("joint", "elementwise"))
    learn["window"] = le.str("window", "none")
    parse_window(learn["window"], le, "window")


def _learning(le: Reader, inject: str) -> dict:
    """The ``[scheme.learning]`` table: ``zpetc`` (``normalisation``) or ``fir_inverse``."""
    lk = le.str("kind", choices=LEARNING)
    learn = {"kind": lk}
    if lk == "zpetc":
        default = "beta" if inject == "reference" else "dc"
        learn["normalisation"] = le.str("normalisation", default, choices=("beta", "dc"))
    else:
        _fir_inverse(le, learn)
    le.finish()
    return learn


def _scheme(r: Reader, index: int) -> SchemeSpec:
    """One ``[[scheme]]`` table: its name, injection, period and four parts."""
    name = r.str("name")
    inject = r.str("inject", "reference", choices=INJECT)
    periods = r.int("periods", 1, min=1)
    internal = _internal_model(r.section("internal_model"), inject)
    delay, vfd = _delay(r.section("delay"))
    low = _lowpass(r.section("lowpass"), internal["kind"])
    learn = _learning(r.section("learning"), inject)
    r.finish()
    return SchemeSpec(name=name, inject=inject, periods=periods, internal_model=internal,
                      delay=delay, lowpass=low, learning=learn, vfd=vfd, index=index)


def parse_spec(r: Reader) -> ComposeSpec:
    """Read a ``compose`` problem (see the module docstring).

    Parameters
    ----------
    r : synth.problem.reader.Reader
        The problem table.

    Examples
    --------
    >>> from synth.problem import load_problem
    >>> p = load_problem({"task": "compose", "name": "x",
    ...     "plant": {"kind": "discrete", "fs_hz": 50e3, "num": [0.5], "den": [1, -0.5]},
    ...     "controller": {"kp": 0.1, "ki": 6000.0}, "scan": {"scan_hz": [1100.0]},
    ...     "scheme": [{"name": "RC", "internal_model": {"kind": "rc"},
    ...                 "delay": {"kind": "round"}, "lowpass": {"kind": "family", "a": 0.25,
    ...                 "i": 1}, "learning": {"kind": "zpetc"}}]})
    >>> p.spec.schemes[0].delay["kind"], p.spec.scan_hz
    ('round', (1100.0,))
    """
    plant = parse_plant(r.section("plant"))
    digital = _digital(r, plant)
    fs = plant.fs_hz if digital is None else digital.fs_hz
    controller = parse_controller(r.section("controller"), fs)
    kp, ki = controller.kp, controller.ki
    plant = open_loop_plant(plant, controller)  # a measured closed loop T -> P
    sc = r.section("scan")
    scans = sc.floats("scan_hz", positive=True)
    if np.any(scans >= fs / 2):
        raise sc.error("scan_hz", f"expected scan frequencies below fs/2 = {fs / 2:g} "
                                  f"Hz, got {scans.tolist()}")
    sc.finish()
    schemes = tuple(_scheme(s, i) for i, s in enumerate(r.sections("scheme")))
    if not schemes:
        raise r.error("scheme", "expected at least one [[scheme]] table")
    names = [s.name for s in schemes]
    if len(set(names)) != len(names):
        raise r.error("scheme", f"expected distinct scheme names, got {names}")
    ev = r.optional_section("evaluation")
    evaluation = {}
    if ev is not None:
        evaluation = {
            "range_um": ev.float("range_um", 2.5, positive=True),
            "periods": ev.int("periods", 80, min=12),
            "steady_periods": ev.int("steady_periods", 10, min=1),
            "reference": ev.str("reference", "sampled", choices=("sampled", "harmonics")),
            "harmonics": ev.int("harmonics", 0, min=0),
        }
        if evaluation["harmonics"] and evaluation["reference"] != "harmonics":
            raise ev.error("harmonics", "expected only with reference = 'harmonics', got "
                                        f"reference = {evaluation['reference']!r}")
        if evaluation["steady_periods"] >= evaluation["periods"]:
            raise ev.error("steady_periods", f"expected fewer than periods = "
                                             f"{evaluation['periods']}, got "
                                             f"{evaluation['steady_periods']}")
        ev.finish()
    ce = r.optional_section("certificate")
    certificate = {"grid_points": 1025, "pole_check_max_states": 400}
    if ce is not None:
        certificate = {"grid_points": ce.int("grid_points", 1025, min=17),
                       "pole_check_max_states": ce.int("pole_check_max_states", 400, min=0)}
        ce.finish()
    return ComposeSpec(plant=plant, kp=kp, ki=ki, scan_hz=tuple(scans.tolist()),
                       schemes=schemes, evaluation=evaluation, certificate=certificate,
                       fs_hz=float(fs), digital=digital, controller=controller)


def _digital(r: Reader, plant) -> DigitalSpec | None:
    """The ``[digital]`` table (:mod:`.digital`): required with a continuous plant only."""
    d = r.optional_section("digital")
    if plant.fs_hz is not None:
        if d is not None:
            raise d.error(None, "expected no [digital] table with a discrete plant (its "
                                "fs_hz is the DSP's rate)")
        return None
    if d is None:
        raise r.error("digital", "a continuous plant needs a [digital] table with fs_hz (the "
                                 "DSP's rate; the plant is sampled there by a zero-order hold)")
    fs = d.float("fs_hz", positive=True)
    order = d.int("filter_order", 0, min=0, max=8)
    cutoff = d.float("filter_cutoff_hz", None, positive=True)
    if order and cutoff is None:
        raise d.error("filter_cutoff_hz", f"missing: filter_order = {order} needs the cutoff "
                                          "of W_r = W_a")
    if not order and cutoff is not None:
        raise d.error("filter_cutoff_hz", "expected only with filter_order >= 1")
    d.finish()
    return DigitalSpec(fs, order, cutoff)
