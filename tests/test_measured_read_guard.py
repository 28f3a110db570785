"""A measured CSV file too large to parse within the memory limit is refused before parsing.

The CSV parse (synth.measured.csvfile) holds every line and field as a Python object: about
160 bytes a field (:data:`~synth.measured.csvfile.PARSE_BYTES_PER_FIELD`), some 15 to 25 bytes
a byte of the file.  Before the fix a 5-million-line file exceeded ``--max-memory-gb 1`` just
being read, before the task's own size guards (synth.problem.guards) ran.  Now
``read_csv`` counts the file's lines and fields in its bytes and stops, when the estimate is
above the limit (``SYNTH_MAX_MEMORY_GB``), with a one-line ProblemError: exit 2 from
``synth design``, the peak memory of the run far below the limit.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from synth.errors import ProblemError
from synth.measured import read_frd
from synth.measured.csvfile import parse_estimate, read_csv
from synth.problem.guards import ENV

ROOT = Path(__file__).resolve().parents[1]
LINES = 2_000_000
LIMIT_GB = 0.5

#: Runs ``synth design`` as its only child and prints the child's exit code, peak RSS (kB,
#: Linux ``ru_maxrss``) and stderr: the measurement sees that one process alone.
MEASURE = textwrap.dedent("""
    import resource, subprocess, sys
    r = subprocess.run([sys.executable, "-m", "synth.cli", "design", sys.argv[1]],
                       capture_output=True, text=True)
    print(r.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
    print(r.stderr, end="")
""")


def _big_problem(tmp_path: Path) -> Path:
    """problems/mrc_lowpass_measured.toml with a measurement of LINES rows (~44 MB)."""
    csv = tmp_path / "big.csv"
    csv.write_bytes(b"f_hz,re,im,std\n" + b"1000.0,0.5,-0.25,0.01\n" * LINES)
    text = (ROOT / "problems" / "mrc_lowpass_measured.toml").read_text()
    line = 'file = "data/seed001_measured.csv"'
    assert line in text
    toml = tmp_path / "big.toml"
    toml.write_text(text.replace(line, 'file = "big.csv"'))
    return toml


def test_big_csv_is_refused_before_parsing(tmp_path):
    toml = _big_problem(tmp_path)
    env = {**os.environ, ENV: str(LIMIT_GB), "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-c", MEASURE, str(toml)], capture_output=True,
                       text=True, timeout=120, env=env, cwd=tmp_path, check=True)
    head, *err = r.stdout.splitlines()
    code, rss_kb = map(int, head.split())
    assert code == 2, r.stdout
    assert len(err) == 1, err                       # one line
    msg = err[0]
    # the file, its line count (header included), the estimate and the limit:
    # 160 B x (3 commas + 1) x 2e6 fields + 2 B x 44 MB = 1.37 GB
    assert "big.csv" in msg and f"{LINES + 1} lines" in msg, msg
    assert "about 1.37 GB (estimate), above the limit of 0.5 GB" in msg, msg
    assert "plant.measured.file" in msg, msg
    # the run's peak memory: the interpreter, its imports and the file's bytes, not a parse
    assert rss_kb * 1024 < LIMIT_GB * 1e9, rss_kb


def _rows(n: int) -> bytes:
    rng = np.random.default_rng(1)
    f = np.linspace(0.0, 5e3, n).tolist()
    re_, im = rng.standard_normal(n).tolist(), rng.standard_normal(n).tolist()
    body = "".join(f"{a!r},{b!r},{c!r}\n" for a, b, c in zip(f, re_, im, strict=True))
    return ("f_hz,re,im\n" + body).encode()


def test_estimate_is_the_parse_peak_within_a_quarter():
    """The constants against the parser itself: tracemalloc's peak of read_csv on 50 000 rows
    of 17-digit numbers (measured 1.09 x below the estimate when the constants were set)."""
    data = _rows(50_000)
    tracemalloc.start()
    try:
        read_csv("x.csv", data, [("f_hz", "re", "im")])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    lines, estimate = parse_estimate(data)
    assert lines == 50_001
    assert 0.8 <= estimate / peak <= 1.25, (estimate, peak)


def test_limit_is_read_at_each_call_and_zero_disables_it(monkeypatch):
    data = _rows(2000)        # about 1.1 MB to parse
    monkeypatch.setenv(ENV, "0.001")
    with pytest.raises(ProblemError, match=r"^stage\.csv: 2001 lines \(.* MB\): parsing them "
                                           r"needs about 0\.00\d+ GB \(estimate\), above the "
                                           r"limit of 0\.001 GB"):
        read_frd("stage.csv", fs_hz=1e4, data=data)
    monkeypatch.setenv(ENV, "0")
    assert read_frd("stage.csv", fs_hz=1e4, data=data).H.size == 2000
