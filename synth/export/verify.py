"""Reference vectors beside an exported loop, and the check of the loop against them.

``synth export --format c-loop --verify`` writes ``<prefix>_vectors.csv``: the harness's
measured error ``e``, plant input ``u_t`` and expected correction ``u_rc`` over the first
:data:`VECTOR_PERIODS` periods of the evaluation's scan, with a header of ``# key = value``
lines (the prefix, the numeric format, fixed point's fraction bits, and the tolerance of the
export's check, absolute) -- what an on-target unit test needs.  :func:`check_dir` compiles
the exported files found in a directory on the host with a driver, runs them on the vectors
and compares (``synth verify DIR`` runs it on its own).
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .host import compile_and_run

__all__ = ["VECTOR_PERIODS", "vectors_csv", "read_vectors", "check_dir", "VerifyResult"]

#: Periods of the evaluation's scan written as reference vectors.
VECTOR_PERIODS = 4


def vectors_csv(export, scan_samples: float) -> str:
    """The text of ``<prefix>_vectors.csv`` of a :class:`~synth.export.firmware.LoopExport`.

    Parameters
    ----------
    export : synth.export.firmware.LoopExport
    scan_samples : float
        Samples per period of the scan.
    """
    f = export.fidelity
    run = export.run
    n = min(run["e"].size, int(np.ceil(VECTOR_PERIODS * scan_samples)))
    u_t = run["u_t"] if run["u_t"] is not None else np.zeros(run["e"].size)
    head = {"synth reference vectors": "", "prefix": export.prefix, "scheme": export.scheme,
            "numeric": f.fmt, "frac_bits": getattr(f.target, "frac", 0),
            "tolerance_abs": repr(float(f.tolerance_abs)),
            "tolerance_rel": repr(float(f.tolerance_rel)),
            "samples": n}
    out = io.StringIO()
    for k, v in head.items():
        out.write(f"# {k}\n" if v == "" else f"# {k} = {v}\n")
    out.write("k,e,u_t,u_rc\n")
    for k in range(n):
        out.write(f"{k},{float(run['e'][k])!r},{float(u_t[k])!r},{float(run['u_rc'][k])!r}\n")
    return out.getvalue()


def read_vectors(path: Path) -> tuple[dict, np.ndarray]:
    """``(header, data)`` of a vectors file (``data`` columns ``k, e, u_t, u_rc``).

    Parameters
    ----------
    path : Path

    Raises
    ------
    ValueError
        Not a synth vectors file, or a header key missing (the message names it).
    """
    lines = Path(path).read_text().splitlines()
    head = {}
    n_head = 0
    for line in lines:
        if not line.startswith("#"):
            break
        n_head += 1
        key, _, val = line[1:].partition("=")
        head[key.strip()] = val.strip()
    if "synth reference vectors" not in head:
        raise ValueError(f"{path}: not a synth reference-vectors file (no '# synth reference "
                         "vectors' line)")
    for key in ("prefix", "numeric", "frac_bits", "tolerance_abs"):
        if key not in head:
            raise ValueError(f"{path}: header key {key!r} missing")
    data = np.loadtxt(path, delimiter=",", skiprows=n_head + 1, ndmin=2)
    return head, data


@dataclass
class VerifyResult:
    """One vectors file checked: the worst deviation against its tolerance."""

    path: Path
    prefix: str
    numeric: str
    deviation_abs: float
    tolerance_abs: float

    @property
    def passed(self) -> bool:
        return bool(self.deviation_abs <= self.tolerance_abs)


def check_dir(directory, *, prefix: str | None = None,
              cc: str | None = None) -> list[VerifyResult]:
    """Compile each exported loop of ``directory`` and check it against its vectors.

    Parameters
    ----------
    directory : path
        Holds ``<prefix>.h``, ``<prefix>.c``, the engine and ``<prefix>_vectors.csv``.
    prefix : str, optional
        Check this export only (default: every ``*_vectors.csv``).
    cc : str, optional
        The compiler (default the system's).

    Raises
    ------
    ValueError
        No vectors file, or a file the vectors name is missing.
    RuntimeError
        No compiler, or the code does not compile (the compiler's message).
    """
    directory = Path(directory)
    found = sorted(directory.glob("*_vectors.csv" if prefix is None else
                                  f"{prefix}_vectors.csv"))
    if not found:
        raise ValueError(f"{directory}: no *_vectors.csv (export with --verify first)")
    results = []
    for path in found:
        head, data = read_vectors(path)
        prefix, numeric = head["prefix"], head["numeric"]
        suffix = {"float64": "f64", "float32": "f32", "q31": "q31", "q15": "q15"}[numeric]
        names = [f"{prefix}.h", f"{prefix}.c", f"synth_rc_{suffix}.h", f"synth_rc_{suffix}.c"]
        missing = [n for n in names if not (directory / n).is_file()]
        if missing:
            raise ValueError(f"{path}: the exported files {', '.join(missing)} are missing "
                             f"from {directory}")
        files = {n: (directory / n).read_text() for n in names}
        e, u_t, u_rc = data[:, 1], data[:, 2], data[:, 3]
        if numeric.startswith("q"):
            frac = int(head["frac_bits"])
            lo, hi = {"q31": (-2 ** 31, 2 ** 31 - 1), "q15": (-2 ** 15, 2 ** 15 - 1)}[numeric]
            words = [np.clip(np.round(x * 2.0 ** frac), lo, hi) for x in (e, u_t)]
            out = compile_and_run(files, prefix, numeric, *words, cc=cc) * 2.0 ** -frac
        else:
            out = compile_and_run(files, prefix, numeric, e, u_t, cc=cc)
        dev = float(np.max(np.abs(out - u_rc))) if u_rc.size else 0.0
        results.append(VerifyResult(path, prefix, numeric, dev, float(head["tolerance_abs"])))
    return results
