"""The summary rows of designs, the table ``synth design`` and ``synth batch`` print, and the
warning lines of a design (thin margins, poor fits of measured data)."""

from __future__ import annotations

__all__ = ["FIT_WARN", "MARGIN_WARN", "design_warnings", "error_row", "format_table",
           "format_value", "is_certified", "summary_row"]


def is_certified(d: dict) -> bool:
    """Whether a stored design (``Design.to_dict()``) is ``optimal`` and certified.

    Parameters
    ----------
    d : dict
        The design, as ``Design.to_dict()`` gives it (or as stored).

    Examples
    --------
    >>> is_certified({"status": "optimal", "certificate": {"passed": True}})
    True
    >>> is_certified({"status": "infeasible", "certificate": {"passed": True}})
    False
    """
    return d.get("status") == "optimal" and bool(d.get("certificate", {}).get("passed"))


def summary_row(stem: str, d: dict, seconds: float | None, note: str = "") -> dict:
    """The summary row of a stored design ``d`` of the problem file ``stem``.

    Parameters
    ----------
    stem : str
        The problem file's name without ``.toml``.
    d : dict
        The design, as ``Design.to_dict()`` gives it (or as stored).
    seconds : float or None
        Wall time of the item (0 for a stored result reused).
    note : str
        Shown after the problem's name (``cached``, ``design of <stem>``).

    Returns
    -------
    dict
        ``problem, task, status, objective, certificate, worst_margin, seconds, note, ok``.
    """
    cert = d.get("certificate", {})
    return {"problem": stem, "task": d.get("task", "?"), "status": d.get("status", "?"),
            "objective": d.get("objective"),
            "certificate": ("passed" if cert.get("passed") else "FAILED") if cert else "-",
            "worst_margin": cert.get("worst_margin"), "seconds": seconds, "note": note,
            "ok": is_certified(d)}


def error_row(stem: str, task: str = "?") -> dict:
    """The summary row of an item that stopped with an error (no design, no JSON).

    Parameters
    ----------
    stem : str
        The problem file's name without ``.toml``.
    task : str
        The problem's task, when known.
    """
    return {"problem": stem, "task": task, "status": "solver_error", "objective": None,
            "certificate": "-", "worst_margin": None, "seconds": None, "note": "", "ok": False}


def format_value(x, spec: str) -> str:
    """``x`` formatted with ``spec`` if a float, ``-`` if None, else ``str(x)``.

    Parameters
    ----------
    x : float, None or any
    spec : str
        A format specification (``".4g"``).

    Examples
    --------
    >>> format_value(0.123456, ".3g"), format_value(None, ".3g"), format_value(3, ".3g")
    ('0.123', '-', '3')
    """
    if x is None:
        return "-"
    if isinstance(x, float):
        return format(x, spec)
    return str(x)


def format_table(rows: list[dict]) -> str:
    """The summary table of :func:`summary_row` rows.

    Parameters
    ----------
    rows : list of dict
        Summary rows, in the order to print them.

    Returns
    -------
    str
        A header, a rule and one line per row, columns left-aligned.

    Examples
    --------
    >>> row = summary_row("fractional_rc", {"task": "vfd", "status": "optimal",
    ...                   "objective": 1.5, "certificate": {"passed": True,
    ...                   "worst_margin": 0.05}}, 0.25)
    >>> print(format_table([row]))
    problem        task  status   objective  certificate  worst margin  seconds
    -------------  ----  -------  ---------  -----------  ------------  -------
    fractional_rc  vfd   optimal  1.5        passed       0.05          0.25
    """
    head = ("problem", "task", "status", "objective", "certificate", "worst margin", "seconds")
    body = [(r["problem"] + (f" ({r['note']})" if r["note"] else ""), r["task"], r["status"],
             format_value(r["objective"], ".6g"), r["certificate"],
             format_value(r["worst_margin"], ".4g"), format_value(r["seconds"], ".2f"))
            for r in rows]
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h)
              for i, h in enumerate(head)]
    line = "  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True))
    sep = "  ".join("-" * w for w in widths)
    out = [line, sep] + ["  ".join(c.ljust(w) for c, w in zip(b, widths, strict=True))
                         for b in body]
    return "\n".join(x.rstrip() for x in out)


#: ``synth design`` warns of a check whose margin (relative to its bound) is below this ...
MARGIN_WARN = 1e-3
#: ... and of a rational fit of measured data whose largest relative error is above this.
FIT_WARN = 0.1


def design_warnings(d: dict) -> list[str]:
    """The warning lines of a stored design: thin margins and poor fits of measured data.

    Parameters
    ----------
    d : dict
        ``Design.to_dict()``.

    Examples
    --------
    >>> design_warnings({"certificate": {"checks": [{"name": "baseline_stability",
    ...     "margin": 6e-6, "passed": True}]}, "design": {}})
    ['warning: baseline_stability passes with a margin of 6e-06 (below 0.001)']
    """
    out = [f"warning: {c['name']} passes with a margin of {c['margin']:.3g} (below "
           f"{MARGIN_WARN:g})" for c in d.get("certificate", {}).get("checks", [])
           if c.get("passed") and c.get("margin") is not None and c["margin"] < MARGIN_WARN]

    def fits(v):
        if isinstance(v, dict):
            if isinstance(v.get("fit_error"), dict):
                yield v
            for x in v.values():
                yield from fits(x)
        elif isinstance(v, list):
            for x in v:
                yield from fits(x)

    for f in fits(d.get("design", {})):
        e = f["fit_error"]
        if e.get("max") is not None and e["max"] > FIT_WARN:
            out.append(f"warning: the design uses a rational fit of the measured plant with "
                       f"relative error up to {e['max']:.3g} (at {e.get('worst_hz', 0):g} Hz, "
                       f"rms {e.get('rms', float('nan')):.3g}): certify it on the data")
    return out
