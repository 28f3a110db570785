"""Speed of the exported C loop (``synth export --format c-loop``) in each numeric format.

For each seed design (seed 001's MRC, seed 000's FDFRC, seed 003's RC; ``--quick``: seed
001's alone) the case designs the shipped problem file once (``synthesize(evaluate=False)``,
its result through JSON as ``synth batch`` stores it), then for each of ``float64``,
``float32``, ``q31`` and ``q15``:

* ``export_s`` -- the wall time of :func:`synth.export.firmware.export_loop` (the harness's
  run, realisation, rounding, both checks and the compiled check where a compiler is
  present), the best of :data:`EXPORT_REPEATS` calls (the first of a process includes
  numba's cache load); ``force=True``, so a refused export still gives its files, and
  ``refused`` records the refusal;
* ``c`` -- the exported engine compiled with a timing driver (the strict flags of
  :mod:`synth.export.host`, ``-O2``, as a shared library called through ctypes) and stepped
  over :data:`STEPS` samples of the harness's own error ``e`` (and plant input ``u_t``),
  the evaluation's run repeated, in the engine's own word type; ``ns_per_step`` is the
  minimum of :data:`REPEATS` runs, each from a fresh ``<prefix>_init`` (untimed);
  ``equals_emulation`` says whether its output equals the emulation's bit for bit;
* ``emulation`` -- the same steps through :mod:`synth.export.emulate` (numba), after a
  warm-up call.

The ratios (``ratio_to_float64``: ns per step of each format over float64's, compiled,
emulated, and compiled from process CPU time, which waiting for a core does not inflate;
and ``emulation_over_c``) are of numbers measured in the same process, back to back.  Without a
C compiler the case says so and measures the emulation only.
"""

from __future__ import annotations

import ctypes
import json
import tempfile
from pathlib import Path

import numpy as np

from .timing import best_of

__all__ = ["DESIGNS", "NUMERICS", "bench_driver", "export_formats"]

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"

#: (label, task, problem file, scheme); ``--quick`` runs the first only.
DESIGNS = (("seed001 MRC", "mrc_lowpass", "mrc_lowpass.toml", "MRC"),
           ("seed000 FDFRC", "vfd", "fractional_rc.toml", "FDFRC"),
           ("seed003 RC", "continuous_rc", "continuous_rc.toml", "RC"))
NUMERICS = ("float64", "float32", "q31", "q15")
#: Samples stepped per timing run (full, quick).
STEPS = (200_000, 5_000)
#: Timing runs of the engine and of the emulation (the minimum is reported).
REPEATS = 3
#: Timed ``export_loop`` calls per format (full, quick).
EXPORT_REPEATS = (2, 1)
#: The engine's word (``synth_<s>_word`` of :mod:`synth.export.c_engine`) as a numpy dtype.
WORD = {"float64": np.float64, "float32": np.float32, "q31": np.int32, "q15": np.int16}


def bench_driver(prefix: str, numeric: str) -> str:
    """The timing driver: ``synth_bench_init()`` resets the loop's state,
    ``synth_bench_run(e, u, out, n)`` steps it over ``n`` samples of the engine's words.

    Parameters
    ----------
    prefix : str
        The design's C prefix (``LoopExport.prefix``).
    numeric : {"float64", "float32", "q31", "q15"}

    Examples
    --------
    >>> src = bench_driver("x_axis", "q15")
    >>> "synth_q15_word *out" in src and "x_axis_plant_input(&s, u[k]);" in src
    True
    """
    from synth.export.c_engine import SUFFIX

    if numeric not in SUFFIX:
        raise ValueError(f"numeric: expected one of {', '.join(SUFFIX)}, got {numeric!r}")
    w = f"synth_{SUFFIX[numeric]}_word"
    run = f"long synth_bench_run(const {w} *e, const {w} *u, {w} *out, long n)"
    return (f'#include "{prefix}.h"\n\n'
            f"void synth_bench_init(void);\n{run};\n\n"
            f"static {prefix}_state s;\n\n"
            f"void synth_bench_init(void)\n{{\n    {prefix}_init(&s);\n}}\n\n"
            f"{run}\n{{\n    long k;\n"
            f"    for (k = 0; k < n; ++k) {{\n"
            f"        out[k] = {prefix}_step(&s, e[k]);\n"
            f"        {prefix}_plant_input(&s, u[k]);\n    }}\n"
            f"    return n;\n}}\n")


def _compile(files: dict, prefix: str, numeric: str, cc: str, where: Path):
    """The exported files and the timing driver as a shared library (``-O2``)."""
    import subprocess
    import time

    from synth.export.c_engine import SUFFIX
    from synth.export.host import STRICT

    for name, text in files.items():
        (where / name).write_text(text)
    (where / "synth_bench_driver.c").write_text(bench_driver(prefix, numeric))
    so = where / f"synth_bench_{SUFFIX[numeric]}.so"
    sources = [where / f"synth_rc_{SUFFIX[numeric]}.c", where / f"{prefix}.c",
               where / "synth_bench_driver.c"]
    t0 = time.perf_counter()
    r = subprocess.run([cc, *STRICT, "-O2", "-shared", "-fPIC", "-o", str(so),
                        *map(str, sources)], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"the exported C ({numeric}) does not compile with {cc}: "
                           f"{r.stderr.strip()}")
    lib = ctypes.CDLL(str(so))
    lib.synth_bench_init.restype = None
    lib.synth_bench_init.argtypes = []
    lib.synth_bench_run.restype = ctypes.c_long
    lib.synth_bench_run.argtypes = [ctypes.c_void_p] * 3 + [ctypes.c_long]
    return lib, time.perf_counter() - t0


def _inputs(x, steps: int) -> dict:
    """The harness's ``e`` and ``u_t`` repeated to ``steps`` samples: as doubles, and as the
    engine's words (integers of the format's ``2^F`` scale in fixed point)."""
    tgt = x.fidelity.target
    e = np.resize(np.asarray(x.run["e"], float), steps)
    u = (np.zeros(steps) if x.run["u_t"] is None
         else np.resize(np.asarray(x.run["u_t"], float), steps))
    if tgt.fmt.kind == "fixed":
        e64, u64 = tgt.to_words(e), tgt.to_words(u)
    else:
        e64, u64 = e, u
    dt = WORD[tgt.fmt.name]
    return {"e": e, "u": u, "e64": e64, "u64": u64,
            "e_word": np.ascontiguousarray(e64, dt), "u_word": np.ascontiguousarray(u64, dt)}


def _emulation(x, io: dict, repeats: int):
    """``(timing, output words)`` of the emulation (after an untimed warm-up call)."""
    from synth.export.emulate import run_fixed, run_float

    prog, tgt = x.fidelity.program, x.fidelity.target
    if tgt.fmt.kind == "fixed":
        def fn():
            return run_fixed(prog, tgt, io["e64"], io["u64"])[0]
    else:
        def fn():
            return run_float(prog, io["e_word"], io["u_word"], dtype=tgt.fmt.dtype,
                             tables=tgt.tables)
    fn()
    t = best_of(fn, repeats)
    return t, t.value


def _c_engine(x, numeric: str, io: dict, cc: str, repeats: int):
    """``(result dict, output words)`` of the compiled engine."""
    with tempfile.TemporaryDirectory(prefix="synth-bench-") as tmp:
        lib, compile_s = _compile(x.files, x.prefix, numeric, cc, Path(tmp))
        e, u = io["e_word"], io["u_word"]
        out = np.zeros_like(e)

        def run():
            return lib.synth_bench_run(e.ctypes.data, u.ctypes.data, out.ctypes.data, e.size)

        t = best_of(run, repeats, setup=lib.synth_bench_init)
    res = {"compile_s": compile_s, "timing": dict(t),
           "ns_per_step": t["min_s"] / e.size * 1e9,
           "ns_per_step_cpu": t["min_cpu_s"] / e.size * 1e9}
    return res, out


def _one_format(task, d: dict, scheme: str, numeric: str, cc, *, steps: int,
                export_repeats: int) -> dict:
    """One design in one format: the export's wall time and check, then the engine's and
    the emulation's ns per step."""
    from synth.export.firmware import export_loop

    t = best_of(lambda: export_loop(task, d, scheme=scheme, numeric=numeric, force=True,
                                    use_compiler=cc is not None), export_repeats)
    x = t.value
    f = x.fidelity
    out = {"export_s": t["min_s"], "export_timing": dict(t), "engine": f.engine,
           "refused": x.refused, "deviation_rel": f.deviation_rel,
           "tolerance_rel": f.tolerance_rel, "certificate_passed": f.certificate["passed"],
           "steps": steps, "run_samples": int(np.asarray(x.run["e"]).size)}
    io = _inputs(x, steps)
    emu_t, emu_out = _emulation(x, io, REPEATS)
    out["emulation"] = {"timing": dict(emu_t), "ns_per_step": emu_t["min_s"] / steps * 1e9,
                        "ns_per_step_cpu": emu_t["min_cpu_s"] / steps * 1e9}
    words = np.asarray(emu_out)
    if f.target.fmt.kind == "float":
        out["finite_output"] = bool(np.all(np.isfinite(words)))
    if cc is not None:
        c, c_out = _c_engine(x, numeric, io, cc, REPEATS)
        c["equals_emulation"] = bool(np.array_equal(c_out, words.astype(c_out.dtype)))
        out["c"] = c
        out["emulation_over_c"] = out["emulation"]["ns_per_step"] / c["ns_per_step"]
    return out


def design_dict(problem_file: str) -> dict:
    """The shipped problem's design (``synthesize(evaluate=False)``), through JSON as
    ``synth batch`` stores it.

    Parameters
    ----------
    problem_file : str
        A file of ``problems/``.
    """
    from synth import synthesize

    return json.loads(json.dumps(synthesize(PROBLEMS / problem_file, evaluate=False).to_dict()))


def _ratios(formats: dict, key: str, of: str = "ns_per_step") -> dict:
    """``of`` (wall or CPU ns per step) of each format over float64's, for ``key`` ``"c"``
    or ``"emulation"``."""
    base = formats.get("float64", {}).get(key, {}).get(of)
    if not base:
        return {}
    return {n: r[key][of] / base for n, r in formats.items() if n != "float64" and key in r}


def export_formats(quick: bool = False, designs=DESIGNS) -> dict:
    """The case: every design of ``designs`` (the first alone when ``quick``) in every
    format of :data:`NUMERICS` (see the module docstring).

    Parameters
    ----------
    quick : bool
        :data:`STEPS` ``[1]`` samples, one export per format, the first design only.
    designs : sequence of (label, task, problem file, scheme)
    """
    import time

    from synth.export.host import compiler
    from synth.tasks import available_tasks, get_task

    cc = compiler()
    steps = STEPS[1] if quick else STEPS[0]
    reps = EXPORT_REPEATS[1] if quick else EXPORT_REPEATS[0]
    todo = [dz for dz in (designs[:1] if quick else designs) if dz[1] in available_tasks()]
    out = {"kind": "export", "compiler": cc, "steps": steps, "repeats": REPEATS,
           "export_repeats": reps, "designs": {}}
    if cc is None:
        out["note"] = "no C compiler (cc or gcc) on PATH: the emulation only"
    for label, task_name, file, scheme in todo:
        t0 = time.perf_counter()
        d = design_dict(file)
        row = {"problem": file, "scheme": scheme, "design_s": time.perf_counter() - t0,
               "formats": {}}
        task = get_task(task_name)
        for numeric in NUMERICS:
            row["formats"][numeric] = _one_format(task, d, scheme, numeric, cc, steps=steps,
                                                  export_repeats=reps)
        row["ratio_to_float64"] = {"c": _ratios(row["formats"], "c"),
                                   "emulation": _ratios(row["formats"], "emulation"),
                                   "c_cpu": _ratios(row["formats"], "c", "ns_per_step_cpu")}
        out["designs"][label] = row
    return out
