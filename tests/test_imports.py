"""The package's modules import each other without circles (read from the source with ``ast``).

Every ``import`` and ``from … import`` of a ``topowrestle`` module counts, also those under
``if TYPE_CHECKING:`` and those inside functions: a circle hidden behind a lazy import is still two
modules that each need the other. ``from pkg import sub`` names the submodule ``pkg.sub``; the edge to a
package's ``__init__`` is counted only for names the package itself defines.
"""

import ast
from pathlib import Path

import pytest

import topowrestle

pytestmark = pytest.mark.unit

PACKAGE = Path(topowrestle.__file__).parent


def module_name(path: Path, root: Path) -> str:
    parts = path.relative_to(root.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph(root: Path = PACKAGE) -> dict[str, set[str]]:
    """Module name → the package modules it imports."""
    files = {module_name(p, root): p for p in root.rglob("*.py")}
    graph = {}
    for name, path in files.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        edges = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                edges.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join([*anchor, *([base] if base else [])])
                for alias in node.names:
                    sub = f"{base}.{alias.name}"
                    edges.add(sub if sub in files else base)
        graph[name] = {e for e in edges if e in files and e != name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_package_has_no_import_circles():
    graph = import_graph()
    assert len(graph) > 50 and "topowrestle.net.session" in graph["topowrestle.net.app"]
    assert cycles(graph) == []


def test_the_circle_finder_finds_a_circle(tmp_path):
    pkg = tmp_path / "topowrestle"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "a.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .b import B\n")
    (pkg / "sub" / "b.py").write_text("def f():\n    from topowrestle.sub import a\n")
    (pkg / "c.py").write_text("import topowrestle.sub.b\n")
    assert cycles(import_graph(pkg)) == [["topowrestle.sub.a", "topowrestle.sub.b"]]
