"""Design tasks, one package each, discovered by name.

A task is a subpackage ``synth.tasks.<name>`` satisfying the contract of
:mod:`synth.tasks.contract` (``TASK``, ``METHODS``, ``OPTIONS``, ``parse_spec``,
``setup``, ``design``, ``certificate``, ``evaluate``, ``plot``, ``export_tables``).
Packages outside synth are found too: every directory named in the environment
variable ``SYNTH_TASK_PATH`` (separated by :data:`os.pathsep`) is searched for task
packages, so a lab's own task needs no change to synth (docs/tasks/adding-a-task.md).
A task name must be unique across all places.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import pkgutil
import sys
from functools import cache
from pathlib import Path
from types import ModuleType

from .contract import REQUIRED

__all__ = ["available_tasks", "get_task", "TASK_PATH_VARIABLE"]

#: The environment variable naming extra directories of task packages.
TASK_PATH_VARIABLE = "SYNTH_TASK_PATH"


def _external_dirs() -> tuple[Path, ...]:
    raw = os.environ.get(TASK_PATH_VARIABLE, "")
    return tuple(Path(p) for p in raw.split(os.pathsep) if p)


@cache
def _locations(external: tuple[Path, ...]) -> dict[str, Path | None]:
    """``{name: directory}``; ``None`` for the packages inside synth.tasks."""
    found: dict[str, Path | None] = {m.name: None for m in pkgutil.iter_modules(__path__)
                                     if m.ispkg and not m.name.startswith("_")}
    for d in external:
        if not d.is_dir():
            raise ValueError(f"{TASK_PATH_VARIABLE}: expected directories, {str(d)!r} is not one")
        for m in pkgutil.iter_modules([str(d)]):
            if not m.ispkg or m.name.startswith("_"):
                continue
            if m.name in found:
                where = "synth.tasks" if found[m.name] is None else str(found[m.name])
                raise ValueError(f"{TASK_PATH_VARIABLE}: task {m.name!r} in {str(d)!r} is "
                                 f"already defined in {where}")
            found[m.name] = d
    return found


def available_tasks() -> tuple[str, ...]:
    """Names of the tasks present in this installation (and on ``SYNTH_TASK_PATH``).

    Examples
    --------
    >>> {"vfd", "mrc_lowpass", "fir_inverse", "continuous_rc", "compose"} <= set(available_tasks())
    True
    """
    return tuple(sorted(_locations(_external_dirs())))


def _import_external(name: str, directory: Path) -> ModuleType:
    qual = f"synth_task_{name}"
    if qual in sys.modules:
        return sys.modules[qual]
    init = directory / name / "__init__.py"
    spec = importlib.util.spec_from_file_location(
        qual, init, submodule_search_locations=[str(directory / name)])
    mod = importlib.util.module_from_spec(spec)
    sys.modules[qual] = mod
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        del sys.modules[qual]
        raise
    return mod


def get_task(name: str) -> ModuleType:
    """Import and return the task ``name``, checked against the task contract."""
    locations = _locations(_external_dirs())
    if name not in locations:
        raise ValueError(f"task: expected one of {', '.join(sorted(locations))}, got {name!r}")
    where = locations[name]
    mod = (importlib.import_module(f"{__name__}.{name}") if where is None
           else _import_external(name, where))
    missing = [a for a in REQUIRED if not hasattr(mod, a)]
    if missing:  # a developer error, not a user one
        raise ImportError(f"task module {mod.__name__} lacks {', '.join(missing)} "
                          "(synth.tasks.contract)")
    return mod
