"""The upper floors import downward only (no Drake run): the registry and the failure advice
below the experiments, the experiments and the report below the commands, the commands below
the command line (every import counted, TYPE_CHECKING ones too)."""

import ast
from pathlib import Path

import drake_clamp

PACKAGE = Path(drake_clamp.__file__).parent


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = {node.module for node in ast.walk(tree)
             if isinstance(node, ast.ImportFrom) and node.module}
    names |= {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import)
              for alias in node.names}
    return names


def _modules(*parts: str) -> list[Path]:
    found = []
    for part in parts:
        path = PACKAGE / part
        found += sorted(path.rglob("*.py")) if path.is_dir() else [path.with_suffix(".py")]
    return found


def _upward(paths, above) -> list[str]:
    return [f"{path.relative_to(PACKAGE)} imports {name}" for path in paths
            for name in _imports(path)
            if any(name == f"drake_clamp.{a}" or name.startswith(f"drake_clamp.{a}.")
                   for a in above)]


def test_the_registry_and_the_advice_import_nothing_above_them():
    above = ("experiments", "report", "commands", "cli", "hardware")
    assert _upward(_modules("methods", "diagnosis"), above) == []


def test_experiments_and_the_report_import_no_command_and_no_command_line():
    assert _upward(_modules("experiments", "report"), ("commands", "cli", "hardware")) == []


def test_the_commands_import_no_command_line_and_jobs_is_gone():
    assert _upward(_modules("commands"), ("cli", "hardware")) == []
    assert not (PACKAGE / "jobs.py").exists()
