"""The numerical environments one machine offers, and what each one runs.

OpenBLAS's kernels (``OPENBLAS_CORETYPE``), one and two BLAS threads, numpy's SIMD paths
disabled (``NPY_DISABLE_CPU_FEATURES``).  The ``default`` environment is the one inherited:
variables such as ``OPENBLAS_CORETYPE`` or ``OPENBLAS_L2_SIZE`` that a machine sets for a
reason are kept, never unset; only the ``openblas-*`` environments set ``OPENBLAS_CORETYPE``.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

#: The thread-count variables the BLAS / OpenMP runtimes read (:data:`synth.batch.BLAS_VARS`).
BLAS_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
             "BLIS_NUM_THREADS", "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")
#: OpenBLAS kernels and the /proc/cpuinfo flags each needs (SSE3 is ``pni`` there).
CORETYPES = {"Prescott": {"pni"}, "Sandybridge": {"avx"}, "Haswell": {"avx2", "fma"},
             "Zen": {"avx2", "fma"}, "SkylakeX": {"avx512f"}}
#: The environments of the test suite's short form: none sets ``OPENBLAS_CORETYPE``.
SHORT_ENVS = ("default", "threads-2", "numpy-baseline")


@dataclass(frozen=True)
class Env:
    """One numerical environment: variables set in the child process, and its BLAS threads.

    Examples
    --------
    >>> env = Env("numpy-baseline", {"NPY_DISABLE_CPU_FEATURES": "X86_V3"})
    >>> child = env.child_environment({"PATH": "/bin", "OPENBLAS_CORETYPE": "Haswell"})
    >>> child["NPY_DISABLE_CPU_FEATURES"], child["OPENBLAS_NUM_THREADS"]
    ('X86_V3', '1')
    >>> child["OPENBLAS_CORETYPE"]        # what the machine set is kept
    'Haswell'
    """

    name: str
    variables: Mapping[str, str] = field(default_factory=dict)
    threads: int = 1

    def child_environment(self, base: Mapping[str, str] | None = None) -> dict[str, str]:
        """``base`` (default ``os.environ``) with :attr:`variables` and the thread counts set."""
        env = dict(os.environ if base is None else base)
        env.update({v: str(self.threads) for v in BLAS_VARS})
        env.update(self.variables)
        return env

    def describe(self) -> str:
        """The variables it sets beyond the inherited environment."""
        own = dict(self.variables)
        return " ".join(f"{k}={v}" for k, v in own.items()) or "(inherited)"


def cpu_flags(cpuinfo: Path = Path("/proc/cpuinfo")) -> set[str]:
    """The CPU's feature flags (empty when ``cpuinfo`` cannot be read)."""
    try:
        text = cpuinfo.read_text()
    except OSError:
        return set()
    m = re.search(r"^flags\s*:(.*)$", text, re.M)
    return set(m.group(1).split()) if m else set()


def numpy_dispatched() -> list[str]:
    """numpy's dispatched (non-baseline) SIMD features this CPU has: what
    ``NPY_DISABLE_CPU_FEATURES`` can disable (numpy 2.4: ``X86_V3``; numpy 1.26: ``AVX2``,
    ``FMA3``, ...).  numpy refuses to disable a baseline feature."""
    try:
        from numpy._core import _multiarray_umath as mu
    except ImportError:  # numpy < 2
        from numpy.core import _multiarray_umath as mu
    return [f for f in mu.__cpu_dispatch__ if mu.__cpu_features__.get(f)]


def environments(flags: set[str] | None = None, simd: list[str] | None = None) -> list[Env]:
    """The environments this machine offers: ``default`` (1 BLAS thread, as inherited),
    ``threads-2``, ``openblas-<kernel>`` for each kernel of :data:`CORETYPES` the CPU
    supports, ``numpy-baseline`` (numpy's dispatched SIMD features disabled).

    Examples
    --------
    >>> [e.name for e in environments({"pni", "avx", "avx2", "fma"}, ["X86_V3"])]
    ['default', 'threads-2', 'openblas-Prescott', 'openblas-Sandybridge', 'openblas-Haswell', \
'openblas-Zen', 'numpy-baseline']
    """
    flags = cpu_flags() if flags is None else flags
    simd = numpy_dispatched() if simd is None else simd
    out = [Env("default"), Env("threads-2", threads=2)]
    out += [Env(f"openblas-{k}", {"OPENBLAS_CORETYPE": k}) for k, need in CORETYPES.items()
            if need <= flags]
    if simd:
        out.append(Env("numpy-baseline", {"NPY_DISABLE_CPU_FEATURES": ",".join(simd)}))
    return out


_PROBE = """
import json, numpy
try:
    from numpy._core import _multiarray_umath as mu
except ImportError:
    from numpy.core import _multiarray_umath as mu
out = {"simd": [f for f in mu.__cpu_dispatch__ if mu.__cpu_features__.get(f)]}
try:
    import scipy.linalg  # noqa: F401 -- its own OpenBLAS
    from threadpoolctl import threadpool_info
    out["blas"] = sorted({(i.get("architecture") or "?", i["num_threads"])
                          for i in threadpool_info() if i["user_api"] == "blas"})
except ImportError:
    out["blas"] = []
print(json.dumps(out))
"""


def probe(env: Env) -> dict:
    """What ``env`` runs: the BLAS kernels and threads (threadpoolctl), numpy's SIMD paths.

    Raises
    ------
    RuntimeError
        The environment does not start Python (numpy refuses a value of
        ``NPY_DISABLE_CPU_FEATURES``: an ``ImportWarning`` made an error here).
    """
    r = subprocess.run([sys.executable, "-W", "error::ImportWarning", "-c", _PROBE],
                       env=env.child_environment(), capture_output=True, text=True, timeout=120)
    if r.returncode != 0:
        raise RuntimeError(f"environment {env.name} ({env.describe()}) does not start: "
                           f"{r.stderr.strip().splitlines()[-1] if r.stderr.strip() else r}")
    return json.loads(r.stdout)

