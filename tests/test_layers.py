"""The numerical core's imports point down (docs/architecture.md): body < topology < control < fsm, none of
them imports match, net, editor or bots, and there is no import circle among the core's modules — every
import counted, also those inside functions and under ``TYPE_CHECKING``."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import topowrestle

pytestmark = pytest.mark.unit

PACKAGE = Path(topowrestle.__file__).parent
#: Each core layer and what it may import (itself, the layers below it, the package's top-level modules).
CORE = ("body", "topology", "control", "fsm")
TOP_LEVEL = {"topowrestle", "topowrestle.files", "topowrestle.kernels"}


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path) -> set[str]:
    """Every ``topowrestle`` module ``path`` imports, anywhere in the file."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "topowrestle":
            found.add(node.module)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == "topowrestle")
    return found


def layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in CORE else None


def core_graph() -> dict[str, set[str]]:
    return {module_name(p): imports(p) for name in CORE for p in (PACKAGE / name).rglob("*.py")}


def test_the_core_imports_only_itself_and_the_layers_below():
    for module, deps in core_graph().items():
        allowed = set(CORE[:CORE.index(layer(module)) + 1])
        wrong = sorted(d for d in deps if d not in TOP_LEVEL and layer(d) not in allowed)
        assert not wrong, f"{module} imports {wrong}: the core's dependencies point down ({' < '.join(CORE)})"


def test_the_core_has_no_import_circle():
    graph = core_graph()
    modules = set(graph)

    def reaches(start: str) -> set[str]:
        seen, stack = set(), [start]
        while stack:
            for dep in graph.get(stack.pop(), ()):
                # ``from topowrestle.fsm import X`` runs the package's __init__: an edge to the package
                target = dep if dep in modules else dep.rsplit(".", 1)[0]
                if target in modules and target not in seen:
                    seen.add(target)
                    stack.append(target)
        return seen

    circles = sorted(m for m in modules if m in reaches(m) and "." in m.removeprefix("topowrestle.")
                     and m not in {f"topowrestle.{c}" for c in CORE})
    assert not circles, f"modules that import themselves through others: {circles}"
