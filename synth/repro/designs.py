"""Comparing two sets of designs: status, certificate, objective, each check's numbers."""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Iterable
from dataclasses import dataclass

#: Default relative tolerance of objectives and certificate values and margins.
RTOL = 1e-6
#: ``"problem:quantity"`` patterns (:func:`fnmatch.fnmatch`) allowed a wider relative
#: tolerance than ``--rtol``: ``{pattern: (rtol, why)}``.  Empty: no number needs one yet.
WIDER: dict[str, tuple[float, str]] = {}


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


def rel_difference(a: float, b: float) -> float:
    if a == b or (math.isnan(a) and math.isnan(b)):
        return 0.0
    scale = max(abs(a), abs(b))
    return math.inf if not math.isfinite(scale) else abs(a - b) / scale


def _tolerance(problem: str, quantity: str, rtol: float) -> float:
    for pattern, (wider, _why) in WIDER.items():
        if fnmatch.fnmatch(f"{problem}:{quantity}", pattern):
            return max(rtol, wider)
    return rtol


def designed(design: dict | None) -> bool:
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
        rel = rel_difference(a, b)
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
        if not (designed(a.get(stem)) and designed(b.get(stem))):
            qa, qb = ({"status": q["status"], "certified": q.get("certified")} for q in (qa, qb))
        for q in list(qa) + [k for k in qb if k not in qa]:
            va, vb = qa.get(q, "absent"), qb.get(q, "absent")
            bad, rel = _differ(stem, q, va, vb, rtol, scale=_margin_scale(q, qa, qb))
            if bad:
                out.append(Disagreement(stem, q, name_a, va, name_b, vb, rel))
    return out

