"""Reproducibility check: the same certified answer under every numerical environment.

A certificate is only worth what another machine makes of it.  This package redesigns problem
files (``synth batch DIR --out OUT --force``, in a subprocess per environment) under the
numerical environments one machine offers -- OpenBLAS's kernels (``OPENBLAS_CORETYPE``), one
and two BLAS threads, numpy's SIMD paths disabled (``NPY_DISABLE_CPU_FEATURES``) -- and
compares, across the environments and against the published record (the README's generated
tables):

* each problem's ``status`` and whether its certificate passed (exactly);
* its ``objective`` and every certificate check's ``value`` and ``margin`` (and ``passed``),
  to a relative tolerance (:data:`RTOL`; :data:`WIDER` lists the numbers allowed more, each
  with its reason);
* every number the README's generated tables print (:func:`synth.report.render_table`,
  :func:`synth.report.render_certificates`), each to its printed digits
  (:func:`printed_agree`).

It prints a table of the disagreements and exits 1 on any.  For information it also reports,
per problem, the largest relative deviation anywhere in its JSON (clocks ignored), to find
the step that amplifies rounding.  Run by hand (``make repro``, ~20-40 min)::

    python -m synth.repro                       # every environment, every shipped problem
    python -m synth.repro --only fractional_rc mrc_lowpass --envs default threads-2 \\
        --no-evaluate                           # a quick form
    python -m synth.repro --list-envs

It lives in the package, not in a script beside it, because a design's certificate claims
what any machine will compute: an engineer with their own problem files (``--problems``)
can check that claim on their own machine, and the test suite's short form
(tests/test_repro.py) imports it.  The ``default`` environment is the one inherited:
variables such as ``OPENBLAS_CORETYPE`` or ``OPENBLAS_L2_SIZE`` that a machine sets for a
reason are kept, never unset; only the ``openblas-*`` environments set ``OPENBLAS_CORETYPE``.

Modules
-------
* :mod:`.environments` -- :class:`Env`, :func:`environments`, :func:`probe`;
* :mod:`.runs` -- :func:`run_env` (``synth batch --force`` under one environment);
* :mod:`.designs` -- :data:`RTOL`, :data:`WIDER`, :class:`Disagreement`,
  :func:`compare_designs`;
* :mod:`.printed` -- the README's generated tables: :func:`printed_numbers`,
  :func:`record_numbers`, :func:`compare_printed`, :func:`printed_agree`;
* :mod:`.deviation` -- :func:`largest_deviation` (information);
* :mod:`.check` -- :class:`Report`, :func:`check`;
* :mod:`.text` -- :func:`format_report`;
* :mod:`.cli` -- :func:`main` (``python -m synth.repro``).
"""

from .check import Report, check
from .cli import main
from .designs import RTOL, WIDER, Disagreement, compare_designs, quantities
from .deviation import largest_deviation
from .environments import SHORT_ENVS, Env, environments, numpy_dispatched, probe
from .printed import compare_printed, printed_agree, printed_numbers, record_numbers
from .runs import run_env
from .text import format_report

__all__ = ["RTOL", "WIDER", "Env", "Disagreement", "Report", "environments", "run_env",
           "compare_designs", "printed_numbers", "record_numbers", "compare_printed",
           "printed_agree", "largest_deviation", "check", "format_report", "main", "SHORT_ENVS",
           "numpy_dispatched", "probe", "quantities"]
