"""Every LeafSystem says its ports in Drake's ``pydrake_system`` form (name, input ports,
output ports), as Drake's own Python systems do; read from the source with ``ast``."""

import ast
from pathlib import Path

import drake_clamp

PACKAGE = Path(drake_clamp.__file__).parent


def _leaf_systems():
    """(file, class, docstring) of every class deriving, directly or through a class of the
    package, from LeafSystem."""
    classes = {}
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef):
                bases = [getattr(b, "id", getattr(b, "attr", "")) for b in node.bases]
                classes[node.name] = (path, bases, ast.get_docstring(node) or "")
    def is_leaf(name, seen=()):
        if name == "LeafSystem":
            return True
        if name not in classes or name in seen:
            return False
        return any(is_leaf(b, seen + (name,)) for b in classes[name][1])
    return [(path.relative_to(PACKAGE), name, doc) for name, (path, _, doc) in classes.items()
            if name != "LeafSystem" and is_leaf(name)]


def test_there_are_leaf_systems_to_check():
    names = {name for _, name, _ in _leaf_systems()}
    assert {"SafetyStop", "HeuristicInteractionController", "StiffnessEstimator"} <= names


def test_every_leaf_system_gives_its_ports_in_the_pydrake_system_form():
    missing = [f"{path}: {name}" for path, name, doc in _leaf_systems()
               if ".. pydrake_system::" not in doc or f"name: {name}" not in doc]
    assert not missing, "\n".join(missing)
