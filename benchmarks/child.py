"""Child-process entry point: ``python -m benchmarks.child NAME [--quick] --result FILE``."""

from __future__ import annotations

import argparse
import json
import math
import resource
import traceback
import warnings
from pathlib import Path


def _clean(x):
    """JSON-safe: non-finite floats become ``None``, numpy scalars plain numbers."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    if hasattr(x, "item") and not isinstance(x, str):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.child")
    ap.add_argument("name")
    ap.add_argument("--result", required=True)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    from .cases import CASES

    code = 0
    caught = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = CASES[args.name].run(quick=args.quick)
    except Exception:  # reported in the table, the suite goes on
        result = {"error": traceback.format_exc(limit=6)}
        code = 1
    if caught:
        result["warnings"] = sorted({f"{w.category.__name__}: {w.message}" for w in caught})[:10]
    result["self_peak_rss_kib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    result["children_peak_rss_kib"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    Path(args.result).write_text(json.dumps(_clean(result)))
    return code


if __name__ == "__main__":
    raise SystemExit(main())
