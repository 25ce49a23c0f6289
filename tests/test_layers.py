"""The import graph keeps its layers: no module imports one on a higher layer, and no import
circle, counting every import in a module (at its top, inside a function, or under
TYPE_CHECKING).  Read from the source with ``ast``; nothing is imported."""

from __future__ import annotations

import ast
from pathlib import Path

import drake_clamp

PACKAGE = Path(drake_clamp.__file__).parent

# Bottom to top; a module may import its own layer and those below.
LAYERS = (
    ("drake_clamp", "drake_clamp.errors", "drake_clamp.physics"),
    ("drake_clamp.scenario", "drake_clamp.learning"),
    ("drake_clamp.station",),
    ("drake_clamp.systems",),
    ("drake_clamp.diagnosis",),
    ("drake_clamp.methods",),
    ("drake_clamp.experiments",),
    ("drake_clamp.report",),
    ("drake_clamp.commands", "drake_clamp.hardware", "drake_clamp.diagrams"),
    ("drake_clamp.cli",),
)


def _module_name(path: Path) -> str:
    parts = ("drake_clamp", *path.relative_to(PACKAGE).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """The drake_clamp modules a file imports (an ``from a import b`` counts ``a.b`` where
    that is a module)."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found.add(module)
            found.update(f"{module}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return {m for m in found if m.startswith("drake_clamp")}


def _graph() -> dict[str, set[str]]:
    files = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    return {name: {m for m in _imports(path) if m in files and m != name}
            for name, path in files.items()}


def _layer(module: str) -> int:
    best, depth = None, -1
    for k, prefixes in enumerate(LAYERS):
        for prefix in prefixes:
            nested = prefix != "drake_clamp" and module.startswith(prefix + ".")
            if (module == prefix or nested) and len(prefix) > depth:
                best, depth = k, len(prefix)
    assert best is not None, f"{module} is on no layer: add it to LAYERS"
    return best


def test_every_import_points_down_or_across():
    upward = sorted(f"{m} (layer {_layer(m)}) imports {d} (layer {_layer(d)})"
                    for m, deps in _graph().items() for d in deps if _layer(d) > _layer(m))
    assert not upward, "\n".join(upward)


def test_no_import_circles():
    graph = _graph()
    # A package's __init__ importing its own submodules is no circle: leave those edges out.
    graph = {m: {d for d in deps if not d.startswith(m + ".")} for m, deps in graph.items()}
    state: dict[str, int] = {}
    circles = []

    def visit(node, path):
        state[node] = 1
        for dep in sorted(graph[node]):
            if state.get(dep) == 1:
                circles.append(" -> ".join(path[path.index(dep):] + [dep]) if dep in path
                               else f"{node} -> {dep}")
            elif dep not in state:
                visit(dep, path + [dep])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    assert not circles, "\n".join(circles)


def test_the_check_sees_an_upward_import():
    """The rule itself: a scenario module importing the station is upward."""
    assert _layer("drake_clamp.station.arm") > _layer("drake_clamp.scenario.fields")
    assert _layer("drake_clamp.physics.beams") < _layer("drake_clamp.scenario.fields")
    assert _layer("drake_clamp.cli") == len(LAYERS) - 1
