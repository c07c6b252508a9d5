"""The project's modules import each other without a circle.

Every import of every module of ``toe_env/`` and ``agents/`` is read from its source with
``ast``, imports inside functions and ``if TYPE_CHECKING:`` blocks included (an import
inside a function still ties the two modules together; hiding a cycle there only moves
the failure to run time). An edge goes from a module to the project module it names:
``import a.b.c`` and ``from a.b import c`` name ``a.b.c`` when that is a module, else
``a.b``; relative imports are resolved against the importing module's package. Importing
a submodule runs its package's ``__init__`` first, but that is not an edge of the
importer's: a package's ``__init__`` counts only through what it imports itself.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TOPS = ("toe_env", "agents")


def project_modules(root: Path = ROOT, tops: tuple[str, ...] = TOPS) -> dict[str, Path]:
    """Dotted name -> source file of every module under the top packages ``tops``."""
    out = {}
    for top in tops:
        for path in sorted((root / top).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


def _target(name: str, modules: dict[str, Path]) -> str | None:
    """The project module ``name`` stands for: itself, or its nearest enclosing module
    (``pkg.mod.attr`` -> ``pkg.mod``); None outside the project."""
    while name:
        if name in modules:
            return name
        name = name.rpartition(".")[0]
    return None


def imports_of(module: str, path: Path, modules: dict[str, Path]) -> dict[str, int]:
    """The project modules that ``module`` (source ``path``) imports, each with the line
    of its first import."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: dict[str, int] = {}

    def add(name: str, line: int) -> None:
        target = _target(name, modules)
        if target is not None and target != module:
            found.setdefault(target, line)

    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name, node.lineno)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)] if node.level > 1 else base
                stem = ".".join(base + ([node.module] if node.module else []))
            else:
                stem = node.module or ""
            for alias in node.names:
                # ``from a.b import c``: the module a.b.c if there is one, else a.b
                add(f"{stem}.{alias.name}" if f"{stem}.{alias.name}" in modules else stem,
                    node.lineno)
    return found


def import_graph(root: Path = ROOT, tops: tuple[str, ...] = TOPS) -> dict[str, dict[str, int]]:
    """Module -> {imported project module: line of its first import}."""
    modules = project_modules(root, tops)
    return {m: imports_of(m, p, modules) for m, p in modules.items()}


def find_cycle(graph: dict[str, dict[str, int]]) -> list[str] | None:
    """One cycle of ``graph`` as ``[a, b, ..., a]``, or None (depth-first search)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        path.append(n)
        for m in sorted(graph.get(n, {})):
            if state.get(m) == 1:
                return path[path.index(m):] + [m]
            if m not in state:
                cycle = visit(m)
                if cycle:
                    return cycle
        path.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            cycle = visit(n)
            if cycle:
                return cycle
    return None


def test_the_graph_sees_the_imports_it_should():
    """The parser finds relative, absolute and in-function imports (a check of the
    checker: an empty graph has no cycle either)."""
    graph = import_graph()
    assert "agents.train" in graph["agents.cli"] or any(
        m.startswith("agents.") for m in graph["agents.cli"])
    assert "toe_env.analytic" in graph or any(m.startswith("toe_env.analytic") for m in graph)
    assert sum(len(v) for v in graph.values()) > 100


def test_find_cycle_names_a_cycle():
    assert find_cycle({"a": {"b": 1}, "b": {"c": 1}, "c": {"a": 1}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b": 1}, "b": {}, "c": {"a": 1}}) is None
    assert find_cycle({"a": {"a": 1}}) == ["a", "a"]
    assert find_cycle({}) is None
    # a diamond is no cycle; a back edge deep down is
    assert find_cycle({"a": {"b": 1, "c": 1}, "b": {"d": 1}, "c": {"d": 1}, "d": {}}) is None
    assert find_cycle({"a": {"b": 1}, "b": {"c": 1}, "c": {"d": 1}, "d": {"b": 1}}) == [
        "b", "c", "d", "b"]


def _write(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_a_cycle_hidden_in_a_function_import_is_found(tmp_path):
    """A tiny synthetic project: ``pkg.a`` imports ``pkg.sub.b`` at the top (relative,
    two levels), ``pkg.sub.b`` imports ``pkg.a`` inside a function, ``pkg.c`` under
    ``if TYPE_CHECKING``; the graph has every edge and the cycle is named."""
    _write(tmp_path, {
        "pkg/__init__.py": "",
        "pkg/a.py": "from .sub.b import f\nimport os\n",
        "pkg/sub/__init__.py": "",
        "pkg/sub/b.py": ("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                         "    from ..c import C\n"
                         "def f():\n    from .. import a\n    return a\n"),
        "pkg/c.py": "import pkg.sub\nclass C: ...\n",
    })
    graph = import_graph(tmp_path, ("pkg",))
    assert graph["pkg.a"] == {"pkg.sub.b": 1}
    assert graph["pkg.sub.b"] == {"pkg.c": 3, "pkg.a": 5}
    assert graph["pkg.c"] == {"pkg.sub": 1}
    assert find_cycle(graph) == ["pkg.a", "pkg.sub.b", "pkg.a"]
    # without the function's import there is none
    (tmp_path / "pkg/sub/b.py").write_text("def f():\n    return 1\n")
    assert find_cycle(import_graph(tmp_path, ("pkg",))) is None


def test_no_import_cycle_among_the_project_modules():
    graph = import_graph()
    cycle = find_cycle(graph)
    if cycle is not None:
        where = "; ".join(f"{a} imports {b} (line {graph[a][b]})"
                          for a, b in zip(cycle, cycle[1:], strict=False))
        raise AssertionError(f"import cycle: {' -> '.join(cycle)} ({where})")
