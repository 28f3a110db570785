"""The printed table of a benchmark run."""

from __future__ import annotations

__all__ = ["format_report", "table"]


def _f(x, spec=".3g", none="-") -> str:
    if x is None:
        return none
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int | float):
        return format(x, spec)
    return str(x)


def _mib(res: dict) -> str:
    kib = res.get("peak_rss_kib")
    return "-" if kib is None else f"{kib / 1024:.0f}"


def table(head, rows) -> str:
    """Left-aligned columns separated by two spaces.

    Examples
    --------
    >>> print(table(("a", "bb"), [("1", "2"), ("333", "4")]))
    a    bb
    ---  --
    1    2
    333  4
    """
    rows = [tuple(str(c) for c in r) for r in rows]
    widths = [max([len(h)] + [len(r[i]) for r in rows]) for i, h in enumerate(head)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)).rstrip(),
             "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()
              for r in rows]
    return "\n".join(lines)


def _error_rows(results, kind):
    return [(name, "ERROR: " + r["error"].strip().splitlines()[-1][:100])
            for name, r in results.items()
            if "error" in r and name.startswith(kind)]


def _export_section(results: dict) -> list[str]:
    """The exported C loop per numeric format: one row per design and format."""
    out = []
    for n, r in results.items():
        if r.get("kind") != "export":
            continue
        out += ["", f"Exported C loop per numeric format ({n}: {r['steps']} steps of the "
                    f"harness's e, min of {r['repeats']}; C: "
                    f"{(r['compiler'] + ' -O2') if r['compiler'] else 'none'}; "
                    "ratios to float64 of this run)"]
        rows = []
        for label, d in r["designs"].items():
            ratio = d["ratio_to_float64"]
            for fmt, f in d["formats"].items():
                c = f.get("c", {})
                rows.append((label, fmt, "refused" if f["refused"] else "certified",
                             f"{_f(f['deviation_rel'], '.2g')} / "
                             f"{_f(f['tolerance_rel'], '.2g')}",
                             _f(c.get("ns_per_step")),
                             f"{_f(ratio['c'].get(fmt, 1.0 if c else None))} "
                             f"({_f(ratio.get('c_cpu', {}).get(fmt, 1.0 if c else None))})",
                             _f(f["emulation"]["ns_per_step"]),
                             _f(ratio["emulation"].get(fmt, 1.0)),
                             _f(c.get("equals_emulation")), _f(f["export_s"])))
        out.append(table(("design", "format", "export", "dev / tol (rel)", "C ns/step",
                          "C / f64 (cpu)", "emu ns/step", "emu / f64", "C = emu", "export s"),
                         rows))
        for label, d in r["designs"].items():
            out.append(f"  {label}: {d['problem']}, scheme {d['scheme']}, designed in "
                       f"{d['design_s']:.3g} s")
            for fmt, f in d["formats"].items():
                if f["refused"]:
                    out.append(f"    {fmt} refused: {f['refused']}")
        if r.get("note"):
            out.append(f"  note: {r['note']}")
    out += [f"  {n}: {e}" for n, e in _error_rows(results, "export_")]
    return out


def format_report(run: dict) -> str:
    """The whole report: header, one table per group, the targets."""
    meta, results = run["meta"], run["cases"]
    out = [f"synth benchmarks ({'quick' if meta['quick'] else 'full'} run), {meta['started']}, "
           f"{meta['cpus']} CPUs, load average {meta['loadavg_start'][0]:.1f} at start, "
           f"{meta['loadavg_end'][0]:.1f} at end",
           "The machine is shared: absolute times are noisy (min of N repeats shown); ratios of "
           "times measured back to back in one process are less so.  (cpu): the same from "
           "process CPU time, which waiting for a core does not inflate.",
           "Peak RSS: of the case's own child process (os.wait4 ru_maxrss); for batches, the "
           "largest single process (batch parent or one worker), not their sum."]
    if meta.get("blas_threads") is not None:
        out.append(f"BLAS threads: OPENBLAS/OMP/MKL_NUM_THREADS = {meta['blas_threads']} in every "
                   "case process.")
    for m in meta.get("merged_from", []):
        out.append(f"Carried over from the run of {m['started']} (load average "
                   f"{m['loadavg_start'][0]:.1f} -> {m['loadavg_end'][0]:.1f}): "
                   f"{', '.join(m['cases']) or 'none'}; each ratio is of one run's numbers"
                   + (" (that run was interrupted)." if m.get("partial") else "."))
    if meta["quick"]:
        out.append("QUICK RUN: reduced sizes (not the paper's); the targets below are shown "
                   "for the machinery only.")
    out.append("")
    solver = [(n, r) for n, r in results.items() if r.get("kind") == "solver"]
    if solver:
        out.append("Solver vs closed form (seconds, min of repeats; ratios of minima)")
        rows = []
        for _n, r in solver:
            rows.append((r["task"], _f(r["closed_form"]["min_s"]), _f(r["cold"]["min_s"]),
                         _f(r["warm"]["min_s"]), _f(r["solver_only_s"]),
                         f"{_f(r['ratio_cold'])} ({_f(r.get('ratio_cold_cpu'))})",
                         f"{_f(r['ratio_warm'])} ({_f(r.get('ratio_warm_cpu'))})",
                         _f(r["ratio_solver_only"]), _f(r["is_dpp"]), _mib(r)))
        out.append(table(("task", "closed form", "cvxpy cold", "cvxpy warm", "clarabel solve",
                          "cold/cf (cpu)", "warm/cf (cpu)", "solve/cf", "DPP", "peak MiB"),
                         rows))
        for _n, r in solver:
            agree = ", ".join(f"{k} = {v:.2g}" for k, v in r["agreement"].items())
            out.append(f"  {r['task']}: {r['unit']}; {r['size']}; agreement: {agree}")
            if "fit_wt" in r:
                fw = r["fit_wt"]
                out.append(f"    whole outer search fit_wt: closed form "
                           f"{fw['closed_form']['seconds']:.3g} s, cvxpy "
                           f"{fw['cvxpy']['seconds']:.3g} s (ratio {fw['ratio']:.3g})")
            if "design_s" in r:
                ds = r["design_s"]
                out.append(f"    identification {r['identification_s']:.3g} s (common); "
                           f"closed form with cached QR {r['closed_form_qr_cached']['min_s']:.3g}"
                           f" s; whole design without evaluation: closed form "
                           f"{ds['closed_form']['seconds']:.3g} s, cvxpy "
                           f"{ds['cvxpy']['seconds']:.3g} s")
            for key in ("notes",):
                for note in r.get(key, []):
                    out.append(f"    note: {note}")
    out += [f"  {n}: {e}" for n, e in _error_rows(results, "solver_")]
    methods = [(n, r) for n, r in results.items() if r.get("kind") == "methods"]
    if methods:
        out.append("Every method end to end, synthesize(evaluate=False) (tasks without a "
                   "dedicated solver case)")
        rows = []
        for _n, r in methods:
            for m, t in r["methods"].items():
                rows.append((r["task"], m, _f(t.get("min_s")), t.get("status", "-"),
                             _f(t.get("objective")), t.get("error", "")[:60]))
        out.append(table(("task", "method", "seconds", "status", "objective", "error"), rows))
    out += [f"  {n}: {e}" for n, e in _error_rows(results, "methods_")]
    batch = [(n, r) for n, r in results.items() if r.get("kind") == "batch"]
    if batch:
        out += ["", "synth batch (wall seconds of the whole command, start-up included)"]
        rows = []
        for n, r in batch:
            base = results.get(n.rsplit("_w", 1)[0] + "_w1", {})
            speed = (base["total_s"] / r["total_s"] if r["workers"] != 1 and "total_s" in base
                     else None)
            rows.append((n, r["items"], r["workers"], _f(r["total_s"]), _f(r["per_item_s"]),
                         _f(r.get("cpu_s")), f"{r['optimal_and_certified']}/{r['stored']}",
                         _f(speed), _mib(r)))
        out.append(table(("case", "items", "workers", "total s", "per item s", "cpu s",
                          "ok/stored", "speed-up vs w1", "peak MiB"), rows))
        seen = set()
        for n, r in batch:
            if r["sweep"] not in seen:
                seen.add(r["sweep"])
                out.append(f"  {n.rsplit('_w', 1)[0]}: {r['sweep']}")
            if r.get("scans"):
                out.append(f"    {n}: {r['scans']} scans in {r['total_s']:.3g} s, "
                           f"{r['per_scan_s']:.3g} s per scan")
            if r.get("extrapolated_from"):
                out.append(f"    {n}: {r.get('target_items', 1000)} items extrapolated "
                           f"linearly: {r['total_for_target_s']:.3g} s")
            for note in r.get("notes", []):
                out.append(f"    note: {note}")
    blas = [(n, r) for n, r in results.items() if r.get("kind") == "batch_blas"]
    if blas:
        out += ["", "synth batch with one BLAS thread per worker (default) and with the "
                    "environment's (--blas-threads 0), back to back"]
        rows = [(n, r["items"], r["workers"], _f(r["pinned"]["total_s"]),
                 _f(r["environment"]["total_s"]), _f(r["ratio_environment_over_pinned"]),
                 _f(r["pinned"].get("cpu_s")), _f(r["environment"].get("cpu_s")),
                 r.get("blas_environment") or "library default")
                for n, r in blas]
        out.append(table(("case", "items", "workers", "1 thread s", "environment s",
                          "ratio", "cpu s (1)", "cpu s (env)", "environment"), rows))
    out += [f"  {n}: {e}" for n, e in _error_rows(results, "batch_")]
    meas = results.get("measured_model_vs_data")
    if meas and "error" not in meas:
        out += ["", "Design + certificate from the noise-free FRD against the model (seconds, min "
                    "of repeats)"]
        rows = [(t, _f(r["model"]["min_s"]), _f(r["data"]["min_s"]), _f(r["ratio"]),
                 _f(r.get("fit_s")), _f(r.get("ratio_without_fit")),
                 _f(r.get("ratio_pinned_fit")), _f(r["agree_1pct"]))
                for t, r in meas.items() if isinstance(r, dict) and "model" in r]
        out.append(table(("task", "model s", "data s", "ratio", "fit s", "ratio w/o fit",
                          "ratio fit pinned", "agree"), rows))
        out.append("  fit pinned: [plant.fit] order and delay set to what the search found "
                   "(no search); the target is the ratio with the search")
    sims = [(n, r) for n, r in results.items() if r.get("kind") == "simulation"]
    if sims:
        out += ["", "Simulation throughput (synth.harness.simulate, warm: after numba compile)"]
        rows = [(n, r["path"], r["samples"], _f(r["samples_per_s"]),
                 _f(r.get("samples_per_cpu_s")), _f(r["timing"]["min_s"]), _f(r["finite"]),
                 _mib(r)) for n, r in sims]
        out.append(table(("case", "path", "samples", "samples/s (wall)", "per cpu s",
                          "seconds", "finite", "peak MiB"), rows))
        seen = set()
        for _n, r in sims:
            if r["loop"] not in seen:
                seen.add(r["loop"])
                out.append(f"  {r['loop']}")
    out += [f"  {n}: {e}" for n, e in _error_rows(results, "sim_")]
    out += _export_section(results)
    base = results.get("baseline_imports")
    if base and "error" not in base:
        out += ["", f"Baseline: interpreter with every module imported: peak {_mib(base)} MiB, "
                    f"imports {base['import_s']:.2f} s"]
    out += ["", "Speed and memory targets"]
    out.append(table(("target", "result"), [(t["target"], t["text"]) for t in run["targets"]]))
    return "\n".join(out)
