"""The exported C compiled and run on the host: the engine of :mod:`synth.export.loop` fed
the harness's own error (and plant input), sample by sample, through a small driver.

Compiled with the system compiler (``cc`` or ``gcc``) under ``-std=c99 -Wall -Wextra
-pedantic -Werror -O2``; ISO C forbids contracting ``a*b + c`` into a fused multiply-add,
so the float builds perform the operations of :mod:`synth.export.emulate` one by one.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from .c_engine import SUFFIX

__all__ = ["compiler", "STRICT", "compile_and_run", "driver_source"]

STRICT = ["-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror"]


def compiler() -> str | None:
    """The system C compiler (``cc``, else ``gcc``), or None."""
    return shutil.which("cc") or shutil.which("gcc")


def driver_source(prefix: str, numeric: str) -> str:
    """A C driver: ``synth_verify_run(e, u_t, out, n)`` steps the loop over ``n`` samples.

    Parameters
    ----------
    prefix : str
        The design's C prefix.
    numeric : str
        Its format: inputs and outputs are doubles (floating point) or 64-bit words.
    """
    s = SUFFIX[numeric]
    io = "long long" if numeric.startswith("q") else "double"
    return (f'#include "{prefix}.h"\n\n'
            f"long synth_verify_run(const {io} *e, const {io} *u, {io} *out, long n);\n"
            f"long synth_verify_run(const {io} *e, const {io} *u, {io} *out, long n)\n{{\n"
            f"    static {prefix}_state s;\n    long k;\n    {prefix}_init(&s);\n"
            f"    for (k = 0; k < n; ++k) {{\n"
            f"        out[k] = ({io}){prefix}_step(&s, (synth_{s}_word)e[k]);\n"
            f"        {prefix}_plant_input(&s, (synth_{s}_word)u[k]);\n    }}\n"
            f"    return n;\n}}\n")


def compile_and_run(files: dict, prefix: str, numeric: str, e, u_t, *, cc: str | None = None,
                    where: Path | None = None) -> np.ndarray:
    """Compile ``files`` with the driver and run them on ``e``, ``u_t``.

    Parameters
    ----------
    files : dict of str to str
        The exported files (:func:`synth.export.loop.render_loop`).
    prefix, numeric : str
    e, u_t : array_like
        Doubles (floating point) or words (fixed point).
    cc : str, optional
        The compiler (default :func:`compiler`).
    where : Path, optional
        Build there (default a temporary directory, removed).

    Raises
    ------
    RuntimeError
        No compiler, or the compiler's message when the code does not compile.
    """
    cc = cc or compiler()
    if cc is None:
        raise RuntimeError("no C compiler (cc or gcc) on PATH")
    fixed = numeric.startswith("q")
    io = np.int64 if fixed else np.float64
    ct = ctypes.c_longlong if fixed else ctypes.c_double
    e = np.ascontiguousarray(e, io)
    u = np.zeros_like(e) if u_t is None else np.ascontiguousarray(u_t, io)
    tmp = None
    if where is None:
        tmp = tempfile.TemporaryDirectory(prefix="synth-host-")
        where = Path(tmp.name)
    try:
        where.mkdir(parents=True, exist_ok=True)
        for name, text in files.items():
            (where / name).write_text(text)
        (where / "synth_verify_driver.c").write_text(driver_source(prefix, numeric))
        so = where / "synth_verify.so"
        sources = [where / f"synth_rc_{SUFFIX[numeric]}.c", where / f"{prefix}.c",
                   where / "synth_verify_driver.c"]
        r = subprocess.run([cc, *STRICT, "-O2", "-shared", "-fPIC", "-o", str(so),
                            *map(str, sources)], capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"the exported C does not compile with {cc}: {r.stderr.strip()}")
        lib = ctypes.CDLL(str(so))
        p = ctypes.POINTER(ct)
        lib.synth_verify_run.restype = ctypes.c_long
        lib.synth_verify_run.argtypes = [p, p, p, ctypes.c_long]
        out = np.zeros_like(e)
        lib.synth_verify_run(e.ctypes.data_as(p), u.ctypes.data_as(p), out.ctypes.data_as(p),
                             e.size)
        return out
    finally:
        if tmp is not None:
            tmp.cleanup()
