"""MATLAB v7.3 ``.mat`` files (HDF5), read with h5py: the optional ``hdf5`` extra.

``save(..., '-v7.3')`` (MATLAB's choice for variables over 2 GB, and many labs' default)
writes an HDF5 file behind a 512-byte header ("MATLAB 7.3 MAT-file ..."), which
:func:`scipy.io.loadmat` cannot read.  :func:`read_mat73` returns the numeric variables as
:func:`scipy.io.loadmat` returns those of a v5/v7 file (``squeeze_me=False``), so the readers
of :mod:`synth.measured.readers` treat both alike:

* each variable is a dataset at the root with a ``MATLAB_class`` attribute; only the numeric
  classes are read (``double``, ``single``, the integer types, ``logical``); cells,
  structs, strings, sparse and empty arrays are left out, their names given to the caller
  (:mod:`synth.measured.matfile`: a wanted one is "not numeric", the others are ignored
  with a note);
* MATLAB stores arrays column-major: an ``m x n`` matrix is an ``(n, m)`` dataset, a
  ``n x out x in`` array an ``(in, out, n)`` one -- transposed back here (all axes
  reversed), so a column vector is ``(n, 1)`` as from :func:`scipy.io.loadmat`;
* complex arrays are a compound type with fields ``real`` and ``imag``.

h5py (a well-kept binding of the HDF Group's library) is not a base dependency:
``pip install 'synth[hdf5]'``; without it a v7.3 file gets a :class:`ProblemError` saying so
(or save with ``-v7``).
"""

from __future__ import annotations

import io

import numpy as np

from ..errors import ProblemError

__all__ = ["is_mat73", "read_mat73"]

_NUMERIC = {"double", "single", "int8", "uint8", "int16", "uint16", "int32", "uint32",
            "int64", "uint64", "logical"}
_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def is_mat73(data: bytes) -> bool:
    """Whether ``data`` is a MATLAB v7.3 file: an HDF5 signature, a header whose text says
    7.3, or one whose version field (bytes 124-127) has major version 2 --
    :func:`scipy.io.loadmat`'s own test, so every file it refuses as v7.3 is read here.

    Parameters
    ----------
    data : bytes
        The file's content.

    Examples
    --------
    >>> is_mat73(b"MATLAB 7.3 MAT-file".ljust(124) + bytes([0, 2]) + b"IM")
    True
    >>> is_mat73(b"MATLAB 5.0 MAT-file".ljust(124) + bytes([0, 1]) + b"IM")
    False
    """
    if _HDF5_SIGNATURE in (data[:8], data[512:520]) or data[:19].startswith(b"MATLAB 7.3"):
        return True
    if len(data) < 128 or 0 in data[:4]:   # too short, or a MATLAB v4 file
        return False
    version = data[124:128]
    return version[1 if version[2:3] == b"I" else 0] == 2


def read_mat73(source, data: bytes, *, skipped: list | None = None) -> dict[str, np.ndarray]:
    """The numeric variables of a MATLAB v7.3 file, in MATLAB's shape (module docstring).

    Parameters
    ----------
    source : str
        The file, for messages.
    data : bytes
        The file's content.
    skipped : list, optional
        Receives the names of the variables left out (cells, structs, strings, sparse and
        empty arrays), so that a reader can name them.

    Returns
    -------
    dict
        Variable name -> array (complex where MATLAB's is).

    Raises
    ------
    ProblemError
        h5py is not installed, or ``data`` is not an HDF5 file.

    Examples
    --------
    A ``3 x 1`` MATLAB column is stored as a ``(1, 3)`` dataset and read back as ``(3, 1)``:

    >>> import h5py
    >>> buf = io.BytesIO()
    >>> with h5py.File(buf, "w") as f:
    ...     f.create_dataset("f", data=[[10.0, 20.0, 30.0]]).attrs["MATLAB_class"] = b"double"
    ...     z = np.array([[(1.0, -1.0)]], dtype=[("real", "<f8"), ("imag", "<f8")])
    ...     f.create_dataset("txy", data=z).attrs["MATLAB_class"] = b"double"
    >>> v = read_mat73("x.mat", buf.getvalue())
    >>> v["f"].shape, v["txy"].tolist()
    ((3, 1), [[(1-1j)]])
    """
    try:
        import h5py
    except ImportError:
        raise ProblemError("MATLAB v7.3 (HDF5) files need the optional HDF5 reader: pip "
                           "install 'synth[hdf5]' (h5py), or save the file with -v7",
                           source=str(source)) from None
    try:
        f = h5py.File(io.BytesIO(data), "r")
    except OSError as exc:
        raise ProblemError(f"expected a MATLAB v7.3 (HDF5) .mat file: {exc}",
                           source=str(source)) from None
    out = {}
    with f:
        for name, obj in f.items():
            if name.startswith("#"):
                continue   # '#refs#', '#subsystem#'
            if not isinstance(obj, h5py.Dataset):   # a struct is a group
                _skip(skipped, name)
                continue
            cls = obj.attrs.get("MATLAB_class", b"")
            cls = cls.decode() if isinstance(cls, bytes) else str(cls)
            if (cls not in _NUMERIC or "MATLAB_empty" in obj.attrs
                    or "MATLAB_sparse" in obj.attrs):
                _skip(skipped, name)
                continue
            arr = np.asarray(obj[()])
            if arr.dtype.names is not None:
                if not {"real", "imag"} <= set(arr.dtype.names):
                    _skip(skipped, name)
                    continue
                arr = arr["real"] + 1j * arr["imag"]
            out[name] = arr.T
    return out


def _skip(skipped: list | None, name: str) -> None:
    if skipped is not None:
        skipped.append(name)
