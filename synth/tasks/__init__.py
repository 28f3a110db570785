"""Design tasks, one module (or subpackage) each, discovered by name.

A task module ``synth.tasks.<name>`` defines:

``TASK``
    its name (equal to the module name);
``METHODS``
    the accepted ``method`` strings (``"cvxpy"`` first: the default);
``parse_spec(reader) -> spec``
    reads the task's sections of a problem file (see :class:`synth.reader.Reader`);
``design(problem, *, method, solver, solver_options, evaluate, **options) -> Design``
    the synthesis; unknown options raise ``TypeError``;
``certify(problem, values) -> Certificate``
    re-evaluates the certificate of stored design values (``synth check``);
``plot(design, **kwargs) -> Figure``
    the task's figures;
``export_tables(design_dict) -> (tables, metadata)``
    coefficient tables for ``synth export`` (``tables``: name -> 1-D or 2-D array;
    ``metadata``: e.g. ``fs_hz`` and delays, written as comments).
"""

from __future__ import annotations

import importlib
import pkgutil
from functools import cache
from types import ModuleType

__all__ = ["available_tasks", "get_task"]

_REQUIRED = ("TASK", "METHODS", "parse_spec", "design", "certify", "plot", "export_tables")


@cache
def available_tasks() -> tuple[str, ...]:
    """Names of the tasks present in this installation.

    Examples
    --------
    >>> isinstance(available_tasks(), tuple)
    True
    """
    names = (m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_"))
    return tuple(sorted(names))


def get_task(name: str) -> ModuleType:
    """Import and return the task module ``name``."""
    if name not in available_tasks():
        raise ValueError(f"task: expected one of {', '.join(available_tasks())}, got {name!r}")
    mod = importlib.import_module(f"{__name__}.{name}")
    missing = [a for a in _REQUIRED if not hasattr(mod, a)]
    if missing:  # a developer error, not a user one
        raise ImportError(f"task module {mod.__name__} lacks {', '.join(missing)}")
    return mod
