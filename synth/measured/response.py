"""A measured frequency response: the plant interface on data.

:class:`MeasuredResponse` is what a ``kind = "frd"`` or ``kind = "records"`` plant table
becomes (:mod:`synth.measured.readers`): complex response values at measured frequencies,
optionally with the radius of an uncertainty disc around each value
(:mod:`synth.measured.uncertainty`).  It implements :class:`synth.plant.Plant` with
``model = None``, and it is known *only at its measured frequencies*:
:meth:`MeasuredResponse.frequency_response` refuses any other grid instead of
interpolating, so that a certificate computed from it never claims anything between the
measured points or outside the measured band (docs/design-notes.md, "Measured stages").

:func:`check_measurement` is the one validation of measured data; its messages name the
file, the column (or array) and the row.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..errors import ProblemError

__all__ = ["MeasuredResponse", "check_measurement"]

_RTOL = 1e-12


def _index_label(i: int) -> str:
    return f"index {i}"


def check_measurement(frequency_hz, H, radius=None, *, fs_hz: float | None = None,
                      source: str = "<data>", names=("f_hz", "H", "radius"),
                      row: Callable[[int], str] = _index_label, expected_shape=None):
    """Validate measured data; return ``(frequency_hz, H, radius)`` as arrays.

    Parameters
    ----------
    frequency_hz : array_like, shape (n,)
        Strictly increasing, finite, ``>= 0``; at most ``fs_hz / 2`` for a discrete
        measurement.
    H : array_like, shape (n,) or (n, out, in)
        Finite complex values; an ``(n, 1, 1)`` response is returned as ``(n,)``.
    radius : array_like, shape (n,), optional
        Finite, ``>= 0``.
    fs_hz : float, optional
        Sampling rate of a discrete measurement (``None``: continuous time).
    source : str
        The file, for the messages.
    names : tuple of str
        How the file names the frequency, response and radius data (column or array
        names), for the messages.
    row : callable
        ``row(i)`` names data row ``i`` in the messages (``"line 7"`` for a CSV file).
    expected_shape : tuple of int, optional
        ``(out, in)`` the caller needs; ``(1, 1)`` for a SISO plant.

    Returns
    -------
    frequency_hz : ndarray of float
    H : ndarray of complex
    radius : ndarray of float or None

    Raises
    ------
    ProblemError
        Naming ``source``, the column and the first offending row.

    Examples
    --------
    >>> check_measurement([0.0, 10.0], [1.0, 0.5j], fs_hz=100.0)[1]
    array([1.+0.j , 0.+0.5j])
    >>> check_measurement([10.0, 10.0], [1.0, 0.5], source="a.csv")
    Traceback (most recent call last):
    ...
    synth.errors.ProblemError: a.csv: f_hz: index 1: expected strictly increasing \
frequencies, got 10 after 10 (repeated)
    """
    f_name, h_name, r_name = names

    def fail(name, message):
        return ProblemError(f"{name}: {message}", source=source)

    f, H = _arrays(fail, frequency_hz, H, f_name, h_name)
    _check_grid(fail, f, H, fs_hz, f_name, h_name, row)
    shape = (1, 1) if H.ndim == 1 else H.shape[1:]
    if expected_shape is not None and tuple(expected_shape) != shape:
        raise fail(h_name, f"expected a {expected_shape[0]}x{expected_shape[1]} response "
                           f"(outputs x inputs), got {shape[0]}x{shape[1]}")
    if radius is not None:
        radius = _checked_radius(fail, radius, f, f_name, r_name, row)
    return f, H, radius


def _arrays(fail, frequency_hz, H, f_name, h_name):
    """The frequencies as 1-D floats and the response as complex, ``(n, 1, 1)`` as ``(n,)``."""
    f = np.asarray(frequency_hz)
    if f.ndim != 1 or not np.issubdtype(f.dtype, np.number) or np.iscomplexobj(f):
        raise fail(f_name, f"expected a 1-D array of real frequencies, got shape {f.shape} "
                           f"of {f.dtype}")
    f = f.astype(float)
    H = np.asarray(H)
    if not np.issubdtype(H.dtype, np.number):
        raise fail(h_name, f"expected numbers, got {H.dtype}")
    H = H.astype(complex)
    if H.ndim not in (1, 3):
        raise fail(h_name, f"expected shape (n,) (SISO) or (n, out, in) (MIMO), got {H.shape}")
    if H.shape[0] != f.size:
        raise fail(h_name, f"expected {f.size} rows (one per {f_name}), got {H.shape[0]}")
    if H.ndim == 3 and H.shape[1:] == (1, 1):
        H = H[:, 0, 0]
    return f, H


def _check_grid(fail, f, H, fs_hz, f_name, h_name, row):
    """Refuse fewer than 2 points, non-finite values, and frequencies not rising in [0, fs/2]."""
    if f.size < 2:
        raise fail(f_name, f"expected at least 2 measured frequencies, got {f.size}")
    for name, arr in ((f_name, f), (h_name, H)):
        bad = ~np.isfinite(arr.reshape(arr.shape[0], -1)).all(axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise fail(name, f"{row(i)}: expected finite values, got {arr[i]}")
    if f[0] < 0:
        raise fail(f_name, f"{row(0)}: expected frequencies >= 0, got {f[0]:g}")
    step = np.diff(f)
    if np.any(step <= 0):
        i = int(np.flatnonzero(step <= 0)[0]) + 1
        what = "repeated" if step[i - 1] == 0 else "unsorted"
        raise fail(f_name, f"{row(i)}: expected strictly increasing frequencies, got "
                           f"{f[i]:g} after {f[i - 1]:g} ({what})")
    if fs_hz is not None and f[-1] > fs_hz / 2 * (1 + _RTOL):
        i = int(np.flatnonzero(f > fs_hz / 2 * (1 + _RTOL))[0])
        raise fail(f_name, f"{row(i)}: {f[i]:g} Hz is above the Nyquist frequency "
                           f"fs/2 = {fs_hz / 2:g} Hz of a measurement sampled at {fs_hz:g} Hz")


def _checked_radius(fail, radius, f, f_name, r_name, row):
    """The radii as floats: one per frequency, finite and ``>= 0``."""
    radius = np.asarray(radius, dtype=float)
    if radius.shape != (f.size,):
        raise fail(r_name, f"expected {f.size} values (one per {f_name}), got shape "
                           f"{radius.shape}")
    bad = ~np.isfinite(radius) | (radius < 0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise fail(r_name, f"{row(i)}: expected a finite value >= 0, got {radius[i]:g}")
    return radius


@dataclass(frozen=True, eq=False)
class MeasuredResponse:
    """A measured frequency response (the plant interface with ``model = None``).

    Parameters
    ----------
    frequency_hz : array_like, shape (n,)
        The measured frequencies in Hz: strictly increasing, ``>= 0``, at most ``fs/2``.
    H : array_like, shape (n,) or (n, out, in)
        The complex response (outputs x inputs for MIMO; ``(n, 1, 1)`` is stored as SISO).
    radius : array_like, shape (n,), optional
        Absolute radius ``r_k`` of the uncertainty disc ``H_k + r_k Delta``, ``|Delta| <= 1``
        (:mod:`synth.measured.uncertainty`); for MIMO a bound on the spectral norm of the
        error.  ``None``: the values are taken as exact.
    fs_hz : float, optional
        Sampling rate of a discrete-time measurement; ``None`` for a continuous one.
    source : str
        Where the data came from (a file name), for messages.
    fit_options : dict, optional
        Keyword arguments of :func:`synth.measured.fit.fit_model` for the rational model
        :func:`synth.plant.design_model` fits to these data (a problem file's
        ``[plant.fit]`` table, :func:`synth.problem.sections.parse_fit`); default ``{}``: the fit's
        own defaults.  Not data: it takes no part in the validation.
    loop : {"open", "closed"}
        ``"closed"``: ``H`` is a measured closed loop ``T``, which a task turns into the
        plant with its controller (:func:`synth.measured.closed_loop.open_loop_from_closed`).
    notes : tuple of str, optional
        What the reader of the data file ignored or left unchecked (variables of a ``.mat``
        file synth does not read, :mod:`synth.measured.matfile`); the problem collects them
        into the design JSON's ``problem.notes``.  Not data.

    Raises
    ------
    ProblemError
        Invalid data (:func:`check_measurement`).

    Examples
    --------
    >>> m = MeasuredResponse([0.0, 1000.0, 2000.0], [1.0, 0.5 - 0.5j, -0.2j], fs_hz=8000.0)
    >>> m.omega.round(4), m.model is None, m.measurement is m
    (array([0.    , 0.7854, 1.5708]), True, True)
    >>> m.frequency_response(m.omega)[1]
    np.complex128(0.5-0.5j)
    >>> m.frequency_response([0.1])
    Traceback (most recent call last):
    ...
    ValueError: <data>: a measured response is known only at its 3 measured frequencies \
(0 to 2000 Hz); evaluate on plant.measurement.omega, not on another grid (got 1 points)
    """

    frequency_hz: np.ndarray
    H: np.ndarray
    radius: np.ndarray | None = None
    fs_hz: float | None = None
    source: str = "<data>"
    fit_options: dict = field(default_factory=dict)
    loop: str = "open"
    notes: tuple = ()

    def __post_init__(self):
        fs = None if self.fs_hz is None else float(self.fs_hz)
        if fs is not None and not (np.isfinite(fs) and fs > 0):
            raise ProblemError(f"fs_hz: expected a positive sampling rate, got {fs}",
                               source=self.source)
        f, H, r = check_measurement(self.frequency_hz, self.H, self.radius, fs_hz=fs,
                                    source=self.source)
        for arr in (f, H, r):
            if arr is not None:
                arr.setflags(write=False)
        object.__setattr__(self, "frequency_hz", f)
        object.__setattr__(self, "H", H)
        object.__setattr__(self, "radius", r)
        object.__setattr__(self, "fs_hz", fs)
        object.__setattr__(self, "fit_options", dict(self.fit_options))
        object.__setattr__(self, "notes", tuple(str(n) for n in self.notes))
        if self.loop not in ("open", "closed"):
            raise ProblemError(f"loop: expected 'open' or 'closed', got {self.loop!r}",
                               source=self.source)

    # -- the plant interface -------------------------------------------------
    @property
    def model(self) -> None:
        """``None``: a measurement has no parametric model (:func:`synth.plant.require_model`)."""
        return None

    @property
    def measurement(self) -> MeasuredResponse:
        """The measured data: itself."""
        return self

    @property
    def omega(self) -> np.ndarray:
        """The measured grid: rad/sample ``2 pi f / fs`` (discrete) or rad/s ``2 pi f``."""
        w = 2 * np.pi * self.frequency_hz
        return w / self.fs_hz if self.fs_hz is not None else w

    def frequency_response(self, omega) -> np.ndarray:
        """The measured ``H`` when ``omega`` is the measured grid :attr:`omega`.

        Parameters
        ----------
        omega : array_like
            The measured grid (rad/sample, or rad/s in continuous time).

        Raises
        ------
        ValueError
            On any other grid: a measured response is not interpolated.
        """
        w = np.asarray(omega, dtype=float)
        ref = self.omega
        if w.shape == ref.shape and np.allclose(w, ref, rtol=_RTOL, atol=0.0):
            return self.H.copy()
        lo, hi = self.band_hz
        raise ValueError(f"{self.source}: a measured response is known only at its "
                         f"{ref.size} measured frequencies ({lo:g} to {hi:g} Hz); evaluate "
                         f"on plant.measurement.omega, not on another grid (got {w.size} "
                         "points)")

    # -- descriptions ----------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        """``(outputs, inputs)``; ``(1, 1)`` for SISO."""
        return (1, 1) if self.H.ndim == 1 else tuple(self.H.shape[1:])

    @property
    def band_hz(self) -> tuple[float, float]:
        """Lowest and highest measured frequency."""
        return float(self.frequency_hz[0]), float(self.frequency_hz[-1])

    @property
    def largest_gap_hz(self) -> float:
        """The widest spacing between neighbouring measured frequencies.

        Examples
        --------
        >>> MeasuredResponse([1.0, 2.0, 10.0], [1, 1, 1]).largest_gap_hz
        8.0
        """
        return float(np.max(np.diff(self.frequency_hz)))

    def __len__(self) -> int:
        return int(self.frequency_hz.size)

    def __repr__(self) -> str:
        lo, hi = self.band_hz
        kind = f"fs_hz={self.fs_hz:g}" if self.fs_hz is not None else "continuous"
        r = "" if self.radius is None else ", with radius"
        return (f"MeasuredResponse({len(self)} points, {lo:g}..{hi:g} Hz, "
                f"{self.shape[0]}x{self.shape[1]}, {kind}{r}, source={self.source!r})")
