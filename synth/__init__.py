"""synth: convex synthesis and certification of repetitive-control filters.

The flow is problem -> design -> certificate -> simulation::

    >>> import synth
    >>> sorted(synth.available_tasks()) == sorted(synth.available_tasks())
    True

See :func:`synthesize` for the entry point.
"""

from __future__ import annotations

from ._version import __version__
from .errors import ProblemError, SynthesisError
from .problem import Problem, load_problem
from .result import Certificate, Check, Design
from .synthesize import synthesize
from .tasks import available_tasks

__all__ = [
    "__version__",
    "Certificate",
    "Check",
    "Design",
    "Problem",
    "ProblemError",
    "SynthesisError",
    "available_tasks",
    "load_problem",
    "synthesize",
]
