"""The summary rows of designs and the table ``synth design`` and ``synth batch`` print."""

from __future__ import annotations

__all__ = ["error_row", "format_table", "format_value", "is_certified", "summary_row"]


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
