"""Where synth's results go through expanded polynomials, and how well conditioned they are.

``python -m benchmarks.conditioning [--only STEM ...] [--no-evaluate STEM ...] [--out FILE]``

Not part of ``make bench``.  Every ``problems/*.toml`` (or the ``--only`` stems) is run by
``synth.synthesize(path, evaluate=...)`` in its own child interpreter (fresh caches: a
problem's calls are its own), in which the polynomial entry points are monkeypatched:

* ``numpy.roots``: the largest relative movement of the roots under ``N_PERT`` random
  relative perturbations of the coefficients of size ``1e-14`` (signs random), divided by
  ``1e-14`` -- the *amplification* (relative error out / relative error in; about
  ``log10`` of it digits are lost to a rounding of the coefficients);
* ``numpy.poly``: the same measure on the polynomial it returns (how well those
  coefficients determine their roots), and the round trip ``roots(poly(r))`` against ``r``;
* ``numpy.polyval`` (degree >= 3): ``max_x sum |c_k| |x|^k / |p(x)|``, the relative
  condition number of the evaluation (its rounding error is that times ``eps``), over the
  call's points where ``|p|`` is at least ``ZERO_FLOOR`` times its largest value there (at
  a zero of ``p`` on the grid the relative condition is unbounded and irrelevant: that
  maximum is kept as ``amp_all``); with ``rel_size`` (``|p|`` at the worst point over its
  largest value) and ``normwise`` (``max sum |c_k||x|^k / max |p|``: the error relative to
  the polynomial's size, what counts for a numerator);
* ``numpy.polymul`` / ``numpy.convolve`` (products of factors): the root amplification of
  the product (degree <= ``MAX_ROOT_DEGREE``; the longer ones are FIR taps or signals and
  are only counted) and that of the factors, for comparison;
* ``numpy.polyadd`` / ``numpy.polysub``: the cancellation ``(|a| + |b|) / |a +- b|``
  (2-norms of the coefficient vectors);
* ``numpy.linalg.eigvals`` of companion matrices (a batched ``np.roots``): as ``np.roots``;
* ``scipy.signal.tf2ss`` (and ``control.tf2ss``): the degree, the spread
  ``max|a_k|/min|a_k|`` of the denominator, ``cond(A)`` and the root amplification of the
  denominator (how well the companion form's coefficients fix the poles);
* ``scipy.signal.cont2discrete`` (ZOH of ``(num, den)``): also the error of its numerator
  against :func:`synth.factored.zoh_zpk`'s factors expanded (relative, 2-norm; the
  amplification is that error over ``eps``), of its zeros against those factors, and of
  its frequency response against theirs on the unit circle;
* ``scipy.signal.bilinear`` / ``butter`` / ``lfilter`` / ``tf2zpk`` / ``zpk2tf`` /
  ``ss2tf`` (and ``control.ss2tf``): the root amplification of the denominator they return
  or run (``butter``: also its round trip against its own poles).

A call is recorded when the function's immediate Python caller is a file of ``synth/``
(its file:line:column and function are the call site: two calls on one line, ``polyval(b,
z) / polyval(a, z)``, are two sites); the calls numpy, scipy or control make on
synth's behalf are part of the recorded outer call.  Inputs are measured once per distinct
value (the first ``MEASURE_ALL`` of a site, then one in ``MEASURE_EVERY``); every call is
counted.  Per call site and problem: count, largest degree, worst amplification.  The
table (sorted by worst amplification over the problems) is printed and, with everything
else, written to ``--out`` (default ``benchmarks/results_conditioning.json``, git-ignored).
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import json
import math
import os
import subprocess
import sys
import tempfile
import time
import traceback
import warnings
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = ROOT / "problems"
DEFAULT_OUT = Path(__file__).resolve().parent / "results_conditioning.json"

DELTA = 1e-14          # relative size of the coefficient perturbations
N_PERT = 4             # perturbations per measured polynomial
MAX_ROOT_DEGREE = 120  # products longer than this are taps or signals: counted only
MEASURE_ALL = 300      # distinct inputs measured in full per site ...
MEASURE_EVERY = 10     # ... then one in this many
EPS = float(np.finfo(float).eps)
ZERO_FLOOR = 1e-8      # polyval: points with |p| below this times max |p| are its zeros

# the problems run with evaluate=False, and why.  None: under the instrumentation every
# shipped problem's design and evaluation took under 75 s (the whole run about 8 minutes on
# the shared 2-core machine); ``--no-evaluate STEM`` adds one for a run
NO_EVALUATE: dict[str, str] = {}

__all__ = ["main", "run_problem"]


# -- measures ---------------------------------------------------------------------------


class _Measures:
    """The originals of the patched functions and the measures built on them."""

    def __init__(self, orig: dict):
        self.o = orig
        self.rng = np.random.default_rng(0)

    def roots(self, c) -> np.ndarray:
        return self.o["numpy.roots"](c)

    def root_amp(self, c) -> dict | None:
        """Largest relative root movement over ``N_PERT`` perturbations, over ``DELTA``."""
        from scipy.optimize import linear_sum_assignment

        c = np.asarray(c)
        if c.ndim != 1:
            return None
        c = np.trim_zeros(c, "f")
        if c.size < 2 or not np.all(np.isfinite(c)) or c.size - 1 > 4 * MAX_ROOT_DEGREE:
            return None
        r0 = self.roots(c)
        if r0.size == 0:
            return None
        floor = 1e-8 * float(np.max(np.abs(r0)))
        worst, at = 0.0, r0[0]
        for _ in range(N_PERT):
            u = self.rng.choice([-1.0, 1.0], size=c.size)
            r1 = self.roots(c * (1.0 + DELTA * u))
            if r1.size != r0.size:   # a leading coefficient perturbed to zero: cannot be
                continue
            cost = np.abs(r0[:, None] - r1[None, :])
            i, j = linear_sum_assignment(cost)
            rel = cost[i, j] / np.maximum(np.abs(r0[i]), floor)
            k = int(np.argmax(rel))
            if rel[k] > worst:
                worst, at = float(rel[k]), r0[i[k]]
        return {"amp": worst / DELTA, "degree": int(c.size - 1),
                "root": [float(np.real(at)), float(np.imag(at))]}

    def matched_error(self, a, b) -> float:
        """Largest relative distance between matched members of two root sets."""
        from scipy.optimize import linear_sum_assignment

        a = np.atleast_1d(np.asarray(a, complex))
        b = np.atleast_1d(np.asarray(b, complex))
        if a.size != b.size:
            return math.inf
        if a.size == 0:
            return 0.0
        cost = np.abs(a[:, None] - b[None, :])
        i, j = linear_sum_assignment(cost)
        floor = 1e-8 * float(np.max(np.abs(a)))
        return float(np.max(cost[i, j] / np.maximum(np.abs(a[i]), floor)))

    # per entry point: (args, kwargs, result) -> dict with "degree", "amp" (or None), extras

    def m_roots(self, a, k, out):
        return self.root_amp(a[0]) or {"degree": max(len(np.atleast_1d(a[0])) - 1, 0)}

    def m_poly(self, a, k, out):
        seq = np.asarray(a[0])
        if seq.ndim == 2 and seq.shape[0] == seq.shape[1] and seq.size:  # a matrix: char poly
            return {"degree": int(seq.shape[0]), **_only_amp(self.root_amp(out))}
        res = {"degree": int(np.asarray(out).size - 1), **_only_amp(self.root_amp(out))}
        if seq.ndim == 1 and seq.size:
            res["roundtrip"] = self.matched_error(seq, self.roots(out))
        return res

    def m_polyval(self, a, k, out):
        p = np.asarray(a[0])
        x = np.asarray(a[1] if len(a) > 1 else k["x"])
        if p.ndim != 1:
            return {"degree": int(p.shape[0] - 1) if p.ndim else 0}
        deg = int(p.size - 1)
        if deg < 3:
            return {"degree": deg}
        with np.errstate(all="ignore"):
            top = np.atleast_1d(self.o["numpy.polyval"](np.abs(p), np.abs(x)))
            val = np.atleast_1d(np.abs(np.asarray(out)))
            ratio = np.where(val > 0, top / np.where(val > 0, val, 1.0),
                             np.where(top > 0, np.inf, 1.0))
        # the points where p is at its zeros (|p| below ZERO_FLOOR times its largest value
        # over the call's points: a numerator's structural zero on the grid, e.g. at
        # Nyquist) have an unbounded relative condition and an irrelevant relative error:
        # they are left out of "amp" and reported as "amp_all" and "excluded"
        keep = val >= ZERO_FLOOR * np.max(val) if val.size and np.max(val) > 0 else \
            np.ones(val.shape, bool)
        xs = np.broadcast_to(np.atleast_1d(x), ratio.shape)
        i_all = int(np.argmax(ratio))
        peak = float(np.max(val)) if val.size else 0.0
        res = {"degree": deg, "amp_all": float(ratio[i_all]), "excluded": int(np.sum(~keep))}
        if np.any(keep):
            i = int(np.argmax(np.where(keep, ratio, -1.0)))
            res["amp"] = float(ratio[i])
            res["at"] = [float(np.real(xs[i])), float(np.imag(xs[i]))]
            # |p| there relative to its largest value over the call's points, and the
            # error relative to that largest value (sum |c_k||x|^k / max |p|): what counts
            # for a numerator, whose small values matter absolutely, not relatively
            res["rel_size"] = float(val[i] / peak) if peak > 0 else None
            res["normwise"] = float(np.max(top) / peak) if peak > 0 else None
        return res

    def m_product(self, a, k, out):
        out = np.asarray(out)
        if out.ndim != 1 or np.asarray(a[0]).ndim != 1 or np.asarray(a[1]).ndim != 1:
            return {"degree": None}
        deg = int(out.size - 1)
        if deg < 1 or deg > MAX_ROOT_DEGREE:
            return {"degree": deg}
        res = {"degree": deg, **_only_amp(self.root_amp(out))}
        ins = [self.root_amp(x) for x in a[:2]]
        res["amp_factors"] = max([x["amp"] for x in ins if x] or [0.0])
        return res

    def m_sum(self, a, k, out):
        x, y = (np.atleast_1d(np.asarray(v)) for v in a[:2])
        out = np.atleast_1d(np.asarray(out))
        n = float(np.linalg.norm(out))
        deg = int(out.size - 1)
        if n == 0.0:
            return {"degree": deg}
        return {"degree": deg, "amp": (float(np.linalg.norm(x)) + float(np.linalg.norm(y))) / n}

    def m_eigvals(self, a, k, out):
        m = np.asarray(a[0])
        stack = m.reshape(-1, *m.shape[-2:])
        n = m.shape[-1]
        worst = {"degree": n, "amp": 0.0}
        for i in _spread_indices(stack.shape[0], 64):
            r = self.root_amp(np.concatenate([[1.0], -stack[i, 0, :]]))
            if r and r["amp"] > worst["amp"]:
                worst = r
        worst["companions"] = int(stack.shape[0])
        return worst

    def m_tf2ss(self, a, k, out):
        num, den = (np.atleast_1d(np.asarray(v, float)) for v in a[:2])
        den = np.trim_zeros(den, "f")
        res = {"degree": int(den.size - 1), "spread": _spread(den)}
        A = np.asarray(out[0])
        if A.size:
            res["cond_A"] = float(np.linalg.cond(A))
        res.update(_only_amp(self.root_amp(den)))
        return res

    def m_c2d(self, a, k, out):
        """``cont2discrete``: the numerator (the difference of two characteristic polynomials
        in ``ss2tf``) against the factored ZOH of :func:`synth.factored.zoh_zpk`."""
        from synth import factored

        system, dt = a[0], float(a[1])
        method = k.get("method", a[2] if len(a) > 2 else "zoh")
        if not (isinstance(system, tuple | list) and len(system) == 2):
            return {"degree": None, "form": f"{len(system)}-tuple"}
        num = np.trim_zeros(np.atleast_1d(np.asarray(system[0], float)).ravel(), "f")
        den = np.trim_zeros(np.atleast_1d(np.asarray(system[1], float)).ravel(), "f")
        res = {"degree": int(den.size - 1), "spread": _spread(den), "method": method}
        if method != "zoh":
            return res
        num_d = np.atleast_1d(np.asarray(out[0], float)).ravel()
        den_d = np.atleast_1d(np.asarray(out[1], float)).ravel()
        num_d, den_d = num_d / den_d[0], den_d / den_d[0]
        zc = self.roots(num) if num.size > 1 else np.zeros(0)
        pc = self.roots(den)
        zd, pd, kd = factored.zoh_zpk(zc, pc, num[0] / den[0], dt)
        ref_num = kd * (np.real(self.o["numpy.poly"](zd)) if zd.size else np.ones(1))
        ref_num = np.concatenate([np.zeros(num_d.size - ref_num.size), ref_num])
        res["num_rel_err"] = float(np.linalg.norm(num_d - ref_num) / np.linalg.norm(ref_num))
        res["amp"] = res["num_rel_err"] / EPS
        lead = np.abs(num_d) > 1e-10 * np.max(np.abs(num_d))   # the strictly proper leading ~0
        first = int(np.argmax(lead))
        zz = self.roots(num_d[first:]) if num_d.size - first > 1 else np.zeros(0)
        res["zero_rel_err"] = self.matched_error(zd, zz)
        w = np.geomspace(1e-4, np.pi, 256)
        z = np.exp(1j * w)
        with np.errstate(all="ignore"):
            h = self.o["numpy.polyval"](num_d, z) / self.o["numpy.polyval"](den_d, z)
        href = factored.zpk_response(zd, pd, kd, z)
        res["response_rel_err"] = float(np.max(np.abs(h - href) / np.abs(href)))
        return res

    def m_den_out(self, a, k, out, index: int = 1):
        try:
            den = np.atleast_1d(np.asarray(out[index]))
        except (TypeError, IndexError):
            return {"degree": None}
        if den.ndim != 1:
            den = den.ravel()
        return {"degree": int(np.trim_zeros(den, "f").size - 1), **_only_amp(self.root_amp(den))}

    def m_lfilter(self, a, k, out):
        den = np.atleast_1d(np.asarray(a[1] if len(a) > 1 else k["a"]))
        res = {"degree": int(den.size - 1)}
        if den.size > 2:
            res.update(_only_amp(self.root_amp(den)))
        return res

    def m_tf2zpk(self, a, k, out):
        den = np.atleast_1d(np.asarray(a[1]))
        return {"degree": int(den.size - 1), **_only_amp(self.root_amp(den))}

    def m_butter(self, a, k, out):
        if k.get("output", "ba") != "ba" or not isinstance(out, tuple) or len(out) != 2:
            return {"degree": int(a[0])}
        res = self.m_den_out(a, k, out)
        kz = dict(k, output="zpk")
        _, p, _ = self.o["scipy.signal.butter"](*a, **kz)
        res["roundtrip"] = self.matched_error(p, self.roots(out[1]))
        return res


def _column(frame) -> int:
    """Column of the call being made in ``frame`` (two calls on one line: ``num``/``den``)."""
    try:
        pos = list(frame.f_code.co_positions())[frame.f_lasti // 2]
        return int(pos[2]) + 1 if pos[2] is not None else 0
    except (AttributeError, IndexError):   # pragma: no cover - Python < 3.11
        return 0


def _companion(args, kwargs) -> bool:
    """``eigvals`` of companion matrices only (a batched ``np.roots``)."""
    m = np.asarray(args[0]) if args else None
    if m is None or m.ndim < 2 or m.shape[-1] != m.shape[-2] or m.shape[-1] < 2:
        return False
    n = m.shape[-1]
    sub = m.reshape(-1, n, n)[0, 1:, :]
    return bool(np.array_equal(sub[:, :-1], np.eye(n - 1)) and not np.any(sub[:, -1]))


def _only_amp(r):
    return {} if not r else {"amp": r["amp"], "root": r["root"]}


def _spread(c) -> float | None:
    c = np.abs(np.asarray(c, float))
    nz = c[c > 0]
    return float(np.max(nz) / np.min(nz)) if nz.size else None


def _spread_indices(n: int, k: int) -> list[int]:
    return sorted(set(np.linspace(0, n - 1, min(n, k)).round().astype(int).tolist()))


def _digest(args) -> str:
    h = hashlib.blake2b(digest_size=16)
    for x in args:
        if isinstance(x, np.ndarray | list | tuple):
            arr = np.asarray(x) if not isinstance(x, tuple) or all(
                np.isscalar(v) for v in x) else None
            if arr is not None and arr.dtype != object:
                h.update(str(arr.shape).encode() + str(arr.dtype).encode())
                h.update(np.ascontiguousarray(arr).tobytes())
                continue
            for v in x:
                h.update(_digest([v]).encode())
            continue
        h.update(repr(x).encode())
    return h.hexdigest()


# -- the instrumentation ------------------------------------------------------------------

# (module, attribute, measure method, dedupe: measure each distinct input once[, accept:
# the calls that are polynomial computations])
ENTRY_POINTS = [
    ("numpy", "roots", "m_roots", True),
    ("numpy", "poly", "m_poly", True),
    ("numpy", "polyval", "m_polyval", False),
    ("numpy", "polymul", "m_product", True),
    ("numpy", "convolve", "m_product", True),
    ("numpy", "polyadd", "m_sum", False),
    ("numpy", "polysub", "m_sum", False),
    ("numpy.linalg", "eigvals", "m_eigvals", True, _companion),
    ("scipy.signal", "tf2ss", "m_tf2ss", True),
    ("scipy.signal", "cont2discrete", "m_c2d", True),
    ("scipy.signal", "bilinear", "m_den_out", True),
    ("scipy.signal", "butter", "m_butter", True),
    ("scipy.signal", "lfilter", "m_lfilter", True),
    ("scipy.signal", "tf2zpk", "m_tf2zpk", True),
    ("scipy.signal", "zpk2tf", "m_den_out", True),
    ("scipy.signal", "ss2tf", "m_den_out", True),
    ("control", "tf2ss", "m_tf2ss", True),
    ("control", "ss2tf", "m_den_out", True),
]


class Recorder:
    """Patches the entry points; aggregates per ``(entry point, call site)``."""

    def __init__(self):
        import importlib

        import synth

        self.prefix = str(Path(synth.__file__).resolve().parent) + os.sep
        self.root = str(Path(synth.__file__).resolve().parent.parent) + os.sep
        self.sites: dict = {}
        self.seen: dict = {}
        self.busy = False
        self.patched = []
        orig = {}
        for mod_name, attr, *_ in ENTRY_POINTS:
            try:
                mod = importlib.import_module(mod_name)
            except ImportError:   # pragma: no cover - control is a dependency
                continue
            if hasattr(mod, attr):
                orig[f"{mod_name}.{attr}"] = getattr(mod, attr)
        self.measures = _Measures(orig)
        self.errors: list[str] = []
        for mod_name, attr, method, dedupe, *accept in ENTRY_POINTS:
            key = f"{mod_name}.{attr}"
            if key not in orig:
                continue
            mod = importlib.import_module(mod_name)
            setattr(mod, attr, self._wrap(key, orig[key], getattr(self.measures, method),
                                          dedupe, accept[0] if accept else None))
            self.patched.append((mod, attr, orig[key]))

    def restore(self) -> None:
        for mod, attr, fn in self.patched:
            setattr(mod, attr, fn)
        self.patched = []

    def _wrap(self, key, fn, measure, dedupe, accept):
        rec = self

        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            out = fn(*args, **kwargs)
            if rec.busy:
                return out
            caller = sys._getframe(1)
            path = caller.f_code.co_filename
            if not path.startswith(rec.prefix) or (accept and not accept(args, kwargs)):
                return out
            site = (key, f"{path[len(rec.root):]}:{caller.f_lineno}:{_column(caller)}",
                    caller.f_code.co_name)
            rec.busy = True
            try:
                rec._record(site, measure, dedupe, args, kwargs, out)
            finally:
                rec.busy = False
            return out

        return wrapper

    def _record(self, site, measure, dedupe, args, kwargs, out) -> None:
        s = self.sites.get(site)
        if s is None:
            s = self.sites[site] = {"entry": site[0], "site": site[1], "function": site[2],
                                    "count": 0, "measured": 0, "distinct": 0,
                                    "max_degree": None, "amp": None, "worst": None}
        s["count"] += 1
        if dedupe:
            seen = self.seen.setdefault(site, set())
            try:
                d = _digest(list(args) + sorted(kwargs.items()))
            except Exception:   # noqa: BLE001 - an unhashable input: measure it
                d = None
            if d is not None:
                if d in seen:
                    return
                seen.add(d)
            s["distinct"] += 1
            if s["distinct"] > MEASURE_ALL and s["distinct"] % MEASURE_EVERY:
                return
        try:
            with warnings.catch_warnings(), np.errstate(all="ignore"):
                warnings.simplefilter("ignore")
                r = measure(args, kwargs, out)
        except Exception as exc:  # noqa: BLE001 - a measure must not break the run
            self.errors.append(f"{site}: {type(exc).__name__}: {exc}")
            return
        if r is None:
            return
        s["measured"] += 1
        deg = r.get("degree")
        if deg is not None and (s["max_degree"] is None or deg > s["max_degree"]):
            s["max_degree"] = deg
        amp = r.get("amp")
        if amp is not None and (s["amp"] is None or not amp <= s["amp"]):
            s["amp"], s["worst"] = amp, r


def run_problem(path: Path, *, evaluate: bool) -> dict:
    """Design (and evaluate) one problem under the instrumentation, in this process."""
    import matplotlib

    matplotlib.use("Agg")
    import control  # noqa: F401  (patched too; synth imports it lazily)
    import scipy.signal  # noqa: F401

    import synth

    rec = Recorder()
    t0 = time.perf_counter()
    error = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            synth.synthesize(str(path), evaluate=evaluate)
    except Exception:  # noqa: BLE001 - reported with the calls made until then
        error = traceback.format_exc(limit=6)
    finally:
        rec.restore()
    rows = [dict(v) for v in rec.sites.values() if v["count"] > 0]
    return {"problem": path.stem, "evaluate": evaluate, "seconds": time.perf_counter() - t0,
            "error": error, "measure_errors": rec.errors[:20], "sites": rows}


# -- the parent: one child per problem, the table ------------------------------------------


def _json_safe(x):
    if isinstance(x, dict):
        return {str(k): _json_safe(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_json_safe(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return "inf" if x > 0 else ("-inf" if x < 0 else "nan")
    return x


def _amp(x) -> float:
    if x is None:
        return -1.0
    return math.inf if x == "inf" else float(x)


def aggregate(problems: dict) -> list[dict]:
    """One row per ``(entry point, call site)`` over the problems."""
    rows: dict = {}
    for name, res in problems.items():
        for s in res.get("sites", []):
            key = (s["entry"], s["site"])
            r = rows.setdefault(key, {"entry": s["entry"], "site": s["site"],
                                      "function": s["function"], "problems": {},
                                      "count": 0, "max_degree": None, "amp": None,
                                      "worst_problem": None, "worst": None})
            r["count"] += s["count"]
            r["problems"][name] = {"count": s["count"], "max_degree": s["max_degree"],
                                   "amp": s["amp"]}
            if s["max_degree"] is not None and (r["max_degree"] is None
                                                or s["max_degree"] > r["max_degree"]):
                r["max_degree"] = s["max_degree"]
            if s["amp"] is not None and _amp(s["amp"]) > _amp(r["amp"]):
                r["amp"], r["worst_problem"], r["worst"] = s["amp"], name, s["worst"]
    return sorted(rows.values(), key=lambda r: (-_amp(r["amp"]), r["site"], r["entry"]))


def format_table(rows: list[dict]) -> str:
    head = (f"{'worst amp':>10}  {'digits':>6}  {'deg':>7}  {'calls':>7}  {'entry':<18}  "
            f"{'call site (function)':<62}  problems (worst first)")
    lines = [head, "-" * len(head)]
    for r in rows:
        a = _amp(r["amp"])
        amp = "-" if a < 0 else ("inf" if math.isinf(a) else f"{a:.2e}")
        digits = "-" if a < 1 else ("inf" if math.isinf(a) else f"{math.log10(a):.1f}")
        probs = sorted(r["problems"], key=lambda p: -_amp(r["problems"][p]["amp"]))
        short = ", ".join(probs[:4]) + (f" +{len(probs) - 4}" if len(probs) > 4 else "")
        wd = (r["worst"] or {}).get("degree")
        deg = ("-" if r["max_degree"] is None else str(r["max_degree"])) if wd is None else \
            f"{wd}/{r['max_degree']}"
        entry = r["entry"].replace("scipy.signal.", "signal.").replace("numpy.", "np.")
        site = f"{r['site']} ({r['function']})"
        lines.append(f"{amp:>10}  {digits:>6}  {deg:>7}  {r['count']:>7}  {entry:<18}  "
                     f"{site:<62}  {short}")
    return "\n".join(lines)


def _child(path: Path, evaluate: bool, timeout_s: float) -> dict:
    fd, out = tempfile.mkstemp(prefix=f"cond-{path.stem}-", suffix=".json")
    os.close(fd)
    cmd = [sys.executable, "-m", "benchmarks.conditioning", "--child", str(path),
           "--result", out] + ([] if evaluate else ["--child-no-evaluate"])
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True, timeout=timeout_s)
        text = Path(out).read_text()
        res = json.loads(text) if text.strip() else {}
        if proc.returncode and "error" not in res:
            res["error"] = f"exit code {proc.returncode}: {proc.stderr[-2000:]}"
    except subprocess.TimeoutExpired:
        res = {"problem": path.stem, "evaluate": evaluate,
               "error": f"timed out after {timeout_s:g} s", "sites": []}
    finally:
        Path(out).unlink(missing_ok=True)
    res["wall_s"] = time.perf_counter() - t0
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.conditioning",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--only", action="append", default=[], metavar="STEM",
                    help="a problem file's stem (problems/STEM.toml); repeatable")
    ap.add_argument("--no-evaluate", action="append", default=[], metavar="STEM",
                    help="run this problem with evaluate=False (besides NO_EVALUATE)")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="JSON output path")
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds per problem")
    ap.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--child-no-evaluate", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--result", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child is not None:
        res = run_problem(args.child, evaluate=not args.child_no_evaluate)
        args.result.write_text(json.dumps(_json_safe(res)))
        return 0
    files = sorted(PROBLEMS.glob("*.toml"))
    if args.only:
        missing = set(args.only) - {f.stem for f in files}
        if missing:
            print(f"error: no problems/{sorted(missing)[0]}.toml", file=sys.stderr)
            return 2
        files = [f for f in files if f.stem in args.only]
    no_eval = set(NO_EVALUATE) | set(args.no_evaluate)
    meta = {"started": datetime.now(UTC).isoformat(timespec="seconds"), "delta": DELTA,
            "perturbations": N_PERT, "no_evaluate": {s: NO_EVALUATE.get(s, "--no-evaluate")
                                                     for s in sorted(no_eval)},
            "versions": {m.__name__: m.__version__ for m in (np, __import__("scipy"))}}
    problems = {}
    t0 = time.perf_counter()
    for f in files:
        ev = f.stem not in no_eval
        print(f"[{time.perf_counter() - t0:7.1f} s] {f.stem} (evaluate={ev}) ...",
              file=sys.stderr, flush=True)
        problems[f.stem] = _child(f, ev, args.timeout)
        if problems[f.stem].get("error"):
            last = problems[f.stem]["error"].strip().splitlines()[-1]
            print(f"    error: {last}", file=sys.stderr, flush=True)
    rows = aggregate(problems)
    text = format_table(rows)
    print(text)
    meta["seconds"] = time.perf_counter() - t0
    run = {"meta": meta, "sites": rows, "problems": problems, "table": text}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(_json_safe(run), indent=1))
    print(f"\nwritten: {args.out}", file=sys.stderr)
    return 1 if any(p.get("error") for p in problems.values()) else 0


if __name__ == "__main__":
    raise SystemExit(main())
