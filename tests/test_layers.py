"""The layout of synth, read from its import graph and its sources (docs/architecture.md).

* no task package imports another task's package (shared filters live in synth.filters);
* the layers below the tasks never import a task, the command line, the batch, the exports
  or the README generator (the problem loader's task registry excepted);
* no circle among the module-level imports;
* no module over ``MAX_LINES`` lines, no function over ``MAX_FUNCTION_LINES`` lines (numba
  kernels excepted: a kernel is one loop the compiler sees whole).
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SYNTH = ROOT / "synth"

#: Limits of the layout (docs/architecture.md).
MAX_LINES = 450
MAX_FUNCTION_LINES = 80

#: Packages and modules below the tasks, and what none of them may import.
LOWER = ("synth.errors", "synth.result", "synth.factored", "synth.lti", "synth.plotting",
         "synth.measured", "synth.plant", "synth.filters", "synth.harness", "synth.certify",
         "synth.solve", "synth.problem")
UPPER = ("synth.tasks", "synth.cli", "synth.batch", "synth.export", "synth.report",
         "synth.repro", "synth.synthesize")
#: The one upward arrow: loading a problem file asks the task registry for its parser.
REGISTRY = {("synth.problem.load", "synth.tasks")}


def _module(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


@cache
def _modules() -> dict[str, Path]:
    return {_module(p): p for p in sorted(SYNTH.rglob("*.py"))}


def _imports(path: Path, *, top_level_only: bool) -> list[tuple[str, int]]:
    """``(absolute module, line)`` of each ``synth`` import in ``path``."""
    mod = _module(path)
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    tree = ast.parse(path.read_text())
    nodes = tree.body if top_level_only else list(ast.walk(tree))
    out = []
    for node in nodes:
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            names = [f"{target}.{a.name}" for a in node.names]
            subs = [n for n in names if n in _modules()]
            out += [(t, node.lineno) for t in (subs or [target]) if t.startswith("synth")]
        elif isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names if a.name.startswith("synth")]
    return out


def _task_of(mod: str) -> str | None:
    """The task package ``mod`` belongs to (``synth.tasks.contract``/``runner``: none)."""
    parts = mod.split(".")
    if len(parts) >= 3 and parts[:2] == ["synth", "tasks"] \
            and (SYNTH / "tasks" / parts[2]).is_dir():
        return parts[2]
    return None


def _under(mod: str, roots) -> str | None:
    return next((r for r in roots if mod == r or mod.startswith(r + ".")), None)


def test_tasks_never_import_each_other():
    found = []
    for mod, path in _modules().items():
        own = _task_of(mod)
        if own is None:
            continue
        for target, line in _imports(path, top_level_only=False):
            other = _task_of(target)
            if other is not None and other != own:
                found.append(f"{path.relative_to(ROOT)}:{line} imports {target}")
    assert not found, "\n".join(found)


def test_lower_layers_never_import_upper_ones():
    found = []
    for mod, path in _modules().items():
        if _under(mod, LOWER) is None:
            continue
        for target, line in _imports(path, top_level_only=False):
            up = _under(target, UPPER)
            if up is not None and (mod, up) not in REGISTRY:
                found.append(f"{path.relative_to(ROOT)}:{line} imports {target}")
    assert not found, "\n".join(found)


def test_no_import_circle():
    graph = {m: {t for t, _ in _imports(p, top_level_only=True) if t in _modules()}
             for m, p in _modules().items()}
    # Tarjan's strongly connected components; a component of two or more is a circle
    index, low, stack, on, circles = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                circles.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    assert not circles, circles


def _is_kernel(fn: ast.FunctionDef) -> bool:
    names = {ast.unparse(d.func if isinstance(d, ast.Call) else d) for d in fn.decorator_list}
    return bool(names & {"njit", "numba.njit", "jit", "numba.jit"})


@pytest.mark.parametrize("path", sorted(SYNTH.rglob("*.py")), ids=lambda p: str(
    p.relative_to(ROOT)))
def test_small_modules_and_functions(path):
    text = path.read_text()
    assert len(text.splitlines()) <= MAX_LINES
    long = [f"{n.name} ({n.end_lineno - n.lineno + 1} lines)"
            for n in ast.walk(ast.parse(text))
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef) and not _is_kernel(n)
            and n.end_lineno - n.lineno + 1 > MAX_FUNCTION_LINES]
    assert not long, long


def test_architecture_names_every_subpackage():
    """docs/architecture.md, the module map, names every package and top-level module."""
    text = (ROOT / "docs" / "architecture.md").read_text()
    names = [_module(p) for p in sorted(SYNTH.glob("*/__init__.py"))]
    names += [_module(p) for p in sorted(SYNTH.glob("*.py"))
              if not p.name.startswith("_") and p.name != "__main__.py"]
    missing = [n for n in names if f"`{n}`" not in text]
    assert not missing, missing


@pytest.mark.parametrize("init", sorted(SYNTH.rglob("__init__.py")), ids=lambda p: str(
    p.parent.relative_to(ROOT)))
def test_no_submodule_shadows_a_name_its_package_exports(init):
    """Importing ``pkg.x`` for the first time sets the attribute ``pkg.x`` to the module: a
    package exporting a function ``x`` from elsewhere (``synth.harness.schedule`` from
    ``signals`` while ``harness/schedule.py`` existed) loses it once anything imports the
    submodule.  Safe only when ``__init__`` itself imports ``.x`` first (``from .simulate
    import simulate``)."""
    tree = ast.parse(init.read_text())
    own = {n.module for n in tree.body if isinstance(n, ast.ImportFrom) and n.level == 1}
    exported = {a.asname or a.name for n in tree.body if isinstance(n, ast.ImportFrom)
                for a in n.names}
    submodules = {p.stem for p in init.parent.glob("*.py")} | {
        p.parent.name for p in init.parent.glob("*/__init__.py")}
    clash = sorted(n for n in exported & submodules if n not in own)
    assert not clash, clash
