"""Running many problem files: :func:`run_batch` (``synth batch``) and its parts.

Modules
-------
run
    :func:`run_batch`: skip what is stored, share designs, run the items, write the files.
report
    :class:`ItemResult`, :class:`BatchReport` (counts, exit code, summary), the
    :class:`Progress` protocol, :class:`BatchInterrupted`.
item
    :func:`~synth.batch.item.design_one`, the one item function every executor runs;
    :class:`ItemKind`; the stored-result and design-digest look-ups.
executors
    In this process, a pool of spawned processes with pinned BLAS threads
    (:func:`blas_environment`), a Dask cluster (the optional ``dask`` extra).
warm
    What a worker imports and compiles before its first item (:func:`~.warm.warm_imports`),
    and the Dask worker plugin that runs it.
progress
    The progress bar of ``synth batch``.
files
    :func:`find_problem_files`, :func:`write_atomic`, :func:`remove_stale_temporaries`.
table
    The summary rows and table that ``synth design`` and ``synth batch`` print.
"""

from .executors import BLAS_THREADS_ENV, BLAS_VARS, SchedulerError, blas_environment
from .files import TMP_TAG_ENV, find_problem_files, remove_stale_temporaries, write_atomic
from .item import ItemKind
from .report import (
    EXIT_BAD_INPUT,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_NOT_CERTIFIED,
    EXIT_OK,
    BatchInterrupted,
    BatchReport,
    ItemResult,
    Progress,
)
from .run import run_batch
from .table import design_warnings, format_table, format_value, is_certified, summary_row

__all__ = ["BLAS_THREADS_ENV", "BLAS_VARS", "EXIT_BAD_INPUT", "EXIT_INTERNAL",
           "EXIT_INTERRUPTED",
           "EXIT_NOT_CERTIFIED", "EXIT_OK", "TMP_TAG_ENV", "BatchInterrupted", "BatchReport",
           "ItemKind", "ItemResult", "Progress", "SchedulerError", "blas_environment",
           "find_problem_files", "format_table", "format_value", "is_certified",
           "remove_stale_temporaries", "run_batch", "summary_row", "write_atomic",
           "design_warnings"]
