"""Problem-file sections of task ``fir_inverse`` and their validation.

::

    [plant]            # the documented stand-in ([1]_ publishes no model)
    kind = "modal"; fs_hz = 20000.0; delay = 1; amplifier_hz = 9000.0
    outputs = ["d_z", "theta_x", "theta_y"]; inputs = ["u_z", "u_theta_x", "u_theta_y"]
    output_range = [26.5, 600.0, 884.0]; output_units = ["um", "mdeg", "mdeg"]
    mode_hz = [...]; damping = [...]
    output_shapes = [[...], ...]   # outputs x modes
    input_shapes = [[...], ...]    # modes x inputs
    [plant.measured]   # optional: a measurement of the stand-in's stage (synth.problem.sections:
    kind = "frd"; file = "stage.npz"   # kind "frd" (f_hz, H (n, out, in), std) or "records")

    [plant]            # or: the stage as measured, no stand-in (a lab's case)
    kind = "frd"; file = "stage.npz"; fs_hz = 20000.0   # or kind = "records" (the ETFE)
    outputs = [...]; inputs = [...]; output_range = [...]; output_units = [...]
    # or files = ["load_a.npz", "load_b.npz", ...]: a family known only by its data

    [identification]   # source = "measured": the measured FRF is the estimate; only
    source = "measured"; cond_max = 1e4   # these two keys (optional table for "frd")

    [identification]   # Sec. IV: one white-noise experiment per input, ETFE (eq. 4-6)
    record_s = 40.0; snr_db = 60.0; frequency_samples = 4001
    segment_window = "hann"; overlap = 0.5; seed = 4; cond_max = 1e4
    # data = "records.npz"  # measured u (m, n, m) and y (m, n, l) instead of simulating
    #                       # (synth.measured.readers.read_records; .npz, .mat)
    excitation = "random"   # or "multisine": a flat-spectrum random-phase multisine of
                            # 2 (M - 1) samples repeated, ETFE over whole periods, boxcar

    [filter]           # eq. (8)-(16)
    taps = 400; delay = "eq9"; window = "hann"; fit = "elementwise"; tap_energy = 0.0
    weight_bands = [[0.0, 1500.0, 10.0]]   # optional W(k) (eq. 11): [lo_hz, hi_hz, weight]

    [evaluation]
    band_hz = [0.0, 1500.0]; diag_tolerance_db = 1.0; min_reduction_db = 50.0
    triangle_hz = 20.0; amplitude = 1.0; periods = 4
    hysteresis = true   # also track with a Coleman-Hodgdon operator on every input

References
----------
.. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ...errors import ProblemError
from ...filters.fir_inverse import eq9_delay, parse_window
from ...measured.readers import RECORD_SUFFIXES, read_records
from ...measured.response import MeasuredResponse
from ...problem.reader import Reader
from .mimo_stage import ModalPlant
from .plant_section import parse_plant_table

__all__ = ["FIRSpec", "FIRFitSpec", "IdentificationSpec", "EvaluationSpec", "parse_spec",
           "load_records", "FITS", "EXCITATIONS", "SOURCES"]

FITS = ("elementwise", "joint")
EXCITATIONS = ("random", "multisine")
#: ``identification.source``: simulated experiments on the stand-in (or ``data`` records),
#: or the measured FRF of ``[plant]`` / ``[plant.measured]`` as the estimate.
SOURCES = ("experiment", "measured")


@dataclass(frozen=True)
class IdentificationSpec:
    """Sec. IV: experiments, ETFE and inverse (see :mod:`synth.measured.identify`)."""

    record_s: float
    snr_db: float
    frequency_samples: int
    segment_window: str
    overlap: float
    seed: int
    cond_max: float
    excitation: str = "random"
    data: tuple | None = None  # measured (u, y) records loaded from ``data`` (see load_records)
    data_path: str | None = None
    source: str = "experiment"  # "measured": the estimate is FIRSpec.measurement (no ETFE)

    @property
    def nperseg(self) -> int:
        return 2 * (self.frequency_samples - 1)


@dataclass(frozen=True)
class FIRFitSpec:
    """Eq. (8)-(16): taps ``p``, delay ``q``, window, fit and regulariser."""

    taps: int
    delay: int
    window: object  # None, a name, or a (name, parameter...) tuple for scipy
    fit: str
    tap_energy: float
    weight_bands: tuple = ()  # ((lo_hz, hi_hz, w), ...): W(k) = w inside, 1 elsewhere

    def weight(self, frequency_hz) -> np.ndarray | None:
        """``W(k)`` on a grid (``None`` for the paper's ``W(k) = 1``); later bands win.

        Parameters
        ----------
        frequency_hz : ndarray
            The grid (Hz).
        """
        if not self.weight_bands:
            return None
        w = np.ones(len(frequency_hz))
        for lo, hi, val in self.weight_bands:
            w[(frequency_hz >= lo) & (frequency_hz <= hi)] = val
        return w


@dataclass(frozen=True)
class EvaluationSpec:
    """Where and how the design is judged (on the true stand-in plant)."""

    band_hz: tuple[float, float]
    diag_tolerance_db: float
    min_reduction_db: float
    triangle_hz: float
    amplitude: float
    periods: int
    hysteresis: bool = False


@dataclass(frozen=True)
class FIRSpec:
    """The parsed problem of task ``fir_inverse``.

    ``plant`` is the stand-in (``None`` for a ``kind = "frd"`` / ``"records"`` plant: the
    stage as measured); ``measurement`` the measured response (``[plant]`` itself or its
    ``[plant.measured]`` table), or ``None``; ``family`` a family's members
    (``[plant.measured] files = [...]``: ``measurement`` is then the first, and
    :attr:`measurements` every member, which the design fits jointly and the certificate
    checks one by one).
    """

    plant: ModalPlant | None
    identification: IdentificationSpec
    filter: FIRFitSpec
    evaluation: EvaluationSpec
    output_range: tuple
    output_units: tuple
    measurement: MeasuredResponse | None = None
    names: tuple = ()  # (outputs, inputs) when there is no stand-in
    family: tuple = ()  # a family's members ([plant.measured] files = [...])

    @property
    def measurements(self) -> tuple:
        """Every measurement: a family's members, the one measurement, or ``()``."""
        if self.family:
            return self.family
        return () if self.measurement is None else (self.measurement,)

    @property
    def fs_hz(self) -> float:
        return (self.plant if self.plant is not None else self.measurement).fs_hz

    @property
    def outputs(self) -> tuple:
        return self.plant.outputs if self.plant is not None else self.names[0]

    @property
    def inputs(self) -> tuple:
        return self.plant.inputs if self.plant is not None else self.names[1]


def load_records(r: Reader, plant: ModalPlant) -> tuple[np.ndarray, np.ndarray]:
    """Measured records of ``identification.data``: ``u`` (m, n, m) and ``y`` (m, n, l).

    Experiment ``j`` excites input ``j`` (Omidbeike et al. Sec. IV).  The file (``.npz`` or
    ``.mat`` with arrays ``u`` and ``y``) is read through :meth:`Reader.data_file` -- a
    relative path starts at the problem file's directory, and the file's content enters
    the problem digest -- by :func:`synth.measured.readers.read_records`, the reader of
    ``kind = "records"`` plant tables.  A missing file, missing arrays, wrong shapes
    (including a non-square plant) and non-finite samples raise
    :class:`~synth.errors.ProblemError` naming ``identification.data``.

    Parameters
    ----------
    r : synth.problem.reader.Reader
        The ``[identification]`` table.
    plant : ModalPlant
        The stand-in (its shape).
    """
    path, data = r.data_file("data", suffixes=RECORD_SUFFIXES)
    try:
        u, y = read_records(path, data=data, fs_hz=plant.fs_hz, notes=r.notes)
    except ProblemError as exc:
        raise r.error("data", exc.detail) from None
    n_out, m = plant.shape
    if u.shape[2] != m or y.shape[2] != n_out:
        raise r.error("data", f"expected records of {m} inputs and {n_out} outputs (the "
                              f"[plant] section), got {u.shape[2]} and {y.shape[2]}")
    return u, y


def _parse_measured_identification(ri: Reader | None, members: tuple):
    """``[identification]`` of a design from the measured FRF: ``source``, ``cond_max``.

    A family's members are fitted jointly: the estimate stacks every member's points
    (:func:`.experiment.measured_estimate`), ``frequency_samples`` counts them all."""
    cond_max = 1e4
    if ri is not None:
        ri.str("source", choices=SOURCES)
        cond_max = ri.float("cond_max", 1e4, min=1.0)
        ri.finish()
    return IdentificationSpec(record_s=None, snr_db=None,
                              frequency_samples=sum(len(m) for m in members),
                              segment_window="none", overlap=0.0, seed=0, cond_max=cond_max,
                              source="measured")


def _parse_experiment(ri: Reader, plant: ModalPlant, fs: float) -> IdentificationSpec:
    """``[identification]`` of simulated (or recorded) experiments (Sec. IV)."""
    m_grid = ri.int("frequency_samples", 4001, min=3)
    data_path = ri.str("data", None)
    measured = data_path is not None
    ident = IdentificationSpec(
        record_s=(ri.float("record_s", None, positive=True) if measured
                  else ri.float("record_s", positive=True)),
        snr_db=ri.float("snr_db", None) if measured else ri.float("snr_db"),
        frequency_samples=m_grid,
        segment_window=ri.str("segment_window", "hann"),
        overlap=ri.float("overlap", 0.5, min=0.0, below=1.0),
        seed=ri.int("seed", 0, min=0),
        cond_max=ri.float("cond_max", 1e4, min=1.0),
        excitation=ri.str("excitation", "random", choices=EXCITATIONS),
    )
    parse_window(ident.segment_window, ri, "segment_window")
    if measured:
        u, y = load_records(ri, plant)
        if u.shape[1] < ident.nperseg:
            raise ri.error("data", f"expected records of at least one Welch segment "
                                   f"({ident.nperseg} samples), got {u.shape[1]}")
        ident = dataclasses.replace(ident, data=(u, y), data_path=data_path)
    elif ident.record_s * fs < ident.nperseg:
        raise ri.error("record_s", f"expected a record of at least one Welch segment "
                                   f"({ident.nperseg} samples = {ident.nperseg / fs:g} s), "
                                   f"got {ident.record_s:g} s")
    ri.str("source", "experiment", choices=SOURCES)
    ri.finish()
    return ident


def _parse_identification(r: Reader, plant: ModalPlant | None, members: tuple,
                          fs: float) -> IdentificationSpec:
    """``[identification]``: measured (the FRF is the estimate) or experiments (Sec. IV)."""
    measurement = members[0] if members else None
    if plant is None:  # the stage as measured: the measured FRF is the estimate
        ri = r.optional_section("identification")
        if ri is not None and ri.has("source") and ri.table["source"] != "measured":
            raise ri.error("source", f"expected 'measured' for a measured [plant] (kind = "
                                     f"\"frd\" / \"records\": no stand-in to simulate "
                                     f"experiments on), got {ri.table['source']!r}")
        return _parse_measured_identification(ri, members)
    ri = r.section("identification")
    if ri.table.get("source", "experiment") == "measured":
        ri.str("source", choices=SOURCES)
        if measurement is None:
            raise ri.error("source", "expected a measurement to design from: add a "
                                     "[plant.measured] table (kind = \"frd\" or "
                                     "\"records\")")
        return _parse_measured_identification(ri, members)
    return _parse_experiment(ri, plant, fs)


def _parse_weight_bands(rf: Reader, fs: float) -> list:
    """``filter.weight_bands``: rows ``[lo_hz, hi_hz, weight]`` inside ``[0, fs/2]``."""
    bands = []
    for i, row in enumerate(rf.matrix("weight_bands", [])):
        key = f"weight_bands[{i}]"
        if row.size != 3:
            raise rf.error(key, f"expected [lo_hz, hi_hz, weight], got {row.size} numbers")
        lo, hi, val = (float(x) for x in row)
        if not 0 <= lo < hi <= fs / 2:
            raise rf.error(key, f"expected 0 <= lo_hz < hi_hz <= fs/2 = {fs / 2:g}, "
                                f"got [{lo:g}, {hi:g}]")
        if val < 0:
            raise rf.error(key, f"expected a non-negative weight, got {val:g}")
        bands.append((lo, hi, val))
    return bands


def _parse_filter(rf: Reader, ident: IdentificationSpec, members: tuple,
                  fs: float) -> FIRFitSpec:
    """``[filter]``: eq. (8)-(16), the taps against the fit grid of ``ident``."""
    m_grid = ident.frequency_samples
    grid_hz = (np.concatenate([m.frequency_hz for m in members]) if ident.source == "measured"
               else np.arange(m_grid) * fs / (2 * (m_grid - 1)))
    grid_name = ("the measured frequencies" if ident.source == "measured"
                 else "identification.frequency_samples")
    p = rf.int("taps", 400, min=1)
    if p > m_grid:
        raise rf.error("taps", f"expected at most {grid_name} = {m_grid} "
                               f"taps (eq. 11 needs at least as many frequency samples as "
                               f"unknowns), got {p}")
    d = rf.value("delay", "eq9", kind="str or int", doc="'eq9' or 0 <= delay < taps")
    if d == "eq9":
        q = eq9_delay(p)
    elif isinstance(d, int) and not isinstance(d, bool) and 0 <= d < p:
        q = int(d)
    else:
        raise rf.error("delay", f"expected 'eq9' or an integer in [0, {p - 1}], got {d!r}")
    wparam = rf.floats("window_parameters", None)
    wname = rf.str("window", "hann")
    window = parse_window(wname if wparam is None else (wname, *wparam.tolist()), rf, "window")
    bands = _parse_weight_bands(rf, fs)
    if bands:
        positive = int(np.count_nonzero(FIRFitSpec(p, q, None, "elementwise", 0.0,
                                                   tuple(bands)).weight(grid_hz) > 0))
        if positive < p:
            raise rf.error("weight_bands", f"expected W(k) > 0 on at least taps = {p} of the "
                                           f"{m_grid} frequency samples ({grid_name}), "
                                           f"got {positive}")
    filt = FIRFitSpec(taps=p, delay=q, window=window, fit=rf.str("fit", "elementwise",
                                                                  choices=FITS),
                      tap_energy=rf.float("tap_energy", 0.0, nonneg=True),
                      weight_bands=tuple(bands))
    rf.finish()
    return filt


def _parse_evaluation(re_: Reader, members: tuple, fs: float) -> EvaluationSpec:
    """``[evaluation]``: the band, the tolerances and the triangle of Table I."""
    band = re_.floats("band_hz", length=2, nonneg=True, increasing=True)
    if band[1] > fs / 2:
        raise re_.error("band_hz", f"expected a band within [0, fs/2 = {fs / 2:g}] Hz, "
                                   f"got {band.tolist()}")
    tri = re_.float("triangle_hz", 20.0, positive=True)
    ev = EvaluationSpec(
        band_hz=(float(band[0]), float(band[1])),
        diag_tolerance_db=re_.float("diag_tolerance_db", 1.0, positive=True),
        min_reduction_db=re_.float("min_reduction_db", 50.0),
        triangle_hz=tri,
        amplitude=re_.float("amplitude", 1.0, positive=True),
        periods=re_.int("periods", 4, min=2),
        hysteresis=re_.bool("hysteresis", False),
    )
    if not (fs / tri).is_integer():
        raise re_.error("triangle_hz", f"expected fs/triangle_hz to be a whole number of "
                                       f"samples, got {fs / tri:g}")
    for m in members:
        fm = m.frequency_hz
        if not np.any((fm >= ev.band_hz[0]) & (fm <= ev.band_hz[1])):
            raise re_.error("band_hz", f"expected a band with measured points: the "
                                       f"measurement {m.source} covers {fm[0]:g} to "
                                       f"{fm[-1]:g} Hz, got {band.tolist()}")
    re_.finish()
    return ev


def parse_spec(r: Reader) -> FIRSpec:
    """Read the ``plant``, ``identification``, ``filter`` and ``evaluation`` sections.

    Parameters
    ----------
    r : synth.problem.reader.Reader
        The problem table.
    """
    plant, members, names, out_range, units = parse_plant_table(r.section("plant"))
    measurement = members[0] if members else None
    fs = (plant if plant is not None else measurement).fs_hz
    ident = _parse_identification(r, plant, members, fs)
    filt = _parse_filter(r.section("filter"), ident, members, fs)
    ev = _parse_evaluation(r.section("evaluation"), members, fs)
    return FIRSpec(plant=plant, identification=ident, filter=filt, evaluation=ev,
                   output_range=out_range, output_units=units, measurement=measurement,
                   names=names, family=members if len(members) > 1 else ())
