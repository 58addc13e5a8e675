"""The modules import one way: no import cycle, not even through a function-local import.

The graph is read from the sources (every ``import`` and ``from … import``,
at module level or inside a function), for ``wbc`` with ``tasks/`` and
``constraints/`` as ``wbc.tasks`` and ``wbc.constraints``, and the scenario
helpers. Imports under ``if TYPE_CHECKING:`` are left out: they are read by
type checkers only and load nothing.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _modules() -> dict[str, Path]:
    """Module name → source file."""
    found = {}
    for path in (ROOT / "wbc").rglob("*.py"):
        parts = ["wbc", *path.relative_to(ROOT / "wbc").with_suffix("").parts]
        found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    for package in ("tasks", "constraints"):
        for path in (ROOT / package).glob("*.py"):
            suffix = "" if path.stem == "__init__" else f".{path.stem}"
            found[f"wbc.{package}{suffix}"] = path
    for path in (ROOT / "scenarios").glob("*.py"):
        found[path.stem] = path  # loaded by path, importing each other by bare name
    return found


def _imported(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The modules of ``modules`` that ``name`` imports, typing-only imports left out."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    targets: list[str] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            targets.extend(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parents = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*parents, *([node.module] if node.module else [])])
            for alias in node.names:  # a submodule, or a name of the module
                sub = f"{base}.{alias.name}"
                targets.append(sub if sub in modules else base)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(ast.parse(path.read_text()))
    edges = set()
    for target in targets:
        while target and target not in modules:  # a name inside a module of ours, or foreign
            target = target.rpartition(".")[0]
        if target and target != name:
            edges.add(target)
    return edges


def test_no_module_imports_one_that_imports_it_back():
    modules = _modules()
    graph = {name: _imported(name, path, modules) for name, path in modules.items()}
    done: set[str] = set()
    path: list[str] = []

    def walk(name: str) -> None:
        if name in path:
            cycle = [*path[path.index(name) :], name]
            raise AssertionError("import cycle: " + " -> ".join(cycle))
        if name in done:
            return
        path.append(name)
        for other in sorted(graph[name]):
            walk(other)
        path.pop()
        done.add(name)

    for name in sorted(graph):
        walk(name)
    assert "wbc.controller" in graph and graph["wbc.controller"], "the graph read no imports"
