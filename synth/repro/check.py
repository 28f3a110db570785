"""The whole check: redesign under each environment, compare with the reference and the record."""

from __future__ import annotations

import time
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from .designs import RTOL, Disagreement, compare_designs, designed
from .deviation import largest_deviation
from .environments import Env, probe
from .printed import compare_printed, printed_numbers, record_numbers, record_required
from .runs import run_env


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
    results, probes, seconds = _run_all(problems, envs, work_dir, evaluate=evaluate,
                                        workers=workers, parallel=parallel, progress=progress)
    ref_name = envs[0].name
    ref = results[ref_name]
    others = {e.name: results[e.name] for e in envs[1:]}
    others.update({name: {s: d for s, d in designs.items() if s in stems}
                   for name, designs in (references or {}).items()})
    out = _compare_all(ref_name, ref, others, stems, rtol=rtol, record=record)
    deviations = _deviations(ref, others, stems)
    return Report(list(envs), results, out, deviations, probes, seconds, rtol, evaluate)


def _run_all(problems: list[Path], envs: list[Env], work_dir: Path, *, evaluate: bool,
             workers: int | None, parallel: int, progress) -> tuple[dict, dict, dict]:
    """Each environment's designs, probe and seconds, ``parallel`` environments at once."""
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
    return {e.name: results[e.name] for e in envs}, probes, seconds


def _compare_all(ref_name: str, ref: dict[str, dict], others: dict[str, dict[str, dict]],
                 stems: list[str], *, rtol: float, record: str | None) -> list[Disagreement]:
    """The disagreements of every other source, and of the record, with the reference."""
    ref_printed = printed_numbers(ref)
    out: list[Disagreement] = []
    for name, designs in others.items():
        out += compare_designs(ref_name, ref, name, designs, rtol=rtol, problems=stems)
        # every certificate cell; the paper-vs-synth cells both render (a side designed
        # without evaluation renders none of the rows that read it)
        mine = printed_numbers(designs)
        both = {k for k in mine if k in ref_printed or k[0] == "certificates"}
        both |= {k for k in ref_printed if k in mine or k[0] == "certificates"}
        undesigned = {s for s in stems if not (designed(ref[s]) and designed(designs.get(s)))}
        out += compare_printed(ref_name, {k: v for k, v in ref_printed.items() if k in both},
                               name, {k: v for k, v in mine.items() if k in both},
                               undesigned=undesigned)
    if record is not None:
        rec = record_numbers(record)
        need = record_required(rec, ref, stems) | (rec.keys() & ref_printed.keys())
        out += compare_printed(ref_name, ref_printed, "README",
                               {k: v for k, v in rec.items() if k in need},
                               undesigned={s for s in stems if not designed(ref[s])})
    return out


def _deviations(ref: dict[str, dict], others: dict[str, dict[str, dict]], stems: list[str]
                ) -> dict[str, dict[str, tuple[float, str, str]]]:
    """Per problem, the largest deviation of values and of locations from the reference, and
    the source it is in."""
    deviations: dict[str, dict[str, tuple[float, str, str]]] = {}
    for stem in stems:
        best = {"value": (0.0, "-", "-"), "location": (0.0, "-", "-")}
        for name, designs in others.items():
            if stem in designs and "certificate" in designs[stem] and "certificate" in ref[stem]:
                for kind, (rel, path) in largest_deviation(ref[stem], designs[stem]).items():
                    if rel > best[kind][0]:
                        best[kind] = (rel, path, name)
        deviations[stem] = best
    return deviations
