"""Design tasks, one package each, discovered by name.

A task is a subpackage ``synth.tasks.<name>`` whose ``__init__`` defines one subclass of
:class:`synth.tasks.contract.Task` (``NAME`` equal to the package's name);
:func:`get_task` returns its instance.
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
import threading
from functools import cache
from pathlib import Path
from types import ModuleType

from .contract import Task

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


#: Held while a task package outside synth is imported and while a task is instantiated:
#: the module is in ``sys.modules`` from the moment its import starts (its own imports of
#: submodules need it there), so without the lock a second thread would take the half
#: initialised module (re-entrant: a task package's import may ask for a task).
_LOCK = threading.RLock()


def _import_external(name: str, directory: Path) -> ModuleType:
    """The task package ``name`` of ``directory``, imported once (as ``synth_task_<name>``)."""
    qual = f"synth_task_{name}"
    with _LOCK:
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


def _task_class(mod: ModuleType, name: str) -> type[Task]:
    """The one :class:`Task` subclass ``mod`` defines, checked (a developer error otherwise)."""
    classes = [v for v in vars(mod).values() if isinstance(v, type) and issubclass(v, Task)
               and v.__module__ == mod.__name__]
    if len(classes) != 1:
        raise ImportError(f"task package {mod.__name__} defines {len(classes)} subclasses of "
                          "synth.tasks.contract.Task in its __init__, expected one")
    cls = classes[0]
    missing = [h for h in Task.REQUIRED if not cls.provides(h)]
    if missing or cls.NAME != name:
        raise ImportError(f"task class {mod.__name__}.{cls.__qualname__}: "
                          + (f"lacks {', '.join(missing)}" if missing else
                             f"NAME is {cls.NAME!r}, expected the package name {name!r}")
                          + " (synth.tasks.contract.Task)")
    return cls


_INSTANCES: dict[tuple[str, Path | None], Task] = {}


def _instance(name: str, where: Path | None) -> Task:
    """The one instance of the task ``name`` (found in ``where``, None: synth.tasks) of the
    process, made under :data:`_LOCK` by the first thread to ask."""
    key = (name, where)
    task = _INSTANCES.get(key)
    if task is not None:
        return task
    with _LOCK:
        if key not in _INSTANCES:
            mod = (importlib.import_module(f"{__name__}.{name}") if where is None
                   else _import_external(name, where))
            _INSTANCES[key] = _task_class(mod, name)()
        return _INSTANCES[key]


def get_task(name: str) -> Task:
    """The task ``name`` (its :class:`~synth.tasks.contract.Task` instance), checked.

    Parameters
    ----------
    name : str
        The task's name (its package's).

    Examples
    --------
    >>> get_task("vfd")  # doctest: +ELLIPSIS
    <task 'vfd' (synth.tasks.vfd...)>
    >>> get_task("simplex")
    Traceback (most recent call last):
    ...
    ValueError: task: expected one of compose, ..., got 'simplex'
    """
    locations = _locations(_external_dirs())
    if name not in locations:
        raise ValueError(f"task: expected one of {', '.join(sorted(locations))}, got {name!r}")
    return _instance(name, locations[name])
