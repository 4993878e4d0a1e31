"""Structure of the package: no import circle, no source file of 600 lines or more.

Imports are read from the source (``ast``), function-level (lazy) imports included: a lazy
import hides a circle from Python's import machinery, not from a reader.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "naogait"
MAX_LINES = 600


def module_name(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in SRC.rglob("*.py")}


def imports_of(name: str, path: Path, known: set[str]) -> set[str]:
    """The naogait modules ``name`` imports (a package import counts as its ``__init__``)."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                module = ".".join([*base, node.module] if node.module else base)
            else:
                module = node.module or ""
            targets = [module] + [f"{module}.{a.name}" for a in node.names]
        else:
            continue
        for target in targets:
            if target in known and target != name:
                found.add(target)
    return found


def import_graph() -> dict[str, set[str]]:
    mods = modules()
    known = set(mods)
    return {name: imports_of(name, path, known) for name, path in mods.items()}


def strongly_connected(graph: dict[str, set[str]]) -> list[set[str]]:
    """Tarjan's strongly connected components with more than one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[set[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(comp)

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_cycle_finder_finds_a_planted_circle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert strongly_connected(graph) == [{"a", "b", "c"}]


def test_no_import_circle():
    # A package __init__ that re-exports its modules is not a circle with them: drop the
    # edges from a module to its own package's __init__.
    graph = import_graph()
    for name, deps in graph.items():
        graph[name] = {d for d in deps if not name.startswith(d + ".")}
    circles = [sorted(c) for c in strongly_connected(graph)]
    assert not circles, f"import circles: {circles}"


@pytest.mark.parametrize("path", sorted(SRC.rglob("*.py")),
                         ids=lambda p: str(p.relative_to(SRC.parent)))
def test_source_file_is_short(path):
    rel = str(path.relative_to(SRC.parent))
    n = len(path.read_text().splitlines())
    assert n < MAX_LINES, f"{rel} has {n} lines"


#: Packages each package must not import (the engine knows the cycle; the layers below it
#: know nothing of it, and the open-loop pattern nothing of the feedback).
LAYERS = {
    "naogait.model": ("naogait.walk", "naogait.balance", "naogait.engine"),
    "naogait.walk": ("naogait.balance", "naogait.engine"),
    "naogait.balance": ("naogait.walk", "naogait.engine"),
}


@pytest.mark.parametrize("package", sorted(LAYERS))
def test_lower_packages_do_not_import_the_layers_above(package):
    graph = import_graph()
    wrong = sorted((name, dep) for name, deps in graph.items()
                   if name == package or name.startswith(package + ".") for dep in deps
                   if any(dep == f or dep.startswith(f + ".") for f in LAYERS[package]))
    assert not wrong, f"{package} imports {wrong}"


#: The packages whose numbers must be the same on every Python: the engine and what it runs
#: on, and the simulator.
_NUMERIC = ("model", "walk", "balance", "engine", "sim", "backends")
#: The builtin ``sum()`` calls allowed there, by (file, enclosing function): integers only
#: (cycle counts), and the soak's summary (its report rounds what it adds).
_INTEGER_SUMS = {("walk/schedule.py", "_queued_duration"),
                 ("walk/zmp_reference.py", "zmp_reference"), ("sim/soak.py", "summarize_chunks")}


def _sum_calls(path: Path) -> list[tuple[str, int]]:
    """The builtin ``sum(...)`` calls of a module: (enclosing function, line)."""
    tree = ast.parse(path.read_text())
    found = []

    def visit(node: ast.AST, function: str) -> None:
        for child in ast.iter_child_nodes(node):
            name = child.name if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef) \
                else function
            if (isinstance(child, ast.Call) and isinstance(child.func, ast.Name)
                    and child.func.id == "sum"):
                found.append((function, child.lineno))
            visit(child, name)

    visit(tree, "<module>")
    return found


def test_the_numeric_code_adds_floats_without_the_builtin_sum():
    """Since Python 3.12 ``sum()`` compensates the rounding of floats, so its result differs
    in the last bit from 3.11's; in a walk such a bit can decide how the gear play settles
    (the mirrored legs 3.12 once gave at cycle 2). The engine and the simulator add floats
    left to right instead, and call ``sum()`` only on integers."""
    calls = []
    for package in _NUMERIC:
        for path in sorted((SRC / package).rglob("*.py")):
            rel = path.relative_to(SRC).as_posix()
            calls += [(rel, function, line) for function, line in _sum_calls(path)
                      if (rel, function) not in _INTEGER_SUMS]
    assert not calls, f"builtin sum() over what may be floats: {calls}"
