"""The report as text: environments, each problem's status, disagreements, deviations."""

from __future__ import annotations

from .check import Report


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

