"""perception/ imports neither the simulator, the controller nor the language (architecture)."""

from __future__ import annotations

import ast
from pathlib import Path

import reactive_dsl.perception as perception

ALLOWED = {"reactive_dsl.errors", "reactive_dsl.resources", "reactive_dsl"}


def test_perception_imports_only_lower_layers() -> None:
    bad = []
    for path in Path(perception.__file__).parent.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for name in names:
                if name.startswith("reactive_dsl") and not (
                    name in ALLOWED or name.startswith("reactive_dsl.perception")
                ):
                    bad.append(f"{path.name}: {name}")
                if name.split(".")[0] == "mujoco":
                    bad.append(f"{path.name}: {name}")
    assert not bad, f"forbidden imports: {bad}"
