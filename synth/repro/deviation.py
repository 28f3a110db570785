"""For information: the largest relative deviation anywhere in two design JSONs."""

from __future__ import annotations

import math
import re

from .designs import rel_difference

#: JSON keys that are clocks, not results: ignored by :func:`largest_deviation`.
CLOCKS = frozenset({"solve_seconds", "solver_seconds", "seconds"})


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
        found.append((rel_difference(float(a), float(b)), path))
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

