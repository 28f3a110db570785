"""A worker's start: every module a batch item imports on first use, imported once.

A Dask worker runs items on the threads of one process.  An import done inside a function
(``from scipy import signal``, a task package found by :func:`~synth.tasks.get_task`) can then
run in two threads at once, and the second may meet the module half initialised: ``sys.modules``
holds it from the moment its import starts (``partially initialized module 'scipy.signal' has
no attribute 'dlti'``).  :func:`warm_imports` does every such import, and compiles the numba
kernels, before the worker receives an item: :class:`WarmWorker`, the Dask worker plugin
:class:`~synth.batch.executors.Dask` registers, calls it when each worker starts (and when it
joins later).  The lists below are the one place that names what a worker needs.
"""

from __future__ import annotations

import asyncio
import importlib
import pkgutil
import sys
from functools import cache

# and WarmWorker, which needs dask.distributed
__all__ = ["MODULES", "OPTIONAL_MODULES", "SYNTH_PACKAGES", "prepare_worker", "warm_imports",
           "warm_kernels"]

#: Modules outside synth the items import on first use (``import synth.cli`` loads none of
#: scipy.signal, scipy.ndimage, scipy.io, python-control, matplotlib), with the two codecs
#: the measured-data readers look up (a CSV file's ``utf-8-sig``, a zip archive's ``cp437``).
MODULES = ("numpy", "scipy.linalg", "scipy.optimize", "scipy.sparse", "scipy.special",
           "scipy.signal", "scipy.ndimage", "scipy.interpolate", "scipy.integrate",
           "scipy.stats", "scipy.io", "control", "cvxpy", "clarabel", "numba", "matplotlib",
           "matplotlib.pyplot", "encodings.utf_8_sig", "encodings.cp437")
#: Imported when installed: the dask extra's BLAS limiter, cvxpy's canonicalisation back end
#: (loaded by its first solve).
OPTIONAL_MODULES = ("threadpoolctl", "cvxpy.cvxcore.python.cppbackend")
#: synth's packages below the command line, every module of each imported; the task
#: packages (built-in and on ``SYNTH_TASK_PATH``) come from the task registry.
SYNTH_PACKAGES = ("synth.errors", "synth.result", "synth.factored", "synth.lti", "synth.plotting",
                  "synth.measured", "synth.plant", "synth.problem", "synth.solve",
                  "synth.filters", "synth.harness", "synth.certify", "synth.tasks",
                  "synth.synthesize", "synth.batch", "synth.export")


def _with_submodules(name: str) -> list[str]:
    """``name`` and, for a package, every module under it, imported; their names."""
    mod = importlib.import_module(name)
    names = [name]
    for info in pkgutil.walk_packages(getattr(mod, "__path__", []), prefix=f"{name}."):
        importlib.import_module(info.name)
        names.append(info.name)
    return names


def warm_imports() -> list[str]:
    """Import every module a batch item may import on first use; the names imported.

    Matplotlib is switched to its headless ``Agg`` back end first (as each item does).

    Returns
    -------
    list of str
        The modules imported (those of :data:`OPTIONAL_MODULES` only when installed).

    Examples
    --------
    >>> names = warm_imports()
    >>> {"scipy.signal", "synth.harness.statespace", "synth.tasks.vfd.design"} <= set(names)
    True
    >>> import sys
    >>> all(n in sys.modules for n in names)
    True
    """
    import matplotlib

    matplotlib.use("Agg")
    names = [importlib.import_module(m).__name__ for m in MODULES]
    for m in OPTIONAL_MODULES:
        try:
            importlib.import_module(m)
        except ImportError:
            continue
        names.append(m)
    for p in SYNTH_PACKAGES:
        names += _with_submodules(p)
    from ..tasks import available_tasks, get_task

    for task in available_tasks():
        package = sys.modules[get_task(task).__module__].__name__
        names += [n for n in _with_submodules(package) if n not in names]
    return names


def warm_kernels() -> None:
    """Compile (or load from numba's cache) the simulation and hysteresis kernels, as a
    first simulation would.

    Examples
    --------
    >>> from synth.harness.simulate import _kernel
    >>> warm_kernels()
    >>> len(_kernel.signatures)      # the one signature every simulation uses
    1
    """
    import numpy as np

    from ..harness import PluginLoop, pi_state_space, simulate
    from ..harness.hysteresis import ColemanHodgdon

    hysteresis = ColemanHodgdon(alpha=2.0, b=0.7)
    loop = PluginLoop(([0.5], [1.0, -0.5]), pi_state_space(0.1, 6000.0, 50e3))
    simulate(loop, np.ones(4), hysteresis=hysteresis)
    hysteresis.apply(np.zeros(2))


def prepare_worker(blas_threads: int = 0) -> list[str]:
    """Ready this process to run batch items, on any number of threads; the modules imported.

    The compiled problems an item re-uses (:mod:`synth.solve.cache`) are kept per thread,
    so the threads of a worker never share one and nothing depends on their number.
    ``blas_threads`` > 0 limits the BLAS libraries of the process (threadpoolctl, when
    installed); then :func:`warm_imports` and :func:`warm_kernels`.

    Parameters
    ----------
    blas_threads : int
        BLAS threads of the process; 0 leaves them.

    Returns
    -------
    list of str
        :func:`warm_imports`'s names.

    Examples
    --------
    >>> "scipy.signal" in prepare_worker()
    True
    """
    if blas_threads:
        try:
            from threadpoolctl import threadpool_limits
        except ImportError:
            pass
        else:
            import scipy.linalg  # noqa: F401 -- load the BLAS / OpenMP libraries to limit

            threadpool_limits(limits=blas_threads)
    names = warm_imports()
    warm_kernels()
    return names


@cache
def _plugin_class() -> type:
    """:class:`WarmWorker`, made on first use: its base class is dask.distributed's."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class WarmWorker(WorkerPlugin):
        """Runs :func:`prepare_worker` when a Dask worker starts or the plugin is registered.

        Parameters
        ----------
        blas_threads : int
            BLAS threads of each worker process; 0 leaves them.
        """

        name = "synth-batch-warm"

        def __init__(self, blas_threads: int = 0):
            self.blas_threads = blas_threads

        async def setup(self, worker) -> None:
            # off the worker's event loop, so it keeps answering the scheduler; a worker
            # receives no task before its plugins are set up
            await asyncio.to_thread(prepare_worker, self.blas_threads)

    WarmWorker.__module__, WarmWorker.__qualname__ = __name__, "WarmWorker"
    return WarmWorker


def __getattr__(name: str):
    # WarmWorker needs dask.distributed (the optional extra): made when first asked for,
    # so importing this module does not import distributed, and pickles find it by name
    if name == "WarmWorker":
        cls = globals()["WarmWorker"] = _plugin_class()
        return cls
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
