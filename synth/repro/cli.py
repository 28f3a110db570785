"""Reproducibility check: the same certified answer under every numerical environment.

The command line of :mod:`synth.repro` (``python -m synth.repro``, ``make repro``).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from .check import check
from .designs import RTOL
from .environments import environments
from .text import format_report

ROOT = Path(__file__).resolve().parents[2]
EXIT_OK, EXIT_DISAGREE, EXIT_BAD_INPUT = 0, 1, 2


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

