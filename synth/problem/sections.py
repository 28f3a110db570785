"""Shared section parsers: the plant tables several tasks read (the controller:
:mod:`synth.problem.controller`).

Each parser takes the :class:`~synth.problem.reader.Reader` of one section, returns the typed
object, and calls :meth:`~synth.problem.reader.Reader.finish` where the section is complete.
Task spec modules (``synth.tasks.*.spec``) import them; they know the domain (plants,
controllers), not the file format (:mod:`synth.problem.reader`) or problem loading
(:mod:`synth.problem`).

Examples
--------
>>> from synth.problem.reader import Reader
>>> r = Reader({"kind": "continuous", "num": [2.17e6], "den": [1, 144, 1.96e7]}, "<dict>")
>>> type(parse_plant(r)).__name__
'ContinuousTF'
>>> m = parse_plant(Reader({"kind": "frd", "fs_hz": 1000.0, "f_hz": [0, 100],
...                         "re": [1.0, 0.5], "im": [0.0, -0.5]}, "<dict>", "plant"))
>>> m.model is None, m.omega.round(4)
(True, array([0.    , 0.6283]))
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import ProblemError
from ..lti import ContinuousTF, DiscreteTF
from ..measured.family import MeasuredFamily, family_mismatch
from ..measured.readers import (
    FRD_SUFFIXES,
    RECORD_SUFFIXES,
    frd_from_arrays,
    read_frd,
    read_records,
    records_response,
)
from ..measured.response import MeasuredResponse
from ..plant import ModelWithMeasurement
from .reader import Reader

__all__ = ["MEASURED_KINDS", "parse_family", "parse_fit", "parse_measurement", "parse_plant"]

MEASURED_KINDS = ("frd", "records")  #: ``kind`` values of a measured plant table
#: Largest ``plant.delay`` in samples (20 ms at 50 kHz): the delay becomes zeros of the
#: denominator, allocated while parsing -- before the resource guards (:mod:`synth.problem.guards`).
MAX_PLANT_DELAY = 1000
#: Largest ``plant.fit.order`` / ``max_order``: every order up to it is a vector fit of
#: the data, and a higher one is an ill-conditioned polynomial.
MAX_FIT_ORDER = 40
#: Largest ``plant.fit.max_delay``: every delay up to it is one more fit per order.
MAX_FIT_DELAY = 20
MAX_MAGNITUDE = 1e100  #: Largest gain or root magnitude of a model plant or a controller


def parse_plant(r: Reader, *, fs_hz: float | None = None, continuous: bool = False,
                shape=None):
    """Parse a plant table: a model, a measurement, or a model with its measurement.

    Returns a :class:`~synth.lti.DiscreteTF` / :class:`~synth.lti.ContinuousTF`, a
    :class:`~synth.measured.response.MeasuredResponse` (``kind = "frd"`` or
    ``"records"``, see :func:`parse_measurement`), for a measured table with ``files =
    [...]`` a :class:`~synth.measured.family.MeasuredFamily` (a family known only by its
    data) or, for a model table with a ``[plant.measured]`` sub-table, a
    :class:`~synth.plant.ModelWithMeasurement`.  ``shape`` (``(outputs, inputs)``,
    optional) is what the caller needs of a measured response; the model forms are SISO.
    ``continuous`` is the default of a measured table's ``continuous`` key.

    Accepted model forms (``kind`` selects discrete or continuous time)::

        # factored, as Li et al. eq. (26) and C.-X. Li et al. (2015) eq. (22) print it
        kind = "discrete"; fs_hz = 50e3; gain = -1.3906e-4; delay = 1
        num_factors = [[1, 2.1708, 2.196], ...]; den_factors = [[1, -0.2944, 0.2061], ...]
        # flat, descending powers of z
        kind = "discrete"; fs_hz = 50e3; num = [...]; den = [...]; delay = 0
        # continuous, descending powers of s (Eielsen et al. eq. 3)
        kind = "continuous"; num = [2.17e6]; den = [1, 144, 1.96e7]

        # any of them with its measurement beside it (same forms as kind = "frd"/"records";
        # fs_hz defaults to the model's, continuous to whether the model is)
        [plant.measured]
        kind = "frd"; file = "stage.csv"
        # or a family: several measurements of the stage (loads, temperatures, operating
        # points), every other key shared; a ModelWithMeasurement with .measurements
        [plant.measured]
        kind = "frd"; files = ["load_0g.csv", "load_5g.csv"]
        # or a family known only by its data (no model: what needs one fits the member
        # nearest the family's mean response, synth.plant.design_model)
        [plant]
        kind = "frd"; fs_hz = 50e3; files = ["load_0g.csv", "load_5g.csv"]

    ``fs_hz`` may come from the caller (an enclosing table) instead of the plant table.

    Parameters
    ----------
    r, fs_hz, continuous, shape
        The plant table; the caller's defaults, as in :func:`parse_measurement`.
    """
    kind = r.str("kind", choices=("discrete", "continuous", *MEASURED_KINDS))
    if kind in MEASURED_KINDS:
        rf = r.optional_section("fit")  # read before the table (or its members) finish
        common = dict(fs_hz=fs_hz, continuous=continuous, shape=shape)
        if r.has("files"):
            members = parse_family(r, own=("fit",), **common)
            r.finish()
            family = MeasuredFamily(members, key=r.key("files"))
            if rf is not None:
                family.fit_options = parse_fit(rf, members[family.nominal])
            return family
        m = parse_measurement(r, **common)
        return m if rf is None else dataclasses.replace(m, fit_options=parse_fit(rf, m))
    model = _parse_model(r, kind, fs_hz)
    if r.has("fit"):
        raise r.error("fit", f"a model plant (kind = {kind!r}) is used as it is: nothing is "
                             "fitted; [plant.fit] sets the rational fit of a plant known only "
                             "by its data (kind = \"frd\" or \"records\", no model)")
    rm = r.optional_section("measured")
    if rm is None:
        r.finish()
        return model
    common = dict(fs_hz=model.fs_hz, continuous=model.fs_hz is None, shape=shape)
    if rm.has("files"):
        measurement = parse_family(rm, **common)
    else:
        measurement = parse_measurement(rm, **common)
    r.finish()
    try:
        return ModelWithMeasurement(model, measurement)
    except ValueError as exc:
        raise r.error("measured", str(exc)) from None


def parse_family(rm: Reader, *, own: tuple = (), **common) -> tuple[MeasuredResponse, ...]:
    """``files = [...]``: one measurement per file, every other key of the table shared
    (but the keys in ``own``: the caller's, read by it, not the members').

    The members must agree in shape and sampling
    (:func:`~synth.measured.family.family_mismatch`: an error names ``files[k]``); their
    grids may differ.
    """
    files = rm.value("files", kind="list[str]",
                     doc="several measurements of the stage (a family): one design for all")
    if (not isinstance(files, list) or not files
            or not all(isinstance(f, str) and f for f in files)):
        raise rm.error("files", f"expected a non-empty list of file names, got {files!r}")
    if len(set(files)) != len(files):
        raise rm.error("files", f"expected distinct files, got {files!r}")
    for key in ("file", "f_hz", "re", "im", "std", "coherence"):
        if rm.has(key):
            raise rm.error(key, "give the family as files = [...] only (no file or inline "
                                "data beside it)")
    shared = {k: v for k, v in rm.table.items() if k != "files" and k not in own}
    members = []
    for k, name in enumerate(files):
        sub = Reader({**shared, "file": name}, rm.source, rm.key(f"files[{k}]"), rm.log,
                     files=rm.files, notes=rm.notes, base_dir=rm.base_dir)
        try:
            members.append(parse_measurement(sub, **common))
        except ProblemError as exc:
            raise _member_error(rm, sub.path, exc) from None
    bad = family_mismatch(members)
    if bad is not None:
        raise rm.error(f"files[{bad[0]}]", bad[1])
    rm._seen.update(rm.table)  # every shared key was read (and checked) by each member
    return tuple(members)


def parse_fit(rf: Reader, data: MeasuredResponse) -> dict:
    """``[plant.fit]``: the options of the rational fit of a plant known only by its data.

    The keyword arguments of :func:`synth.measured.fit.fit_model` (its docstring: what each
    does; absent keys keep its defaults), checked here against ``data``, the measurement
    that is fitted (a family's nominal member)::

        [plant.fit]
        order = 4; delay = 1          # pin what design.model_fit found: no search
        # or bound the search: max_order = 12; max_delay = 3; tol = 1e-3
        band_hz = [0.0, 22500.0]      # fit only these measured points (e.g. below 0.9 fs/2;
                                      # clipped to the measured band, with a note)
        weight = "relative"           # or "uniform" (default: 1/radius with radii, else 1/|H|)
        strictly_proper = true        # discrete data: delay >= 1 or no feedthrough

    ``delay``, ``max_delay`` and ``strictly_proper`` are for discrete data only (a
    continuous fit has no delay and is strictly proper).

    Examples
    --------
    >>> m = MeasuredResponse([0.0, 100.0, 200.0, 300.0], [1.0, 0.9, 0.7, 0.4], fs_hz=1000.0)
    >>> parse_fit(Reader({"order": 1, "band_hz": [0, 200]}, "<dict>", "plant.fit"), m)
    {'order': 1, 'band_hz': (0.0, 200.0)}
    >>> parse_fit(Reader({"order": 2, "max_order": 4}, "<dict>", "plant.fit"), m)
    Traceback (most recent call last):
    ...
    synth.errors.ProblemError: <dict>: plant.fit.max_order: give order (the fit's order) or \
max_order (the highest order the selection tries), not both
    """
    discrete = data.fs_hz is not None
    if not discrete:
        for key in ("delay", "max_delay", "strictly_proper"):
            if rf.has(key):
                raise rf.error(key, "continuous-time data are fitted by a strictly proper "
                                    "model without a delay: remove it")
    opts = {"order": rf.int("order", None, min=1, max=MAX_FIT_ORDER),
            "max_order": rf.int("max_order", None, min=1, max=MAX_FIT_ORDER),
            "strictly_proper": rf.bool("strictly_proper", None),
            "delay": rf.int("delay", None, min=0, max=MAX_PLANT_DELAY),
            "max_delay": rf.int("max_delay", None, min=0, max=MAX_FIT_DELAY),
            "tol": rf.float("tol", None, positive=True),
            "weight": rf.str("weight", None, choices=("relative", "uniform"))}
    band = rf.floats("band_hz", None, length=2, nonneg=True)
    rf.finish()
    for one, limit, what in (("order", "max_order", "the highest order the selection tries"),
                             ("delay", "max_delay", "the largest delay the selection tries")):
        if opts[one] is not None and opts[limit] is not None:
            raise rf.error(limit, f"give {one} (the fit's {one}) or {limit} ({what}), not both")
    if opts["delay"] == 0 and opts["strictly_proper"] is not False:
        raise rf.error("delay", "expected an integer >= 1 for a strictly proper fit (no direct "
                                "feedthrough; strictly_proper = false allows 0), got 0")
    if band is not None:
        lo, hi = (float(v) for v in band)
        if not lo < hi:
            raise rf.error("band_hz", f"expected [lo, hi] with lo < hi, got [{lo:g}, {hi:g}]")
        f_lo, f_hi = data.band_hz
        if hi < f_lo * (1 - 1e-12) or lo > f_hi * (1 + 1e-12):
            raise rf.error("band_hz", f"expected a band overlapping the measured band {f_lo:g} "
                                      f".. {f_hi:g} Hz of {data.source}, got [{lo:g}, {hi:g}]")
        if lo < f_lo or hi > f_hi:  # the fit takes the points in the band: the same points
            clip = (max(lo, f_lo), min(hi, f_hi))
            rf.notes.append(f"{rf.key('band_hz')} [{lo:g}, {hi:g}] clipped to the measured "
                            f"band [{clip[0]:g}, {clip[1]:g}] Hz of {data.source}")
            lo, hi = clip
        opts["band_hz"] = (lo, hi)
    opts = {k: v for k, v in opts.items() if v is not None}
    lo, hi = opts.get("band_hz", data.band_hz)
    need = opts.get("order", 1) + 1
    inside = int(np.count_nonzero((data.frequency_hz >= lo) & (data.frequency_hz <= hi)))
    if inside < need:
        raise rf.error("band_hz" if "band_hz" in opts else "order",
                       f"expected at least {need} measured points of {data.source} in "
                       f"{lo:g} .. {hi:g} Hz (a fit of order {need - 1}), got {inside}")
    return opts


def _refuse_fit(r: Reader) -> None:
    """A ``fit`` table no caller has read (:func:`parse_plant` reads the one it fits)."""
    if r.has("fit") and "fit" not in r._seen:
        raise r.error("fit", "nothing is fitted to this measurement: a fit table sets the "
                             "rational model fitted to a plant known only by its data "
                             "([plant] kind = \"frd\" or \"records\" with no model, read by "
                             "the tasks that fit one); a measurement beside a model, or one "
                             "a task designs from directly, takes none")


def _member_error(rm: Reader, member: str, exc: ProblemError) -> ProblemError:
    """A family member's error under the key written in the file: ``files[k]`` for its file,
    the table's own key (``plant.measured.sigmas``) for a shared one."""
    if not (exc.key or "").startswith(member + "."):
        return exc
    rest = exc.key[len(member) + 1:]
    return ProblemError(exc.detail, source=exc.source,
                        key=member if rest == "file" else rm.key(rest))


def _parse_model(r: Reader, kind: str, fs_hz: float | None) -> DiscreteTF | ContinuousTF:
    if kind == "continuous":
        num = r.floats("num")
        den = r.floats("den")
        if not np.any(den):
            raise r.error("den", "expected a non-zero polynomial, got all zeros")
        if len(np.trim_zeros(num, "f")) > len(np.trim_zeros(den, "f")):
            raise r.error("num", f"improper plant: num has degree {len(num) - 1} > den degree "
                                 f"{len(den) - 1}")
        check_magnitude(r, (num, den, 1.0), "the plant's coefficients")
        return ContinuousTF(num, den)
    fs = r.float("fs_hz", positive=True) if fs_hz is None or r.has("fs_hz") else fs_hz
    delay = r.int("delay", 0, min=0, max=MAX_PLANT_DELAY)
    factored = r.has("num_factors") or r.has("den_factors") or r.has("gain")
    flat = r.has("num") or r.has("den")
    if factored and flat:
        raise r.error(None, "give either gain/num_factors/den_factors or num/den, not both")
    if factored:
        gain = r.float("gain")
        nf = r.matrix("num_factors", [], ragged=True)
        df = r.matrix("den_factors", [], ragged=True)
        plant = DiscreteTF.from_factors(gain, nf, df, fs, delay=delay)
    else:
        num = r.floats("num")
        den = r.floats("den")
        if not np.any(den):
            raise r.error("den", "expected a non-zero polynomial, got all zeros")
        den = np.concatenate([den, np.zeros(delay)])
        plant = DiscreteTF(num, den, fs)
    if plant.relative_degree < 0:
        raise r.error(None, f"improper plant: relative degree {plant.relative_degree} < 0")
    check_magnitude(r, plant.zpk(), "the plant's gain and roots")
    return plant


def check_magnitude(r: Reader, zpk, what: str) -> None:
    """Refuse (naming ``r``'s table) a gain or root beyond :data:`MAX_MAGNITUDE`: the loops
    built from it (``P C / (1 + P C)``) would overflow to inf and NaN."""
    big = max(abs(float(zpk[2])), *(np.max(np.abs(a), initial=0.0) for a in zpk[:2]))
    if not big <= MAX_MAGNITUDE:
        raise r.error(None, f"expected {what} within {MAX_MAGNITUDE:g} in magnitude, got "
                            f"{big:g}: the loops built from it would overflow")


def _array(r: Reader, name: str) -> np.ndarray:
    """A required 1-D or 3-D (``[k][out][in]``) list of numbers as a float array."""
    v = r.value(name, kind="list[float] or list[list[list[float]]]",
                doc="one value per f_hz (SISO) or an out x in matrix per f_hz (MIMO)")
    try:
        arr = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise r.error(name, "expected a list of numbers (or of out x in matrices of "
                            "numbers)") from None
    if arr.ndim not in (1, 3):
        raise r.error(name, f"expected a list of numbers or of out x in matrices, got an "
                            f"array of shape {arr.shape}")
    bad = ~np.isfinite(arr.reshape(arr.shape[0], -1)).all(axis=1)
    if bad.any():
        raise r.error(name, f"index {int(np.flatnonzero(bad)[0])}: expected finite numbers")
    return arr


def parse_measurement(r: Reader, *, fs_hz: float | None = None, continuous: bool = False,
                      shape=None) -> MeasuredResponse:
    """Parse a measured plant table (``kind = "frd"`` or ``"records"``).

    Forms (docs/design-notes.md, "Measured stages"; file formats in
    :mod:`synth.measured.readers`)::

        # a frequency response from a file (.csv, .npz, .mat), path relative to the
        # problem file (to the current directory for a dict problem)
        kind = "frd"; file = "data/stage.csv"; fs_hz = 50e3
        # continuous-time data (frequencies in Hz of G(j 2 pi f)): no fs_hz
        kind = "frd"; file = "stage.csv"; continuous = true
        # inline (how a python-control FrequencyResponseData is stored)
        kind = "frd"; fs_hz = 50e3; f_hz = [...]; re = [...]; im = [...]; std = [...]
        # options: averages = N (with a coherence column), sigmas = 1.0 (radius = sigmas std),
        # loop = "closed" (the data are T = PC/(1 + PC), measured with [controller] running)
        # input/output records (u, y), Welch ETFE with coherence radii
        kind = "records"; file = "records.npz"; fs_hz = 50e3
        frequency_samples = 4001; window = "hann"; overlap = 0.5

    Parameters
    ----------
    r : Reader
    fs_hz : float, optional
        Default sampling rate (the enclosing model's).
    continuous : bool
        Default of the ``continuous`` key (``True`` under a continuous model).
    shape : tuple, optional
        ``(outputs, inputs)`` the caller needs.

    Returns
    -------
    MeasuredResponse

    Raises
    ------
    ProblemError
        Naming the problem file and key, and for bad data the data file, its column or
        array and the row.
    """
    kind = r.str("kind", choices=MEASURED_KINDS)
    _refuse_fit(r)
    if r.has("files"):
        raise r.error("files", "expected one file = \"...\" here: this task reads one "
                               "measurement from this table, not a family (files = [...]); "
                               "give the family as [plant.measured] files = [...] under a "
                               "model plant table")
    sigmas = r.float("sigmas", 1.0, positive=True)
    loop = r.str("loop", "open", choices=("open", "closed"))
    read = _records_table if kind == "records" else _frd_table
    m = read(r, fs_hz, continuous, sigmas, shape)
    r.notes.extend(m.notes)  # a data file's ignored variables: the problem's notes
    return m if loop == "open" else dataclasses.replace(m, loop=loop)


def _records_table(r: Reader, fs_hz, continuous: bool, sigmas: float, shape
                   ) -> MeasuredResponse:
    """``kind = "records"``: input/output records, their Welch ETFE with coherence radii."""
    is_cont = r.bool("continuous", continuous)
    fs = r.float("fs_hz", positive=True) if fs_hz is None or r.has("fs_hz") else fs_hz
    m_grid = r.int("frequency_samples", 4001, min=3)
    window = r.str("window", "hann")
    try:
        from scipy import signal

        signal.get_window(window, 8)
    except (ValueError, TypeError) as exc:
        raise r.error("window", f"expected a scipy.signal.get_window name, got "
                                f"{window!r}: {exc}") from None
    overlap = r.float("overlap", 0.5, min=0.0, below=1.0)
    path, data = r.data_file("file", suffixes=RECORD_SUFFIXES)
    r.finish()
    notes: list = []
    try:
        u, y = read_records(path, data=data, fs_hz=fs, notes=notes)
        m = records_response(u, y, fs_hz=fs, frequency_samples=m_grid, window=window,
                             overlap=overlap, sigmas=sigmas, source=str(path),
                             expected_shape=shape)
    except ProblemError as exc:
        raise r.error("file", str(exc)) from None
    fs_m = None if is_cont else m.fs_hz
    return MeasuredResponse(m.frequency_hz, m.H, m.radius, fs_hz=fs_m, source=m.source,
                            notes=tuple(notes))


def _frd_table(r: Reader, fs_hz, continuous: bool, sigmas: float, shape) -> MeasuredResponse:
    """``kind = "frd"``: a frequency response from a data file or inline arrays."""
    is_cont = r.bool("continuous", continuous)
    if is_cont:
        if r.has("fs_hz"):
            raise r.error("fs_hz", "a continuous-time measurement (continuous = true) has no "
                                   "sampling rate: remove fs_hz")
        fs = None
    else:
        fs = r.float("fs_hz", positive=True) if fs_hz is None or r.has("fs_hz") else fs_hz
    averages = r.int("averages", None, min=1)
    if r.has("file"):
        for key in ("f_hz", "re", "im", "std", "coherence"):
            if r.has(key):
                raise r.error(key, "give the data in file or inline (f_hz, re, im), not both")
        path, data = r.data_file("file", suffixes=FRD_SUFFIXES)
        r.finish()
        try:
            return read_frd(path, fs_hz=fs, averages=averages, sigmas=sigmas,
                            expected_shape=shape, data=data)
        except ProblemError as exc:
            raise r.error("file", str(exc)) from None
    if not r.has("f_hz"):
        raise r.error(None, "expected the data: file = \"...\" or inline f_hz, re, im")
    f = r.floats("f_hz", min_length=2)
    re_ = _array(r, "re")
    im_ = _array(r, "im")
    if re_.shape != im_.shape:
        raise r.error("im", f"expected the shape of re {re_.shape}, got {im_.shape}")
    std = r.floats("std", None, nonneg=True)
    coh = r.floats("coherence", None)
    r.finish()
    try:
        return frd_from_arrays(f, re_ + 1j * im_, std=std, coherence=coh, fs_hz=fs,
                               averages=averages, sigmas=sigmas, source=r.source,
                               expected_shape=shape,
                               names=(r.key("f_hz"), r.key("re"), r.key("std")))
    except ProblemError as exc:
        raise ProblemError(exc.detail, source=r.source) from None
