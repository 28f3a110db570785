"""Reproducibility check: the same certified answer under every numerical environment.

A certificate is only worth what another machine makes of it.  This module redesigns problem
files (``synth batch DIR --out OUT --force``, in a subprocess per environment) under the
numerical environments one machine offers -- OpenBLAS's kernels (``OPENBLAS_CORETYPE``), one
and two BLAS threads, numpy's SIMD paths disabled (``NPY_DISABLE_CPU_FEATURES``) -- and
compares, across the environments and against the published record (the README's generated
tables):

* each problem's ``status`` and whether its certificate passed (exactly);
* its ``objective`` and every certificate check's ``value`` and ``margin`` (and ``passed``),
  to a relative tolerance (:data:`RTOL`; :data:`WIDER` lists the numbers allowed more, each
  with its reason);
* every number the README's generated tables print (:func:`synth.report.render_table`,
  :func:`synth.report.render_certificates`), each to its printed digits
  (:func:`printed_agree`).

It prints a table of the disagreements and exits 1 on any.  For information it also reports,
per problem, the largest relative deviation anywhere in its JSON (clocks ignored), to find
the step that amplifies rounding.  Run by hand (``make repro``, ~20-40 min)::

    python -m synth.repro                       # every environment, every shipped problem
    python -m synth.repro --only fractional_rc mrc_lowpass --envs default threads-2 \\
        --no-evaluate                           # a quick form
    python -m synth.repro --list-envs

It lives in the package, not in a script beside it, because a design's certificate claims
what any machine will compute: an engineer with their own problem files (``--problems``)
can check that claim on their own machine, and the test suite's short form
(tests/test_repro.py) imports it.  The ``default`` environment is the one inherited:
variables such as ``OPENBLAS_CORETYPE`` or ``OPENBLAS_L2_SIZE`` that a machine sets for a
reason are kept, never unset; only the ``openblas-*`` environments set ``OPENBLAS_CORETYPE``.
"""

from __future__ import annotations

import argparse
import fnmatch
import functools
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable, Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["RTOL", "WIDER", "Env", "Disagreement", "Report", "environments", "run_env",
           "compare_designs", "printed_numbers", "record_numbers", "compare_printed",
           "printed_agree", "largest_deviation", "check", "format_report", "main"]

#: Default relative tolerance of objectives and certificate values and margins.
RTOL = 1e-6
#: ``"problem:quantity"`` patterns (:func:`fnmatch.fnmatch`) allowed a wider relative
#: tolerance than ``--rtol``: ``{pattern: (rtol, why)}``.  Empty: no number needs one yet.
WIDER: dict[str, tuple[float, str]] = {}
#: JSON keys that are clocks, not results: ignored by :func:`largest_deviation`.
CLOCKS = frozenset({"solve_seconds", "solver_seconds", "seconds"})
#: The thread-count variables the BLAS / OpenMP runtimes read (:data:`synth.batch.BLAS_VARS`).
BLAS_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
             "BLIS_NUM_THREADS", "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")
#: OpenBLAS kernels and the /proc/cpuinfo flags each needs (SSE3 is ``pni`` there).
CORETYPES = {"Prescott": {"pni"}, "Sandybridge": {"avx"}, "Haswell": {"avx2", "fma"},
             "Zen": {"avx2", "fma"}, "SkylakeX": {"avx512f"}}
#: The environments of the test suite's short form: none sets ``OPENBLAS_CORETYPE``.
SHORT_ENVS = ("default", "threads-2", "numpy-baseline")
ROOT = Path(__file__).resolve().parents[1]
EXIT_OK, EXIT_DISAGREE, EXIT_BAD_INPUT = 0, 1, 2


@dataclass(frozen=True)
class Env:
    """One numerical environment: variables set in the child process, and its BLAS threads.

    Examples
    --------
    >>> env = Env("numpy-baseline", {"NPY_DISABLE_CPU_FEATURES": "X86_V3"})
    >>> child = env.child_environment({"PATH": "/bin", "OPENBLAS_CORETYPE": "Haswell"})
    >>> child["NPY_DISABLE_CPU_FEATURES"], child["OPENBLAS_NUM_THREADS"]
    ('X86_V3', '1')
    >>> child["OPENBLAS_CORETYPE"]        # what the machine set is kept
    'Haswell'
    """

    name: str
    variables: Mapping[str, str] = field(default_factory=dict)
    threads: int = 1

    def child_environment(self, base: Mapping[str, str] | None = None) -> dict[str, str]:
        """``base`` (default ``os.environ``) with :attr:`variables` and the thread counts set."""
        env = dict(os.environ if base is None else base)
        env.update({v: str(self.threads) for v in BLAS_VARS})
        env.update(self.variables)
        return env

    def describe(self) -> str:
        """The variables it sets beyond the inherited environment."""
        own = dict(self.variables)
        return " ".join(f"{k}={v}" for k, v in own.items()) or "(inherited)"


@dataclass(frozen=True)
class Disagreement:
    """One quantity on which two sources differ beyond its tolerance."""

    problem: str
    quantity: str
    env_a: str
    a: object
    env_b: str
    b: object
    rel: float | None = None


@dataclass
class Report:
    """What :func:`check` found."""

    envs: list[Env]
    results: dict[str, dict[str, dict]]
    disagreements: list[Disagreement]
    deviations: dict[str, dict[str, tuple[float, str, str]]]
    probes: dict[str, dict]
    seconds: dict[str, float]
    rtol: float
    evaluate: bool


# -- environments -------------------------------------------------------------------------------

def cpu_flags(cpuinfo: Path = Path("/proc/cpuinfo")) -> set[str]:
    """The CPU's feature flags (empty when ``cpuinfo`` cannot be read)."""
    try:
        text = cpuinfo.read_text()
    except OSError:
        return set()
    m = re.search(r"^flags\s*:(.*)$", text, re.M)
    return set(m.group(1).split()) if m else set()


def numpy_dispatched() -> list[str]:
    """numpy's dispatched (non-baseline) SIMD features this CPU has: what
    ``NPY_DISABLE_CPU_FEATURES`` can disable (numpy 2.4: ``X86_V3``; numpy 1.26: ``AVX2``,
    ``FMA3``, ...).  numpy refuses to disable a baseline feature."""
    try:
        from numpy._core import _multiarray_umath as mu
    except ImportError:  # numpy < 2
        from numpy.core import _multiarray_umath as mu
    return [f for f in mu.__cpu_dispatch__ if mu.__cpu_features__.get(f)]


def environments(flags: set[str] | None = None, simd: list[str] | None = None) -> list[Env]:
    """The environments this machine offers: ``default`` (1 BLAS thread, as inherited),
    ``threads-2``, ``openblas-<kernel>`` for each kernel of :data:`CORETYPES` the CPU
    supports, ``numpy-baseline`` (numpy's dispatched SIMD features disabled).

    Examples
    --------
    >>> [e.name for e in environments({"pni", "avx", "avx2", "fma"}, ["X86_V3"])]
    ['default', 'threads-2', 'openblas-Prescott', 'openblas-Sandybridge', 'openblas-Haswell', \
'openblas-Zen', 'numpy-baseline']
    """
    flags = cpu_flags() if flags is None else flags
    simd = numpy_dispatched() if simd is None else simd
    out = [Env("default"), Env("threads-2", threads=2)]
    out += [Env(f"openblas-{k}", {"OPENBLAS_CORETYPE": k}) for k, need in CORETYPES.items()
            if need <= flags]
    if simd:
        out.append(Env("numpy-baseline", {"NPY_DISABLE_CPU_FEATURES": ",".join(simd)}))
    return out


_PROBE = """
import json, numpy
try:
    from numpy._core import _multiarray_umath as mu
except ImportError:
    from numpy.core import _multiarray_umath as mu
out = {"simd": [f for f in mu.__cpu_dispatch__ if mu.__cpu_features__.get(f)]}
try:
    import scipy.linalg  # noqa: F401 -- its own OpenBLAS
    from threadpoolctl import threadpool_info
    out["blas"] = sorted({(i.get("architecture") or "?", i["num_threads"])
                          for i in threadpool_info() if i["user_api"] == "blas"})
except ImportError:
    out["blas"] = []
print(json.dumps(out))
"""


def probe(env: Env) -> dict:
    """What ``env`` runs: the BLAS kernels and threads (threadpoolctl), numpy's SIMD paths.

    Raises
    ------
    RuntimeError
        The environment does not start Python (numpy refuses a value of
        ``NPY_DISABLE_CPU_FEATURES``: an ``ImportWarning`` made an error here).
    """
    r = subprocess.run([sys.executable, "-W", "error::ImportWarning", "-c", _PROBE],
                       env=env.child_environment(), capture_output=True, text=True, timeout=120)
    if r.returncode != 0:
        raise RuntimeError(f"environment {env.name} ({env.describe()}) does not start: "
                           f"{r.stderr.strip().splitlines()[-1] if r.stderr.strip() else r}")
    return json.loads(r.stdout)


# -- running ------------------------------------------------------------------------------------

_ERROR = re.compile(r"^error: ([^:\s]+): (.*)$", re.M)


def run_env(env: Env, problems: list[Path], out: Path, *, evaluate: bool = True,
            workers: int | None = None, timeout: float = 7200.0) -> dict[str, dict]:
    """Redesign ``problems`` with ``synth batch --force`` under ``env``: ``{stem: design}``.

    A problem the batch could not design (a solver error: no JSON) is
    ``{"status": "solver_error", "message": ...}``; one it did not report, ``"missing"``.

    Raises
    ------
    RuntimeError
        The batch exits neither 0 nor 1 (bad input, a crash).
    """
    if out.exists():
        shutil.rmtree(out)
    workers = workers or max(1, min(len(problems), (os.cpu_count() or 1) // env.threads))
    cmd = [sys.executable, "-m", "synth.cli", "batch", *map(str, problems), "--out", str(out),
           "--force", "--quiet", "--workers", str(workers), "--blas-threads", str(env.threads)]
    if not evaluate:
        cmd.append("--no-evaluate")
    r = subprocess.run(cmd, env=env.child_environment(), capture_output=True, text=True,
                       timeout=timeout)
    if r.returncode not in (0, 1):
        raise RuntimeError(f"synth batch under {env.name} exited {r.returncode}:\n"
                           f"{r.stderr.strip()}")
    errors = dict(_ERROR.findall(r.stderr))
    found = {}
    for p in problems:
        f = out / f"{p.stem}.json"
        if f.exists():
            found[p.stem] = json.loads(f.read_text())
        elif p.stem in errors:
            found[p.stem] = {"status": "solver_error", "message": errors[p.stem]}
        else:
            found[p.stem] = {"status": "missing", "message": r.stderr.strip()[-500:]}
    return found


# -- comparing designs --------------------------------------------------------------------------

def _rel(a: float, b: float) -> float:
    if a == b or (math.isnan(a) and math.isnan(b)):
        return 0.0
    scale = max(abs(a), abs(b))
    return math.inf if not math.isfinite(scale) else abs(a - b) / scale


def _tolerance(problem: str, quantity: str, rtol: float) -> float:
    for pattern, (wider, _why) in WIDER.items():
        if fnmatch.fnmatch(f"{problem}:{quantity}", pattern):
            return max(rtol, wider)
    return rtol


def _designed(design: dict | None) -> bool:
    """A design with a certificate (not a solver error, not absent)."""
    return bool(design) and "certificate" in design


def quantities(design: dict) -> dict[str, object]:
    """The compared quantities of one design: status, certified, objective, each check's
    value, margin and passed.

    Examples
    --------
    >>> d = {"status": "optimal", "objective": 2.0, "certificate": {"passed": True,
    ...      "checks": [{"name": "g", "value": 0.5, "margin": 0.5, "passed": True}]}}
    >>> quantities(d)["check g: margin"]
    0.5
    """
    cert = design.get("certificate") or {}
    out: dict[str, object] = {"status": design.get("status"),
                              "certified": bool(cert.get("passed")) if cert else None}
    if "objective" in design:
        out["objective"] = design["objective"]
    for c in cert.get("checks", []):
        for key in ("value", "margin", "passed"):
            out[f"check {c['name']}: {key}"] = c.get(key)
    return out


def _margin_scale(quantity: str, qa: dict, qb: dict) -> float:
    """The scale a check's margin is compared on: its value's (0 for other quantities).

    A margin is ``bound - value``: it carries the value's absolute rounding, so it is compared
    relative to the value.  An active constraint's margin (vfd's ``max_gain`` or
    ``small_gain_margin`` at the optimum, ~1e-6 of the bound, the solver's tolerance) would
    otherwise be compared to its own size and differ by percents between environments that
    agree on the value to 1e-8.
    """
    if not quantity.endswith(": margin"):
        return 0.0
    key = quantity[: -len("margin")] + "value"
    vals = [q.get(key) for q in (qa, qb)]
    return max((abs(v) for v in vals if isinstance(v, int | float) and not isinstance(v, bool)
                and math.isfinite(v)), default=0.0)


def _differ(problem: str, quantity: str, a, b, rtol: float, *, scale: float = 0.0
            ) -> tuple[bool, float | None]:
    numbers = (int, float)
    if (isinstance(a, numbers) and isinstance(b, numbers)
            and not isinstance(a, bool) and not isinstance(b, bool)):
        a, b = float(a), float(b)
        rel = _rel(a, b)
        if scale > max(abs(a), abs(b)) and math.isfinite(a) and math.isfinite(b):
            rel = abs(a - b) / scale
        return rel > _tolerance(problem, quantity, rtol), rel
    return a != b, None


def compare_designs(name_a: str, a: dict[str, dict], name_b: str, b: dict[str, dict], *,
                    rtol: float = RTOL, problems: Iterable[str] | None = None
                    ) -> list[Disagreement]:
    """Disagreements between two sets of designs ``{stem: design dict}``.

    Examples
    --------
    >>> d = {"status": "optimal", "objective": 2.0, "certificate": {"passed": True,
    ...      "checks": [{"name": "g", "value": 0.5, "margin": 0.5, "passed": True}]}}
    >>> e = {**d, "objective": 2.0 * (1 + 1e-9)}
    >>> compare_designs("A", {"p": d}, "B", {"p": e})
    []
    >>> compare_designs("A", {"p": d}, "B", {"p": {**d, "objective": 2.1}})[0].quantity
    'objective'

    A margin is compared on its check's value (an active constraint's margin of 1e-6 that
    moves by 5 % moves the value by 5e-8 of 1):

    >>> act = lambda m: {"status": "optimal", "certificate": {"passed": True, "checks": [
    ...     {"name": "g", "value": 1 - m, "margin": m, "passed": True}]}}
    >>> compare_designs("A", {"p": act(1e-6)}, "B", {"p": act(1.05e-6)})
    []
    """
    out = []
    stems = sorted(set(a) | set(b)) if problems is None else list(problems)
    for stem in stems:
        qa = quantities(a[stem]) if stem in a else {"status": "absent"}
        qb = quantities(b[stem]) if stem in b else {"status": "absent"}
        if not (_designed(a.get(stem)) and _designed(b.get(stem))):
            qa, qb = ({"status": q["status"], "certified": q.get("certified")} for q in (qa, qb))
        for q in list(qa) + [k for k in qb if k not in qa]:
            va, vb = qa.get(q, "absent"), qb.get(q, "absent")
            bad, rel = _differ(stem, q, va, vb, rtol, scale=_margin_scale(q, qa, qb))
            if bad:
                out.append(Disagreement(stem, q, name_a, va, name_b, vb, rel))
    return out


# -- the printed tables -------------------------------------------------------------------------

#: Columns of the certificates table and the format each number is printed with.
CERT_COLUMNS = ("grid maximum", "worst (refined)", "rise between points <=", "bound", "proven")
CERT_FORMATS = {"grid maximum": ".6g", "worst (refined)": ".6g",
                "rise between points <=": ".2g", "bound": ".3g"}
PAPER_COLUMNS = ("paper", "synth", "tolerance", "within")


def _cells(line: str) -> list[str]:
    return [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]


def _parse_certificates(text: str) -> dict[tuple, tuple[str, str | None]]:
    out: dict[tuple, tuple[str, str | None]] = {}
    body, _, tail = text.partition("\n\n")
    for line in body.splitlines()[2:]:
        stem, check, *cells = _cells(line)
        for col, cell in zip(CERT_COLUMNS, cells, strict=False):
            out[("certificates", stem, check.strip("`"), col)] = (cell, CERT_FORMATS.get(col))
    counts = " ".join(tail.split()).partition(":")[2]
    for stem, n in re.findall(r"([\w.-]+) (\d+)", counts):
        out[("certificates", stem, "sampled only", "checks")] = (n, None)
    return out


@functools.cache
def _paper_formats() -> dict[tuple[str, str], tuple[str, tuple[str, ...]]]:
    """``{(source, quantity): (fmt, needs)}`` of the paper-vs-synth rows."""
    from .report import rows

    return {(r.source, r.quantity): (r.fmt, r.needs) for r in rows()}


def _parse_paper(text: str, formats) -> dict[tuple, tuple[str, str | None]]:
    out: dict[tuple, tuple[str, str | None]] = {}
    for line in text.splitlines()[2:]:
        source, quantity, *cells = _cells(line)
        fmt = formats.get((source, quantity), (None,))[0]
        for col, cell in zip(PAPER_COLUMNS, cells, strict=False):
            numeric = col in ("paper", "synth") and cell != "—"
            out[("paper-vs-synth", source, quantity, col)] = (cell, fmt if numeric else None)
    return out


def printed_numbers(designs: dict[str, dict]) -> dict[tuple, tuple[str, str | None]]:
    """Every cell of the README's generated tables rendered from ``designs``:
    ``{key: (text, format or None)}``; a paper-vs-synth row that needs an evaluation the
    designs lack is left out."""
    from .report import render_certificates, render_table, rows

    made = {s: d for s, d in designs.items() if "certificate" in d}
    out = _parse_certificates(render_certificates(made))
    formats = _paper_formats()
    for r in rows():
        if not all(n in made for n in r.needs):
            continue
        try:
            text = render_table(made, [r])
        except (KeyError, IndexError, TypeError, ValueError):
            if all(made[n].get("evaluated", True) for n in r.needs):
                raise
            continue  # a row that reads the evaluation, not run (--no-evaluate)
        out.update(_parse_paper(text, formats))
    return out


def record_numbers(readme: str) -> dict[tuple, tuple[str, str | None]]:
    """The cells of the generated tables in the README text ``readme`` (the record)."""
    from .report import CERTIFICATES, TABLE, extract_block

    out = _parse_certificates(extract_block(readme, CERTIFICATES))
    out.update(_parse_paper(extract_block(readme, TABLE), _paper_formats()))
    return out


def _unit(value: float, fmt: str) -> float:
    m = re.fullmatch(r"\.(\d+)([gef])", fmt)
    if not m:
        raise ValueError(f"expected a format such as '.7g', got {fmt!r}")
    p, kind = int(m.group(1)), m.group(2)
    if kind == "f":
        return 10.0 ** -p
    if value == 0 or not math.isfinite(value):
        return 0.0
    exponent = math.floor(math.log10(abs(value)))
    return 10.0 ** (exponent - (max(p, 1) - 1 if kind == "g" else p))


def printed_agree(a: str, b: str, fmt: str | None) -> bool:
    """Two printed cells agree: the same text, or, printed with ``fmt``, numbers at most one
    unit apart in their last printed digit (the two roundings of values closer than that
    may fall either side of a rounding boundary).

    Examples
    --------
    >>> printed_agree("0.8", "0.8000001", ".7g")    # 0.8000000 and one unit up
    True
    >>> printed_agree("0.8", "0.8000003", ".7g")
    False
    >>> printed_agree("1", "2", ".3g"), printed_agree("yes", "**no**", None)
    (False, False)
    """
    if a == b:
        return True
    if fmt is None:
        return False
    try:
        x, y = float(a), float(b)
    except ValueError:
        return False
    unit = max(_unit(x, fmt), _unit(y, fmt))
    return abs(x - y) <= unit * (1 + 1e-9)


def _key_problem(key: tuple, formats) -> str:
    if key[0] == "certificates":
        return key[1]
    return ",".join(formats.get((key[1], key[2]), ("", ("-",)))[1])


def _key_quantity(key: tuple) -> str:
    if key[0] == "certificates":
        return f"README certificates: {key[2]} [{key[3]}]"
    return f"README paper-vs-synth: {key[1]}: {key[2]} [{key[3]}]"


def compare_printed(name_a: str, a: dict, name_b: str, b: dict, *,
                    undesigned: Iterable[str] = ()) -> list[Disagreement]:
    """Disagreements between two sets of printed cells (:func:`printed_numbers`), each cell
    to its printed digits (:func:`printed_agree`); a cell on one side only is one too.  The
    cells of the ``undesigned`` problems (no design on one side: its status says so) make
    one disagreement per problem, their count.

    Examples
    --------
    >>> a = {("certificates", "p", "g", "bound"): ("1", ".3g")}
    >>> compare_printed("A", a, "B", {("certificates", "p", "g", "bound"): ("1.5", ".3g")})[0].b
    '1.5'
    """
    formats = _paper_formats()
    out = []
    undesigned = set(undesigned)
    missing: dict[str, list[int]] = {}
    for key in sorted(set(a) | set(b)):
        stems = set(_key_problem(key, formats).split(","))
        if stems & undesigned:
            count = missing.setdefault(",".join(sorted(stems)), [0, 0])
            count[0] += key in a
            count[1] += key in b
            continue
        ta, fa = a.get(key, ("absent", None))
        tb, fb = b.get(key, ("absent", None))
        if key in a and key in b and printed_agree(ta, tb, fa or fb):
            continue
        try:
            rel = _rel(float(ta), float(tb))
        except ValueError:
            rel = None
        out.append(Disagreement(_key_problem(key, formats), _key_quantity(key),
                                name_a, ta, name_b, tb, rel))
    for stems, (na, nb) in missing.items():
        if na != nb:
            out.append(Disagreement(stems, "README tables: cells printed", name_a, na,
                                    name_b, nb))
    return out


def _record_required(record: dict, designs: dict[str, dict], run: Iterable[str]) -> set:
    """The record's cells a run of ``run`` (stems) must reproduce: certificate rows of the
    problems run, paper-vs-synth rows whose problems were all run and evaluated."""
    run = set(run)
    formats = _paper_formats()
    need = set()
    for key in record:
        if key[0] == "certificates":
            if key[1] in run:
                need.add(key)
        else:
            stems = formats.get((key[1], key[2]), ("", ()))[1]
            if stems and all(s in run and designs.get(s, {}).get("evaluated") for s in stems):
                need.add(key)
    return need


# -- the information: where rounding grows ------------------------------------------------------

def _numeric_array(x):
    if not isinstance(x, list) or not x:
        return None
    import numpy as np

    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return None
    return arr


def _walk(a, b, path: str, found: list) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        skip_eval = not (a.get("evaluated", True) and b.get("evaluated", True))
        for k in a.keys() & b.keys():
            if k in CLOCKS or (skip_eval and k in ("evaluation", "evaluated")):
                continue
            _walk(a[k], b[k], f"{path}.{k}" if path else k, found)
        return
    if isinstance(a, bool) or isinstance(b, bool):
        return
    if isinstance(a, int | float) and isinstance(b, int | float):
        found.append((_rel(float(a), float(b)), path))
        return
    xa, xb = _numeric_array(a), _numeric_array(b)
    if xa is not None and xb is not None:
        import numpy as np

        if xa.shape != xb.shape:
            found.append((math.inf, f"{path} (shape {xa.shape} vs {xb.shape})"))
            return
        scale = max(np.nanmax(np.abs(xa), initial=0.0), np.nanmax(np.abs(xb), initial=0.0))
        if scale > 0 and np.isfinite(scale):
            err = np.abs(xa - xb)
            k = int(np.nanargmax(err)) if np.isfinite(err).any() else 0
            found.append((float(err.flat[k] / scale), 
                          f"{path}[{k}] (of the largest in the array)"))
        return
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            found.append((math.inf, f"{path} (length {len(a)} vs {len(b)})"))
        for i, (x, y) in enumerate(zip(a, b, strict=False)):
            _walk(x, y, f"{path}[{i}]", found)


#: Keys that locate a worst case rather than measure it (and any key ending ``_at``, e.g.
#: vfd's ``max_gain_at``): a tie between two grid points can move them far with no change of
#: the value.  Reported apart (:func:`largest_deviation`).
LOCATIONS = ("where", "worst_frequency_hz")


def largest_deviation(a: dict, b: dict) -> dict[str, tuple[float, str]]:
    """The largest relative deviation between two design JSONs, and its path: among the
    values, and among the locations of worst cases (:data:`LOCATIONS`).  Clocks are ignored,
    and the evaluation when one side has none; an array's elements are relative to the
    array's largest magnitude.

    Examples
    --------
    >>> dev = largest_deviation({"x": 1.0, "solve_seconds": 3.0, "v": [1.0, 1e-9]},
    ...                         {"x": 1.0, "solve_seconds": 9.0, "v": [1.0, 2e-9]})
    >>> dev["value"]
    (1e-09, 'v[1] (of the largest in the array)')
    """
    found: list = []
    _walk(a, b, "", found)
    out = {"value": (0.0, "-"), "location": (0.0, "-")}
    for rel, path in found:
        keys = re.split(r"[.\[]", path)
        located = any(k in LOCATIONS or k.endswith("_at") for k in keys)
        kind = "location" if located else "value"
        if rel > out[kind][0]:
            out[kind] = (rel, path)
    return out


# -- the whole check ----------------------------------------------------------------------------

def check(problems: list[Path], envs: list[Env], work_dir: Path, *, evaluate: bool = True,
          rtol: float = RTOL, record: str | None = None,
          references: Mapping[str, Mapping[str, dict]] | None = None,
          workers: int | None = None, parallel: int = 1, progress=None) -> Report:
    """Redesign ``problems`` under each of ``envs`` and compare.

    The first environment is the reference: every other one, each of ``references``
    (``{name: {stem: design}}``, designs made elsewhere, e.g. the test suite's batch) and
    the README text ``record`` are compared with it.  ``parallel`` environments run at once
    (each a ``synth batch`` of ``workers`` processes; default: cores / its BLAS threads).

    Examples
    --------
    >>> check([], [], Path("."))
    Traceback (most recent call last):
    ...
    ValueError: expected at least one environment and one problem, got 0 and 0
    """
    if not envs or not problems:
        raise ValueError(f"expected at least one environment and one problem, got {len(envs)} "
                         f"and {len(problems)}")
    stems = [p.stem for p in problems]
    results, probes, seconds = {}, {}, {}

    def run(env: Env) -> None:
        if progress:
            progress(f"{env.name}: {env.describe()}, {env.threads} BLAS threads ...")
        probes[env.name] = probe(env)
        t0 = time.perf_counter()
        results[env.name] = run_env(env, problems, work_dir / env.name, evaluate=evaluate,
                                    workers=workers)
        seconds[env.name] = time.perf_counter() - t0

    with ThreadPoolExecutor(max_workers=max(1, parallel)) as pool:
        for fut in [pool.submit(run, env) for env in envs]:
            fut.result()
    results = {e.name: results[e.name] for e in envs}
    ref_name = envs[0].name
    ref = results[ref_name]
    ref_printed = printed_numbers(ref)
    out: list[Disagreement] = []
    others = {e.name: results[e.name] for e in envs[1:]}
    others.update({name: {s: d for s, d in designs.items() if s in stems}
                   for name, designs in (references or {}).items()})
    for name, designs in others.items():
        out += compare_designs(ref_name, ref, name, designs, rtol=rtol, problems=stems)
        # every certificate cell; the paper-vs-synth cells both render (a side designed
        # without evaluation renders none of the rows that read it)
        mine = printed_numbers(designs)
        both = {k for k in mine if k in ref_printed or k[0] == "certificates"}
        both |= {k for k in ref_printed if k in mine or k[0] == "certificates"}
        undesigned = {s for s in stems if not (_designed(ref[s]) and _designed(designs.get(s)))}
        out += compare_printed(ref_name, {k: v for k, v in ref_printed.items() if k in both},
                               name, {k: v for k, v in mine.items() if k in both},
                               undesigned=undesigned)
    if record is not None:
        rec = record_numbers(record)
        need = _record_required(rec, ref, stems) | (rec.keys() & ref_printed.keys())
        out += compare_printed(ref_name, ref_printed, "README",
                               {k: v for k, v in rec.items() if k in need},
                               undesigned={s for s in stems if not _designed(ref[s])})
    deviations: dict[str, dict[str, tuple[float, str, str]]] = {}
    for stem in stems:
        best = {"value": (0.0, "-", "-"), "location": (0.0, "-", "-")}
        for name, designs in others.items():
            if stem in designs and "certificate" in designs[stem] and "certificate" in ref[stem]:
                for kind, (rel, path) in largest_deviation(ref[stem], designs[stem]).items():
                    if rel > best[kind][0]:
                        best[kind] = (rel, path, name)
        deviations[stem] = best
    return Report(list(envs), results, out, deviations, probes, seconds, rtol, evaluate)


def _table(head: tuple[str, ...], rows: list[tuple]) -> str:
    cells = [tuple(str(c) for c in r) for r in rows]
    widths = [max([len(h)] + [len(r[i]) for r in cells]) for i, h in enumerate(head)]
    line = "  ".join
    out = [line(h.ljust(w) for h, w in zip(head, widths, strict=True)),
           line("-" * w for w in widths)]
    out += [line(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in cells]
    return "\n".join(s.rstrip() for s in out)


def _show(v) -> str:
    if isinstance(v, float):
        return format(v, ".10g")
    return "-" if v is None else str(v)


def format_report(rep: Report) -> str:
    """The report as text: the environments, each problem's status, the disagreements, the
    largest deviations."""
    envs = [e.name for e in rep.envs]
    stems = list(rep.results[envs[0]])
    parts = [f"synth.repro: {len(stems)} problems x {len(envs)} environments, rtol "
             f"{rep.rtol:g}, evaluation {'on' if rep.evaluate else 'off'}", ""]
    rows = []
    for e in rep.envs:
        p = rep.probes[e.name]
        blas = ", ".join(f"{arch} x{n}" for arch, n in p.get("blas", [])) or "?"
        rows.append((e.name, e.describe(), e.threads, blas,
                     ",".join(p.get("simd", [])) or "(baseline)", f"{rep.seconds[e.name]:.1f}"))
    parts += [_table(("environment", "sets", "BLAS threads", "BLAS kernel x threads (probed)",
                      "numpy SIMD", "seconds"), rows), ""]

    def state(d):
        cert = d.get("certificate")
        return d.get("status", "?") + ("" if not cert else
                                       " certified" if cert.get("passed") else " NOT certified")

    parts += [_table(("problem", *envs), [(s, *(state(rep.results[e][s]) for e in envs))
                                          for s in stems]), ""]
    if rep.disagreements:
        parts.append(f"{len(rep.disagreements)} disagreements:")
        parts.append(_table(("problem", "quantity", "env A", "value A", "env B", "value B",
                             "rel. diff"),
                            [(d.problem, d.quantity, d.env_a, _show(d.a), d.env_b, _show(d.b),
                              "-" if d.rel is None else f"{d.rel:.2e}")
                             for d in rep.disagreements]))
    else:
        parts.append("no disagreements: every environment gives the same answer")
    parts += ["", "largest relative deviation anywhere in each JSON, against "
              f"{envs[0]} (information; clocks ignored):"]
    rows = []
    for s, dev in rep.deviations.items():
        (r, path, name), (rl, pl, nl) = dev["value"], dev["location"]
        rows.append((s, f"{r:.2e}", path, name, f"{rl:.2e}", pl, nl))
    parts.append(_table(("problem", "values", "where", "env", "worst-case locations", "where",
                         "env"), rows))
    return "\n".join(parts)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m synth.repro", description=__doc__.split("\n\n")[0],
        epilog="Exit status: 0 every environment agrees, 1 a disagreement, 2 bad input.")
    ap.add_argument("--problems", default=str(ROOT / "problems"), type=Path,
                    help="directory of problem files (default: the shipped problems/)")
    ap.add_argument("--only", nargs="+", metavar="PROBLEM", default=None,
                    help="these problem stems only (e.g. fractional_rc mrc_lowpass)")
    ap.add_argument("--envs", nargs="+", metavar="ENV", default=None,
                    help="these environments only, the first the reference (--list-envs)")
    ap.add_argument("--list-envs", action="store_true", help="list the environments and exit")
    ap.add_argument("--no-evaluate", action="store_true", help="skip the evaluation (faster; "
                    "the paper-vs-synth rows that read it are then not compared)")
    ap.add_argument("--rtol", type=float, default=RTOL,
                    help="relative tolerance of objectives, check values and margins "
                         "(default %(default)g)")
    ap.add_argument("--readme", type=Path, default=ROOT / "README.md",
                    help="the record: a README with the generated tables (default: this "
                         "repository's)")
    ap.add_argument("--no-record", action="store_true", help="compare the environments only")
    ap.add_argument("--workers", type=int, default=None,
                    help="synth batch --workers (default: cores / the environment's threads)")
    ap.add_argument("--parallel", type=int, default=1,
                    help="environments run at once (default %(default)s)")
    ap.add_argument("--keep", type=Path, default=None,
                    help="write each environment's designs to KEEP/<env>/ and keep them")
    args = ap.parse_args(argv)
    envs = environments()
    if args.list_envs:
        for e in envs:
            print(f"{e.name:22s} {e.describe()}  ({e.threads} BLAS thread{'s' * (e.threads > 1)})")
        return EXIT_OK
    if args.envs:
        by_name = {e.name: e for e in envs}
        unknown = [n for n in args.envs if n not in by_name]
        if unknown:
            ap.error(f"unknown environment {', '.join(unknown)}; this machine offers "
                     f"{', '.join(by_name)}")
        envs = [by_name[n] for n in args.envs]
    files = sorted(Path(args.problems).glob("*.toml"))
    if args.only:
        by_stem = {f.stem: f for f in files}
        unknown = [n for n in args.only if n not in by_stem]
        if unknown:
            ap.error(f"unknown problem {', '.join(unknown)} in {args.problems}")
        files = [by_stem[n] for n in args.only]
    if not files:
        ap.error(f"no *.toml problem files in {args.problems}")
    record = None
    if not args.no_record:
        if not args.readme.exists():
            ap.error(f"no README at {args.readme} (--no-record compares the environments only)")
        record = args.readme.read_text()
    with tempfile.TemporaryDirectory(prefix="synth-repro-") as tmp:
        work = args.keep or Path(tmp)
        rep = check(files, envs, work, evaluate=not args.no_evaluate, rtol=args.rtol,
                    record=record, workers=args.workers, parallel=args.parallel,
                    progress=lambda s: print(s, file=sys.stderr, flush=True))
    print(format_report(rep))
    return EXIT_DISAGREE if rep.disagreements else EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
