"""MATLAB v7.3 (HDF5) measured-data files: synth.measured.hdf5mat through the readers.

The files are written here in MATLAB's v7.3 layout (its 512-byte text header before the HDF5
data; one dataset per variable with a ``MATLAB_class`` attribute; arrays column-major, i.e.
the dataset holds the transpose of the MATLAB array; complex as a ``real``/``imag``
compound): what ``save(file, 'f', 'txy', '-v7.3')`` writes after ``[txy, f] =
tfestimate(...)``.  The same arrays written as a v5 file by scipy.io.savemat must give the
same measurement, bit for bit.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import io as sio

from synth.errors import ProblemError
from synth.measured import read_frd
from synth.measured.hdf5mat import is_mat73
from synth.problem.reader import Reader
from synth.problem.sections import parse_plant

h5py = pytest.importorskip("h5py")

ROOT = Path(__file__).resolve().parents[1]
FS = 50e3
_COMPLEX = np.dtype([("real", "<f8"), ("imag", "<f8")])


def write_mat73(path: Path, variables: dict) -> None:
    """``variables`` (name -> array in MATLAB's shape) in MATLAB's v7.3 layout."""
    with h5py.File(path, "w", userblock_size=512) as f:
        for name, value in variables.items():
            if isinstance(value, str):   # a char array: uint16 codes, class 'char'
                codes = np.array([[ord(c) for c in value]], dtype=np.uint16).T
                f.create_dataset(name, data=codes).attrs["MATLAB_class"] = b"char"
                continue
            arr = np.asarray(value)
            arr = arr.reshape(-1, 1) if arr.ndim == 1 else arr   # MATLAB has no 1-D arrays
            if np.iscomplexobj(arr):
                data = np.empty(arr.shape, _COMPLEX)
                data["real"], data["imag"] = arr.real, arr.imag
            else:
                data = arr.astype(float)
            f.create_dataset(name, data=data.T).attrs["MATLAB_class"] = b"double"
        f.create_group("#refs#")
    head = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Wed Dec 16 20:00:00 2026 " \
           b"HDF5 schema 1.00 ."
    with open(path, "r+b") as fh:
        fh.write(head.ljust(116) + bytes(8) + b"\x00\x02IM")


def _parse(table, base_dir=None):
    return parse_plant(Reader(table, "p.toml", "plant", base_dir=base_dir))


def _tfestimate_like():
    m = read_frd(ROOT / "problems" / "data" / "seed000_measured.csv", fs_hz=FS)
    k = slice(1, None, 40)   # 50 points, a column each, as tfestimate returns them
    return m.frequency_hz[k], m.H[k], m.radius[k]


def test_tfestimate_file_reads_as_its_v7_twin(tmp_path):
    f, txy, _ = _tfestimate_like()
    write_mat73(tmp_path / "h5.mat", {"f": f, "txy": txy, "note": "stage x, 20 averages"})
    sio.savemat(tmp_path / "v7.mat", {"f": f.reshape(-1, 1), "txy": txy.reshape(-1, 1)})
    assert is_mat73((tmp_path / "h5.mat").read_bytes())
    assert not is_mat73((tmp_path / "v7.mat").read_bytes())
    a = _parse({"kind": "frd", "file": str(tmp_path / "h5.mat"), "fs_hz": FS})
    b = _parse({"kind": "frd", "file": str(tmp_path / "v7.mat"), "fs_hz": FS})
    assert np.array_equal(a.frequency_hz, f) and np.array_equal(a.H, txy)
    assert np.array_equal(a.frequency_hz, b.frequency_hz) and np.array_equal(a.H, b.H)


def test_mimo_response_with_std_reads_as_the_npz(tmp_path):
    # H is n x out x in in MATLAB: stored as an (in, out, n) dataset
    f, h, r = _tfestimate_like()
    H = np.stack([np.stack([h, 0.1 * h], axis=-1), np.stack([0.2j * h, h], axis=-1)], axis=1)
    assert H.shape == (f.size, 2, 2)
    write_mat73(tmp_path / "m.mat", {"f_hz": f, "H": H, "std": r})
    np.savez(tmp_path / "m.npz", f_hz=f, H=H, std=r)
    a = _parse({"kind": "frd", "file": str(tmp_path / "m.mat"), "fs_hz": FS})
    b = _parse({"kind": "frd", "file": str(tmp_path / "m.npz"), "fs_hz": FS})
    assert a.shape == (2, 2) and np.array_equal(a.H, H) and np.array_equal(a.H, b.H)
    assert np.array_equal(a.radius, b.radius)


def test_without_h5py_the_message_names_the_extra(tmp_path, monkeypatch):
    f, txy, _ = _tfestimate_like()
    write_mat73(tmp_path / "h5.mat", {"f": f, "txy": txy})
    monkeypatch.setitem(sys.modules, "h5py", None)   # import h5py: ImportError
    with pytest.raises(ProblemError, match=r"plant\.file: .*h5\.mat: MATLAB v7\.3 \(HDF5\) "
                                           r"files need .*pip install 'synth\[hdf5\]'.*-v7"):
        _parse({"kind": "frd", "file": str(tmp_path / "h5.mat"), "fs_hz": FS})


def test_not_hdf5_behind_the_header(tmp_path):
    bad = tmp_path / "h5.mat"
    bad.write_bytes(b"MATLAB 7.3 MAT-file, Platform: GLNXA64" + b" " * 600)
    with pytest.raises(ProblemError, match=r"h5\.mat: expected a MATLAB v7\.3 \(HDF5\) "
                                           r"\.mat file"):
        _parse({"kind": "frd", "file": str(bad), "fs_hz": FS})


def test_only_numeric_variables_are_read(tmp_path):
    # a char variable (the note) and a group (a struct) are left out; a file without the
    # needed arrays gets the readers' missing-array error
    write_mat73(tmp_path / "n.mat", {"f": np.array([1.0, 2.0]), "note": "no response"})
    with h5py.File(tmp_path / "n.mat", "a") as fh:
        fh.create_group("meta").attrs["MATLAB_class"] = b"struct"
    with pytest.raises(ProblemError, match=r"missing array 'H' \(or tfestimate's f, txy\)"):
        _parse({"kind": "frd", "file": str(tmp_path / "n.mat"), "fs_hz": FS})
