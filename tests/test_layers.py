"""The architecture, enforced: each layer imports only what docs/architecture.md says it may, and no modules
import each other in a circle.

    interp                                   nothing of ours
    controller.{errors, terms, output}       each other (the basics)
    controller.document                      interp, the basics
    controller.engine                        interp, controller.document, the basics
    controller.session                       interp, controller.document, controller.engine, the basics, the
                                             MJCF twin's type (sim.twin); its backend registry (.backends),
                                             the only module that makes robots, also sim and hardware
    controller.cli, controller.studio,       everything
    servotween (the top)
    sim, hardware                            their own modules, the engine's contract (controller.engine.backend,
                                             .scheduler) and the basics: not each other

Imports are read from the source (every ``import``/``from`` anywhere in a module, functions and
``TYPE_CHECKING`` blocks included), so a lazy import cannot slip past.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("api", "interp", "controller", "sim", "hardware")
"""Source folders; ``api/`` is the package ``servotween`` itself (the front door)."""
BASICS = ("servotween.controller.errors", "servotween.controller.terms", "servotween.controller.output")
CONTRACT = BASICS + ("servotween.controller.engine.backend", "servotween.controller.engine.scheduler")
SESSION = ("servotween.interp", "servotween.controller.document", "servotween.controller.engine",
           "servotween.controller.session") + BASICS

ALLOWED: list[tuple[str, tuple[str, ...]]] = [
    # (module prefix, what it may import of ours), most specific first
    ("servotween.interp", ("servotween.interp",)),
    ("servotween.controller.errors", BASICS),
    ("servotween.controller.terms", BASICS),
    ("servotween.controller.output", BASICS),
    ("servotween.controller.document", ("servotween.interp", "servotween.controller.document") + BASICS),
    ("servotween.controller.engine", ("servotween.interp", "servotween.controller.document",
                                      "servotween.controller.engine") + BASICS),
    ("servotween.controller.session.backends", SESSION + ("servotween.sim", "servotween.hardware")),
    ("servotween.controller.session", SESSION + ("servotween.sim.twin",)),
    ("servotween.controller.cli", ("servotween.interp", "servotween.controller", "servotween.sim",
                                   "servotween.hardware")),
    ("servotween.controller.studio", ("servotween.interp", "servotween.controller", "servotween.sim")),
    ("servotween.controller", ()),              # the package docstring imports nothing
    ("servotween.sim", ("servotween.sim",) + CONTRACT),
    ("servotween.hardware", ("servotween.hardware",) + CONTRACT),
    ("servotween", ("servotween.controller",)),  # the front door: re-exports, loaded on first use
]


def modules() -> list[tuple[str, Path]]:
    out = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            if parts[:1] == ["api"]:                 # api/ installs as the package servotween itself
                parts = parts[1:]
            out.append((".".join(["servotween"] + parts), path))
    return out


MODULES = {name for name, _ in modules()}


def imports_of(name: str, path: Path, runtime: bool = False) -> set[str]:
    """Every servotween module ``name`` imports, relative imports resolved (``from package import module`` is an
    import of that module). ``runtime``: only the imports that run (not those under ``if TYPE_CHECKING:``, which
    name a type for the type checker and are never executed)."""
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    skipped = {id(n) for block in ast.walk(tree) if runtime and _type_checking(block)
               for n in ast.walk(block) if n is not block}
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for alias in node.names:
                found.add(f"{target}.{alias.name}" if f"{target}.{alias.name}" in MODULES else target)
    return {m for m in found if m == "servotween" or m.startswith("servotween.")}


def _type_checking(node: ast.AST) -> bool:
    """An ``if TYPE_CHECKING:`` block."""
    return isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING"


def allowed_for(name: str) -> tuple[str, ...]:
    for prefix, allowed in ALLOWED:
        if name == prefix or name.startswith(prefix + "."):
            return allowed
    raise AssertionError(f"{name}: no layer rule covers this module")


def _within(module: str, prefixes: tuple[str, ...]) -> bool:
    return any(module == p or module.startswith(p + ".") for p in prefixes)


@pytest.mark.parametrize("name, path", modules(), ids=[m for m, _ in modules()])
def test_module_imports_only_the_layers_below(name, path):
    bad = sorted(m for m in imports_of(name, path) if not _within(m, allowed_for(name)))
    assert not bad, f"{path.relative_to(ROOT)} imports {bad}, beyond its layer: {allowed_for(name)}"


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle (its modules in import order, the first repeated at the end) per strongly connected group of
    ``graph`` (module → the modules it imports) that has one."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    groups: list[set[str]] = []

    def visit(v: str) -> None:                      # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = set()
            while True:
                w = stack.pop()
                group.add(w)
                if w == v:
                    break
            if len(group) > 1 or v in graph[v]:
                groups.append(group)

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return [_cycle_through(graph, min(group), group) for group in groups]


def _cycle_through(graph: dict[str, set[str]], start: str, group: set[str]) -> list[str]:
    """A shortest path from ``start`` back to itself within ``group`` (breadth first)."""
    previous: dict[str, str] = {}
    frontier = [start]
    while frontier:
        following = []
        for v in frontier:
            for w in sorted(graph[v] & group):
                if w == start:
                    path = [v]
                    while path[-1] != start:
                        path.append(previous[path[-1]])
                    return [start, *reversed(path[:-1]), start] if v != start else [start, start]
                if w not in previous:
                    previous[w] = v
                    following.append(w)
        frontier = following
    raise AssertionError(f"{start} is in no cycle of {sorted(group)}")


def test_no_modules_import_each_other_in_a_circle():
    """No module imports, when it runs (at import time or later, inside a function), one that imports it back.
    A type named for the type checker alone (``if TYPE_CHECKING:``) imports nothing: two data types that hold
    each other (an animation's clip layer holds an animation) may name each other that way."""
    graph = {name: {m for m in imports_of(name, path, runtime=True) if m in MODULES and m != name}
             for name, path in modules()}
    cycles = import_cycles(graph)
    assert not cycles, "import cycles:\n" + "\n".join("  " + " -> ".join(c) for c in cycles)


def test_the_cycle_finder_finds_cycles():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": set(), "e": {"e", "d"}, "f": {"d"}}
    assert sorted(import_cycles(graph)) == [["a", "b", "c", "a"], ["e", "e"]]
    assert import_cycles({"a": {"b"}, "b": set()}) == []


def test_no_folder_holds_more_than_fifteen_modules():
    for package in PACKAGES:
        for folder in [ROOT / package, *(p for p in (ROOT / package).rglob("*") if p.is_dir())]:
            sources = [p for p in folder.glob("*.py") if p.name != "__init__.py"]
            assert len(sources) <= 15, f"{folder.relative_to(ROOT)} holds {len(sources)} modules"


def test_every_subpackage_says_what_it_holds_and_may_import():
    for package in PACKAGES:
        for init in (ROOT / package).rglob("__init__.py"):
            doc = ast.get_docstring(ast.parse(init.read_text()))
            assert doc, f"{init.relative_to(ROOT)} has no docstring"


@pytest.mark.parametrize("module, absent", [
    ("servotween.controller.engine.runner", ("yaml", "mujoco", "servotween.controller.document.source",
                                             "servotween.controller.cli")),
    ("servotween.sim.backend", ("yaml", "servotween.controller.document", "servotween.controller.cli")),
    ("servotween.controller.engine.backend", ("servotween.interp", "yaml", "servotween.controller.document")),
])
def test_importing_a_layer_loads_nothing_above_it(module, absent):
    code = (f"import sys, {module}\n"
            f"print(' '.join(m for m in sys.modules if m.startswith({absent!r})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == [], f"importing {module} loaded {out}"
