"""fsgl's modules import each other without cycles.

The graph has an edge A -> B for every ``import``/``from ... import`` of fsgl module B
anywhere in A's file: at the top, inside functions and under ``if TYPE_CHECKING`` alike
(an import moved into a function still couples the two modules; it only hides the cycle
from the interpreter). ``from fsgl.pkg import name`` is an edge to the submodule
fsgl.pkg.name where there is one, else to fsgl.pkg; relative imports are resolved
against the importing module's package.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = "fsgl"


def module_names(root: Path, package: str) -> dict[str, Path]:
    """Every module of ``package`` under ``root``: dotted name -> file."""
    modules = {}
    for path in sorted((root / package).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        modules[".".join(parts)] = path
    return modules


def _known(name: str, modules: dict[str, Path]) -> str | None:
    """The longest prefix of dotted ``name`` that is a module (``fsgl.a.b.attr`` -> ``fsgl.a.b``)."""
    parts = name.split(".")
    while parts:
        candidate = ".".join(parts)
        if candidate in modules:
            return candidate
        parts.pop()
    return None


def imports_of(module: str, path: Path, modules: dict[str, Path], package: str) -> set[str]:
    """The modules of ``package`` that ``module`` (the file ``path``) imports anywhere."""
    # The package relative imports start from: the module itself for an __init__.py.
    here = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base_parts = here.split(".")[: len(here.split(".")) - (node.level - 1)]
                base = ".".join(base_parts + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            # A submodule named in the import list is the edge; other names live in base.
            targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base
                       for alias in node.names]
        else:
            continue
        for target in targets:
            if target == package or target.startswith(package + "."):
                resolved = _known(target, modules)
                if resolved is not None and resolved != module:
                    found.add(resolved)
    return found


def import_graph(root: Path = ROOT, package: str = PACKAGE) -> dict[str, set[str]]:
    modules = module_names(root, package)
    return {name: imports_of(name, path, modules, package) for name, path in modules.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Cycles (lists of modules, the first repeated last): in each strongly connected
    component of more than one module (Tarjan's algorithm, iterative), a shortest cycle
    through each of its modules, each cycle once."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, edges = work[-1]
            for nxt in edges:
                if nxt not in index:
                    index[nxt] = low[nxt] = len(index)
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(sorted(graph.get(nxt, ())))))
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        components.append(sorted(component))
    found: list[list[str]] = []
    for component in sorted(components):
        for start in component:
            cycle = _cycle_through(start, graph, set(component))
            # The same cycle found from another of its modules: rotated to start at its least.
            at = cycle.index(min(cycle[:-1]))
            cycle = cycle[at:-1] + cycle[:at] + [cycle[at]]
            if cycle not in found:
                found.append(cycle)
    return found


def _cycle_through(start: str, graph: dict[str, set[str]], component: set[str]) -> list[str]:
    """A shortest cycle through ``start`` inside its component (breadth-first search)."""
    parents: dict[str, str] = {}
    frontier = [start]
    while frontier:
        following = []
        for node in frontier:
            for nxt in sorted(graph[node] & component):
                if nxt == start:
                    path = [node]
                    while path[-1] != start:
                        path.append(parents[path[-1]])
                    return [*reversed(path), start]
                if nxt not in parents:
                    parents[nxt] = node
                    following.append(nxt)
        frontier = following
    raise AssertionError(f"no cycle in {sorted(component)}")  # a component always has one


def test_fsgl_imports_are_acyclic():
    found = cycles(import_graph())
    assert not found, "import cycles in fsgl:\n" + "\n".join("  " + " -> ".join(c) for c in found)


def test_the_graph_sees_every_kind_of_import(tmp_path):
    """Function-level, TYPE_CHECKING, relative and package-submodule imports are edges."""
    files = {
        "pkg/__init__.py": "from pkg import sub\n",
        "pkg/a.py": "def f():\n    from pkg.b import thing\n",
        "pkg/b.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from . import a\n",
        "pkg/sub/__init__.py": "from .c import x\n",
        "pkg/sub/c.py": "import pkg.sub.d as d\nimport os\n",
        "pkg/sub/d.py": "from .. import a\nfrom pkg.sub import c\n",
    }
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    graph = import_graph(tmp_path, "pkg")
    assert graph == {"pkg": {"pkg.sub"}, "pkg.a": {"pkg.b"}, "pkg.b": {"pkg.a"},
                     "pkg.sub": {"pkg.sub.c"}, "pkg.sub.c": {"pkg.sub.d"},
                     "pkg.sub.d": {"pkg.a", "pkg.sub.c"}}
    assert cycles(graph) == [["pkg.a", "pkg.b", "pkg.a"], ["pkg.sub.c", "pkg.sub.d", "pkg.sub.c"]]
