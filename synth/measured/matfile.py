"""MATLAB ``.mat`` files of measured data: the variables synth reads, and the others.

A lab's ``.mat`` file holds more than the data synth reads: the sampling rate, the
operator's notes, the analyser's settings.  :func:`mat_variables` reads the file
(v5/v7 by :func:`scipy.io.loadmat`, v7.3 by :mod:`synth.measured.hdf5mat`) and
:func:`select_variables` picks the variables a reader wants under the file's own names
(``tfestimate``'s ``f`` and ``txy`` for ``f_hz`` and ``H``):

* a wanted variable is returned under synth's name, with the file's own name beside it,
  so that every error names the variable as the file spells it;
* a sampling rate ``fs``, ``Fs`` or ``fs_hz`` is checked against the problem's
  (a mismatch is a :class:`~synth.errors.ProblemError`, a ``ValueError``, naming the
  file, the variable and both values);
* every other variable is ignored, and named in a note (``MeasuredResponse.notes``, the
  ``problem.notes`` of the design JSON).
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

from ..errors import ProblemError
from .hdf5mat import is_mat73, read_mat73

__all__ = ["FS_NAMES", "MatVariables", "mat_variables", "select_variables"]

#: The names of a sampling rate (Hz) in a lab's file, checked against the problem's.
FS_NAMES = ("fs", "Fs", "fs_hz")
_RTOL = 1e-9


@dataclass(frozen=True)
class MatVariables:
    """The variables a reader wants from a ``.mat`` file.

    Attributes
    ----------
    arrays : dict
        synth's name (``f_hz``, ``H``, ``u``, ...) -> the array.
    names : dict
        synth's name -> the file's own name (``f_hz`` -> ``f`` for a tfestimate file).
    notes : tuple of str
        What was ignored, or not checked, and why.
    """

    arrays: dict
    names: dict
    notes: tuple = ()


def mat_variables(source, data: bytes) -> dict:
    """Every variable of a MATLAB file: name -> array (``None`` for one not readable here).

    Parameters
    ----------
    source : str
        The file, for messages.
    data : bytes
        Its content.

    Raises
    ------
    ProblemError
        Not a MATLAB file (or a v7.3 one without h5py).

    Examples
    --------
    >>> from scipy import io as sio
    >>> buf = io.BytesIO()
    >>> sio.savemat(buf, {"u": [1.0, 2.0], "notes": "lab 3"})
    >>> v = mat_variables("r.mat", buf.getvalue())
    >>> sorted(v), v["u"].shape
    (['notes', 'u'], (1, 2))
    """
    from scipy import io as sio

    if not is_mat73(data):
        try:
            raw = sio.loadmat(io.BytesIO(data), squeeze_me=False)
        except NotImplementedError:
            raw = None  # scipy's "use an HDF reader": v7.3 by its own test, read below
        except (ValueError, TypeError, OSError) as exc:
            raise ProblemError(f"expected a MATLAB .mat file (v5/v7): {exc}",
                               source=str(source)) from None
        if raw is not None:
            return {k: np.asarray(v) for k, v in raw.items() if not k.startswith("__")}
    skipped: list = []
    out = read_mat73(source, data, skipped=skipped)
    return {**dict.fromkeys(skipped), **out}


def _numeric(arr) -> bool:
    return arr is not None and (np.issubdtype(arr.dtype, np.number)
                                or arr.dtype == np.bool_)


def _fs_note(source, name, arr, fs_hz):
    """Check the file's sampling rate ``name`` against ``fs_hz``; a note when not checked."""
    if not _numeric(arr) or arr.size != 1:
        raise ProblemError(f"{name}: expected the sampling rate in Hz (one number), got "
                           f"{'shape ' + str(arr.shape) if arr is not None else 'no number'}",
                           source=str(source))
    v = complex(arr.ravel()[0])
    if v.imag != 0 or not (np.isfinite(v.real) and v.real > 0):
        raise ProblemError(f"{name}: expected a positive sampling rate in Hz, got {v.real:g}",
                           source=str(source))
    v = v.real
    if fs_hz is None:
        return (f"{source}: {name} = {v:g} Hz not checked: the measurement has no sampling "
                "rate here (continuous time, or none given)")
    if abs(v - fs_hz) > _RTOL * fs_hz:
        raise ProblemError(f"{name}: the file's sampling rate is {v:g} Hz, not the problem's "
                           f"fs_hz = {fs_hz:g} Hz (data measured at another rate, or a wrong "
                           "fs_hz)", source=str(source))
    return None


def select_variables(source, variables: dict, wanted: dict, *,
                     fs_hz: float | None = None) -> MatVariables:
    """The wanted variables of a ``.mat`` file, under synth's names (module docstring).

    Parameters
    ----------
    source : str
        The file, for messages.
    variables : dict
        :func:`mat_variables` of the file.
    wanted : dict
        synth's name -> the file names that give it, in order (``{"f_hz": ("f_hz", "f")}``);
        a name absent from the file is left out of the result (the caller says what is
        missing).
    fs_hz : float, optional
        The problem's sampling rate: ``fs``/``Fs``/``fs_hz`` of the file must agree with
        it to 1e-9 relative (``None``: not checked, and said so in a note).

    Returns
    -------
    MatVariables

    Raises
    ------
    ProblemError
        Two file names for one variable, a wanted variable that is not numeric, or a
        sampling rate other than the problem's.

    Examples
    --------
    >>> v = {"f": np.array([[1.0, 2.0]]), "txy": np.ones((2, 1)), "fs": np.array([[100.0]]),
    ...      "operator": np.array(["ab"])}
    >>> m = select_variables("a.mat", v, {"f_hz": ("f_hz", "f"), "H": ("H", "txy")},
    ...                      fs_hz=100.0)
    >>> sorted(m.arrays), m.names["f_hz"], m.notes
    (['H', 'f_hz'], 'f', ('a.mat: ignored variable operator (not read by synth; it reads f, \
txy and checks fs)',))
    >>> select_variables("a.mat", v, {"f_hz": ("f_hz", "f")}, fs_hz=200.0)
    Traceback (most recent call last):
    ...
    synth.errors.ProblemError: a.mat: fs: the file's sampling rate is 100 Hz, not the \
problem's fs_hz = 200 Hz (data measured at another rate, or a wrong fs_hz)
    """
    arrays, names, notes = {}, {}, []
    for name, spellings in wanted.items():
        present = [s for s in spellings if s in variables]
        if len(present) > 1:
            raise ProblemError(f"{present[1]}: give {' or '.join(present)} (both are {name}), "
                               "not both", source=str(source))
        if present:
            own = present[0]
            if not _numeric(variables[own]):
                got = "a cell, struct or string" if variables[own] is None \
                    else f"{variables[own].dtype}"
                raise ProblemError(f"{own}: expected a numeric array, got {got}",
                                   source=str(source))
            arrays[name], names[name] = variables[own], own
    rates = [n for n in FS_NAMES if n in variables and n not in names.values()]
    for name in rates:
        note = _fs_note(source, name, variables[name], fs_hz)
        if note:
            notes.append(note)
    ignored = sorted(set(variables) - set(names.values()) - set(rates))
    if ignored:
        checks = f" and checks {', '.join(rates)}" if rates and fs_hz is not None else ""
        notes.append(f"{source}: ignored variable{'s' if len(ignored) > 1 else ''} "
                     f"{', '.join(ignored)} (not read by synth; it reads "
                     f"{', '.join(names.values()) or 'none of them'}{checks})")
    return MatVariables(arrays, names, tuple(notes))
