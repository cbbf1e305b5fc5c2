"""The package-level import graph of hybridtrack, and its circles.

    python tools/import_graph.py            # edges and circles; exit 1 if there is a circle
    python tools/import_graph.py --dot      # the graph in Graphviz dot

Every ``import hybridtrack.x`` / ``from hybridtrack.x import`` in the package counts, at module
level or inside a function (a deferred import is still a dependency); imports under
``if TYPE_CHECKING:`` do not (they never run). A module ``hybridtrack/a/b.py`` belongs to package
``a``; a top-level module ``hybridtrack/errors.py`` is a package of its own (``errors``).
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent / "hybridtrack"


def _package(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "hybridtrack" or len(parts) < 2:
        return None
    return parts[1]


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST):
    """The hybridtrack modules a file imports, skipping TYPE_CHECKING blocks."""
    stack = [tree]
    while stack:
        node = stack.pop()
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                stack.extend(child.orelse)
                continue
            if isinstance(child, ast.Import):
                yield from (a.name for a in child.names)
            elif isinstance(child, ast.ImportFrom) and child.module and child.level == 0:
                yield child.module
                yield from (f"{child.module}.{a.name}" for a in child.names)  # a sub-module imported by name
            stack.append(child)


def package_graph(root: Path = ROOT) -> dict[str, set[str]]:
    packages = {p.name if p.is_dir() else p.stem for p in root.iterdir()
                if (p.is_dir() and (p / "__init__.py").exists()) or (p.suffix == ".py" and p.stem != "__init__")}
    graph: dict[str, set[str]] = {name: set() for name in packages}
    for path in root.rglob("*.py"):
        rel = path.relative_to(root)
        if rel.parts == ("__init__.py",):
            continue
        src = rel.parts[0] if len(rel.parts) > 1 else rel.stem
        for module in _imports(ast.parse(path.read_text(), str(path))):
            dst = _package(module)
            if dst in packages and dst != src:
                graph[src].add(dst)
    return graph


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one package (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on, stack, out = set(), [], []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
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
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def main() -> int:
    graph = package_graph()
    if "--dot" in sys.argv[1:]:
        print("digraph hybridtrack {")
        for src in sorted(graph):
            for dst in sorted(graph[src]):
                print(f'  "{src}" -> "{dst}";')
        print("}")
        return 0
    for src in sorted(graph):
        print(f"{src:10s} -> {', '.join(sorted(graph[src])) or '-'}")
    found = circles(graph)
    print("\ncircles:", "none" if not found else "; ".join(" <-> ".join(c) for c in found))
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
