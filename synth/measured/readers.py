"""Measured-data files: frequency-response data (FRD) and input/output records.

Formats (docs/design-notes.md, "Measured stages"):

FRD (``kind = "frd"``)
    * ``.csv`` -- optional ``#`` comment lines, then a header naming the columns: ``f_hz`` and
      either ``re,im`` or ``mag_db,phase_deg`` (``H = 10^(mag_db/20) e^{j phase_deg pi/180}``),
      optionally ``std`` **or** ``coherence``; then one row per frequency.  SISO only.
    * ``.npz`` -- arrays ``f_hz`` (n,), ``H`` (complex, (n,) or (n, out, in)), optional
      ``std`` (n,) or ``coherence`` (n,).
    * ``.mat`` (MATLAB v5/v7, :func:`scipy.io.loadmat`; v7.3 (HDF5) with the optional
      ``hdf5`` extra, :mod:`synth.measured.hdf5mat`) -- the ``.npz`` names, or
      ``tfestimate``'s ``f`` and ``txy`` for ``f_hz`` and ``H``.  A ``.mat`` file's other
      variables are ignored and named in ``MeasuredResponse.notes``, its ``fs`` (``Fs``,
      ``fs_hz``) checked against the problem's (:mod:`synth.measured.matfile`); errors name
      the variables as the file spells them.

Records (``kind = "records"``)
    * ``.npz`` / ``.mat`` -- ``u`` and ``y`` as task ``fir_inverse`` reads them (``(m, n, m)``
      and ``(m, n, l)``, experiment ``j`` exciting input ``j``), or 1-D ``(n,)`` arrays for
      one SISO experiment;
    * ``.csv`` -- a header ``u,y`` and one row per sample (SISO).

    A constant input is refused as such: it excites no frequency.

The radius convention: ``std`` is the standard deviation of each component (real and
imaginary part) of the complex estimate -- for small errors, the standard deviation of
``|H_hat|`` (Bendat and Piersol's random error times ``|H|``) -- and the disc radius is
``radius = sigmas * std`` (``sigmas = 1`` unless the problem file says otherwise;
for a circular Gaussian error ``P(|error| <= k std) = 1 - exp(-k^2/2)``: 39 % at ``k = 1``,
86 % at 2, 98.9 % at 3).  A ``coherence`` column (magnitude-squared, ``0 < gamma^2 <= 1``)
with ``averages = N`` gives ``std = |H| sqrt((1 - gamma^2)/(2 gamma^2 N))``
(:func:`~synth.measured.uncertainty.coherence_radius`); records give it from the Welch
estimate's own coherence with ``N`` = the number of segments.

Every error is a :class:`~synth.errors.ProblemError` naming the file, the column or array,
and the row (``line k`` of a CSV file, counting from 1 with the header; ``index k`` of an
array, counting from 0).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ..errors import ProblemError
from .csvfile import finite_columns, read_csv
from .identify import check_records, constant_input, etfe
from .matfile import mat_variables, select_variables
from .response import MeasuredResponse, check_measurement
from .uncertainty import coherence_radius

__all__ = ["FRD_SUFFIXES", "RECORD_SUFFIXES", "frd_from_arrays", "read_frd", "read_records",
           "records_response"]

FRD_SUFFIXES = (".csv", ".npz", ".mat")
RECORD_SUFFIXES = (".csv", ".npz", ".mat")
#: The variables of a ``.mat`` FRD file: synth's name -> the file's names (tfestimate's).
_FRD_MAT = {"f_hz": ("f_hz", "f"), "H": ("H", "txy"), "std": ("std",),
            "coherence": ("coherence",)}


def _fail(source, message):
    return ProblemError(message, source=str(source))


def _data(path, data: bytes | None) -> bytes:
    if data is not None:
        return data
    try:
        return Path(path).read_bytes()
    except FileNotFoundError:
        raise _fail(path, "no such data file") from None
    except OSError as exc:
        raise _fail(path, f"cannot read the data file: {exc}") from None


def _suffix(path, allowed) -> str:
    suffix = Path(path).suffix.lower()
    if suffix not in allowed:
        raise _fail(path, f"unknown data file extension {suffix or '(none)'!r}: expected one "
                          f"of {', '.join(allowed)}")
    return suffix


def _read_npz(source, data: bytes) -> dict:
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            return {k: np.asarray(z[k]) for k in z.files}
    except (OSError, ValueError, EOFError) as exc:
        raise _fail(source, f"expected an .npz archive (numpy.savez): {exc}") from None


def _vector(source, name, arr) -> np.ndarray:
    """A MATLAB row/column vector (or a 1-D array) as 1-D."""
    arr = np.asarray(arr)
    if arr.ndim == 2 and 1 in arr.shape:
        return arr.ravel()
    if arr.ndim != 1:
        raise _fail(source, f"{name}: expected a vector, got shape {arr.shape}")
    return arr


def _radius(source, H, std, coherence, *, averages, sigmas, std_name="std",
            row=lambda i: f"index {i}"):
    if std is not None and coherence is not None:
        raise _fail(source, "give a std or a coherence column, not both")
    if coherence is not None:
        if averages is None:
            raise _fail(source, "a coherence column needs averages = N (the number of "
                                "averaged segments) in the plant table")
        g2 = np.asarray(coherence, dtype=float)
        bad = ~np.isfinite(g2) | ~(g2 > 0) | (g2 > 1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise _fail(source, f"coherence: {row(i)}: expected a magnitude-squared "
                                f"coherence in (0, 1], got {g2[i]:g}")
        if H.ndim != 1:
            raise _fail(source, "coherence: supported for a SISO response only (give std)")
        return sigmas * coherence_radius(H, g2, averages)
    if averages is not None:
        raise _fail(source, "averages is given but the data have no coherence column")
    if std is None:
        return None
    std = np.asarray(std, dtype=float)
    bad = ~np.isfinite(std) | (std < 0)
    if std.shape == (H.shape[0],) and bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise _fail(source, f"{std_name}: {row(i)}: expected a finite value >= 0, got "
                            f"{std[i]:g}")
    return sigmas * std


def frd_from_arrays(f_hz, H, *, std=None, coherence=None, fs_hz: float | None,
                    averages: int | None = None, sigmas: float = 1.0, source: str = "<data>",
                    expected_shape=None, names=("f_hz", "H", "std"),
                    row=lambda i: f"index {i}", notes=()) -> MeasuredResponse:
    """A :class:`MeasuredResponse` from arrays, with the radius convention of the module.

    Parameters
    ----------
    f_hz : array_like, shape (n,)
    H : array_like of complex, shape (n,) or (n, out, in)
    std : array_like, shape (n,), optional
        Standard deviation of each component of the estimate; ``radius = sigmas * std``.
    coherence : array_like, shape (n,), optional
        Magnitude-squared coherence (needs ``averages``); instead of ``std``.
    fs_hz : float or None
        Sampling rate of a discrete measurement, ``None`` for a continuous one.
    averages : int, optional
    sigmas : float
        Radius in standard deviations (default 1).
    source : str
    expected_shape : tuple, optional
        ``(out, in)`` the caller needs.
    names, row
        Column names and row labeller for the messages (:func:`check_measurement`).
    notes : tuple of str, optional
        The reader's notes (``MeasuredResponse.notes``).

    Examples
    --------
    >>> m = frd_from_arrays([10.0, 20.0], [1.0, 1j], coherence=[0.5, 1.0], averages=8,
    ...                     fs_hz=None)
    >>> m.radius
    array([0.25, 0.  ])
    """
    f, Hc, _ = check_measurement(f_hz, H, None, fs_hz=fs_hz, source=source,
                                 names=(names[0], names[1], names[2]), row=row,
                                 expected_shape=expected_shape)
    radius = _radius(source, Hc, std, coherence, averages=averages, sigmas=sigmas,
                     std_name=names[2], row=row)
    f, Hc, radius = check_measurement(f, Hc, radius, fs_hz=fs_hz, source=source,
                                      names=names, row=row)
    return MeasuredResponse(f, Hc, radius, fs_hz=fs_hz, source=source, notes=tuple(notes))


def read_frd(path, *, fs_hz: float | None, averages: int | None = None, sigmas: float = 1.0,
             expected_shape=None, data: bytes | None = None,
             source: str | None = None) -> MeasuredResponse:
    """Read a measured frequency response (``.csv``, ``.npz`` or ``.mat``).

    Parameters
    ----------
    path : str or pathlib.Path
        The file; its extension selects the format (module docstring).
    fs_hz : float or None
        Sampling rate of a discrete measurement (frequencies must be ``<= fs/2``);
        ``None`` for a continuous-time measurement.
    averages, sigmas, expected_shape
        As :func:`frd_from_arrays`.
    data : bytes, optional
        The file's content when already read (the problem reader hashes what it reads).
    source : str, optional
        Name in messages (default ``str(path)``).

    Returns
    -------
    MeasuredResponse

    Raises
    ------
    ProblemError
        A missing or unreadable file, an unknown extension, a missing column or array,
        and every invalid value (naming the column and the row).

    Examples
    --------
    >>> csv = b"# a stage\\nf_hz,re,im,std\\n0,1,0,0.01\\n100,0.5,-0.5,0.02\\n"
    >>> m = read_frd("stage.csv", fs_hz=1000.0, data=csv)
    >>> m.H, m.radius
    (array([1. +0.j , 0.5-0.5j]), array([0.01, 0.02]))
    >>> read_frd("stage.csv", fs_hz=1000.0, data=csv.replace(b"100,", b"600,"))
    Traceback (most recent call last):
    ...
    synth.errors.ProblemError: stage.csv: f_hz: line 4: 600 Hz is above the Nyquist \
frequency fs/2 = 500 Hz of a measurement sampled at 1000 Hz
    """
    src = source or str(path)
    suffix = _suffix(path, FRD_SUFFIXES)
    raw = _data(path, data)
    common = dict(fs_hz=fs_hz, averages=averages, sigmas=sigmas, source=src,
                  expected_shape=expected_shape)
    if suffix == ".csv":
        return _csv_frd(src, raw, common)
    return _array_frd(src, raw, suffix, common)


def _csv_frd(src, raw, common) -> MeasuredResponse:
    """The response of a CSV file: ``f_hz`` and ``re,im`` or ``mag_db,phase_deg`` columns."""
    cols, row = read_csv(src, raw, [("f_hz", "re", "im", "mag_db", "phase_deg", "std",
                                      "coherence")])
    if "f_hz" not in cols:
        raise _fail(src, "missing column 'f_hz' (the header must name f_hz and re,im or "
                         "mag_db,phase_deg)")
    rect = {"re", "im"} & cols.keys()
    polar = {"mag_db", "phase_deg"} & cols.keys()
    if rect and polar:
        raise _fail(src, "give re,im or mag_db,phase_deg columns, not both")
    if polar:
        for c in ("mag_db", "phase_deg"):
            if c not in cols:
                raise _fail(src, f"missing column {c!r} (polar data need mag_db and "
                                 "phase_deg)")
        finite_columns(src, cols, ("mag_db", "phase_deg"), row)
        H = 10 ** (cols["mag_db"] / 20) * np.exp(1j * np.deg2rad(cols["phase_deg"]))
        h_name = "mag_db/phase_deg"
    else:
        for c in ("re", "im"):
            if c not in cols:
                raise _fail(src, f"missing column {c!r} (give re,im or "
                                 "mag_db,phase_deg)")
        finite_columns(src, cols, ("re", "im"), row)
        H = cols["re"] + 1j * cols["im"]
        h_name = "re/im"
    return frd_from_arrays(cols["f_hz"], H, std=cols.get("std"),
                           coherence=cols.get("coherence"), names=("f_hz", h_name, "std"),
                           row=row, **common)


def _array_frd(src, raw, suffix, common) -> MeasuredResponse:
    """The response of an ``.npz`` or ``.mat`` file (``f_hz``, ``H``, ``std``, ``coherence``;
    a ``.mat`` file's other variables ignored with a note, its ``fs`` checked)."""
    if suffix == ".mat":
        sel = select_variables(src, mat_variables(src, raw), _FRD_MAT, fs_hz=common["fs_hz"])
        arrays, own, notes = sel.arrays, sel.names, sel.notes
    else:
        arrays, notes = _read_npz(src, raw), ()
        own = {k: k for k in arrays}
    for name in ("f_hz", "H"):
        if name not in arrays:
            alias = " (or tfestimate's f, txy)" if suffix == ".mat" else ""
            raise _fail(src, f"missing array {name!r}{alias}: expected f_hz and H, got "
                             f"{sorted(own.values()) or 'none'}")
    unknown = sorted(set(arrays) - {"f_hz", "H", "std", "coherence"})
    if unknown:
        raise _fail(src, f"unknown array {unknown[0]!r} (allowed: f_hz, H, std, coherence)")
    f = _vector(src, own["f_hz"], arrays["f_hz"])
    H = arrays["H"]
    if suffix == ".mat" and H.ndim == 2:
        H = _vector(src, own["H"], H)
    opt = {k: _vector(src, own[k], arrays[k]) for k in ("std", "coherence") if k in arrays}
    return frd_from_arrays(f, H, std=opt.get("std"), coherence=opt.get("coherence"),
                           names=(own["f_hz"], own["H"], own.get("std", "std")), notes=notes,
                           **common)


def read_records(path, *, data: bytes | None = None, source: str | None = None,
                 fs_hz: float | None = None, notes: list | None = None):
    """Input/output records ``(u, y)`` in the layout of task ``fir_inverse``.

    Returns ``u`` of shape ``(m, n, m)`` and ``y`` of shape ``(m, n, l)``; a SISO file
    (1-D ``u``, ``y`` or a CSV ``u,y``) gives ``(1, n, 1)`` arrays.  A ``.mat`` file's
    other variables are ignored (named in a note), its ``fs``/``Fs``/``fs_hz`` checked
    against ``fs_hz`` (:mod:`synth.measured.matfile`).

    Parameters
    ----------
    path, data, source
        As :func:`read_frd`.
    fs_hz : float, optional
        The problem's sampling rate, which a ``.mat`` file's own must equal (``None``: not
        checked, said in a note).
    notes : list, optional
        Receives the notes of the reader (ignored variables).

    Raises
    ------
    ProblemError
        As :func:`read_frd`, and for an input that is constant (it excites no frequency).

    Examples
    --------
    >>> u, y = read_records("r.csv", data=b"u,y\\n1,0.5\\n-1,-0.5\\n0,0\\n")
    >>> u.shape, y[0, :, 0].tolist()
    ((1, 3, 1), [0.5, -0.5, 0.0])
    >>> read_records("r.csv", data=b"u,y\\n1,0.5\\n1,-0.5\\n1,0\\n")
    Traceback (most recent call last):
    ...
    synth.errors.ProblemError: input 'u' of r.csv is constant (value 1): it excites no \
frequency
    """
    src = source or str(path)
    suffix = _suffix(path, RECORD_SUFFIXES)
    raw = _data(path, data)
    row = None
    if suffix == ".csv":
        arrays, row = read_csv(src, raw, [("u", "y")])
    elif suffix == ".npz":
        arrays = _read_npz(src, raw)
    else:
        sel = select_variables(src, mat_variables(src, raw), {"u": ("u",), "y": ("y",)},
                               fs_hz=fs_hz)
        arrays = sel.arrays
        if notes is not None:
            notes.extend(sel.notes)
    for name in ("u", "y"):
        if name not in arrays:
            raise _fail(src, f"missing {'column' if suffix == '.csv' else 'array'} {name!r}: "
                             f"expected u and y, got {sorted(arrays) or 'none'}")
    unknown = sorted(set(arrays) - {"u", "y"})
    if unknown:
        raise _fail(src, f"unknown array {unknown[0]!r} (allowed: u, y)")
    u, y = np.asarray(arrays["u"]), np.asarray(arrays["y"])
    if u.ndim <= 2 and y.ndim <= 2:
        u, y = _vector(src, "u", u), _vector(src, "y", y)
        if u.size != y.size:
            raise _fail(src, f"y: expected {u.size} samples (as u), got {y.size}")
        for name, arr in (("u", u), ("y", y)):
            bad = ~np.isfinite(arr.astype(float))
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                where = row(i) if row is not None else f"index {i}"
                raise _fail(src, f"{name}: {where}: expected finite values, got {arr[i]}")
        u, y = u[None, :, None], y[None, :, None]
    try:
        u, y = check_records(u, y)
    except ProblemError as exc:
        raise _fail(src, exc.detail) from None
    const = constant_input(u)
    if const is not None:
        j, v = const
        where = "" if u.shape[0] == 1 else f" in experiment {j} (u[{j}, :, {j}])"
        raise ProblemError(f"input 'u' of {src} is constant{where} (value {v:g}): it excites "
                           "no frequency")
    return u, y


def records_response(u, y, *, fs_hz: float, frequency_samples: int = 4001,
                     window: str = "hann", overlap: float = 0.5, sigmas: float = 1.0,
                     source: str = "<records>", expected_shape=None) -> MeasuredResponse:
    """The Welch ETFE of records as a :class:`MeasuredResponse` with coherence radii.

    ``radius = sigmas * |G| sqrt((1 - gamma^2)/(2 gamma^2 N))`` with ``N`` the number of
    Welch segments (optimistic for overlapping segments: they are not independent); for
    MIMO records the square root of the sum of the squared element radii (a bound on the
    spectral norm of an error whose elements lie in their discs).

    Parameters
    ----------
    u, y, fs_hz, frequency_samples, window, overlap, sigmas, source, expected_shape
        As :func:`~synth.measured.identify.etfe` (up to ``overlap``) and :func:`frd_from_arrays`.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> u = rng.standard_normal(8000)
    >>> y = 0.5 * u + 0.05 * rng.standard_normal(8000)
    >>> m = records_response(u[None, :, None], y[None, :, None], fs_hz=1000.0,
    ...                      frequency_samples=65)
    >>> m.H.shape, bool(np.allclose(m.H, 0.5, atol=0.05)), bool(np.all(m.radius < 0.02))
    ((65,), True, True)
    """
    try:
        est = etfe(u, y, fs_hz=fs_hz, frequency_samples=frequency_samples, window=window,
                   overlap=overlap, coherence=True)
    except ProblemError as exc:
        raise _fail(source, exc.detail) from None
    coh = est.coherence
    bad = ~(coh > 0)
    if bad.any():
        k = int(np.argwhere(bad)[0][0])
        raise _fail(source, f"the output has no coherence with the input at "
                            f"{est.frequency_hz[k]:g} Hz (Welch bin {k}): no estimate there")
    r = sigmas * coherence_radius(est.G, coh, est.segments)
    radius = np.sqrt(np.sum(r**2, axis=(1, 2)))
    H = est.G[:, 0, 0] if est.G.shape[1:] == (1, 1) else est.G
    return frd_from_arrays(est.frequency_hz, H, std=radius, fs_hz=fs_hz, source=source,
                           expected_shape=expected_shape, names=("f_hz", "H", "radius"))
