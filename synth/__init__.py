"""synth: convex synthesis and certification of repetitive-control filters.

The flow is problem -> design -> certificate -> simulation::

    >>> import synth
    >>> sorted(synth.available_tasks()) == sorted(synth.available_tasks())
    True

See :func:`synthesize` for the entry point.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from .errors import ProblemError, SynthesisError
from .problem import Problem, load_problem
from .result import Certificate, Check, Design
from .synthesize import synthesize
from .tasks import available_tasks

try:
    __version__ = version("synth")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"

__all__ = [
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
