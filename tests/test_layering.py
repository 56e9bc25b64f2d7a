"""The one direction data flows (DESIGN.md): lower layers never import higher ones.

``control/`` knows nothing of the language; ``sim/`` knows nothing of the controller;
``perception/`` needs neither the simulator nor MuJoCo. Each package may import only the
packages listed for it (itself always).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import reactive_dsl

BASE = {
    "reactive_dsl", "reactive_dsl.display", "reactive_dsl.errors", "reactive_dsl.jsonio",
    "reactive_dsl.resources", "reactive_dsl.tomlio",
}  # fmt: skip
ALLOWED: dict[str, set[str]] = {
    "language": BASE,
    "lint": BASE | {"reactive_dsl.language"},
    "robot": BASE,
    "control": BASE,
    "perception": BASE,
    "sim": BASE | {"reactive_dsl.robot.bundled"},
    "compile": BASE | {"reactive_dsl.control", "reactive_dsl.language"},
    "runtime": BASE | {f"reactive_dsl.{p}" for p in
                       ("compile", "control", "language", "perception", "robot", "sim")},
    "report": BASE | {f"reactive_dsl.{p}" for p in
                      ("compile", "control", "language", "robot", "runtime", "sim")},
    "lsp": BASE | {f"reactive_dsl.{p}" for p in ("language", "lint", "robot")},
}  # fmt: skip
#: Third-party packages a layer must not touch.
FORBIDDEN_THIRD_PARTY = {"perception": {"mujoco"}, "control": {"mujoco", "pinocchio"}}


def _imports(path: Path) -> list[str]:
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append(node.module)
    return out


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_layer_imports_only_what_it_may(layer: str) -> None:
    root = Path(reactive_dsl.__file__).parent / layer
    own = f"reactive_dsl.{layer}"
    bad = []
    for path in root.rglob("*.py"):
        for name in _imports(path):
            top = name.split(".")[0]
            if top in FORBIDDEN_THIRD_PARTY.get(layer, set()):
                bad.append(f"{path.name}: {name}")
            if not name.startswith("reactive_dsl") or name == own or name.startswith(own + "."):
                continue
            if not any(name == a or name.startswith(a + ".") for a in ALLOWED[layer] - BASE) and (
                name not in BASE
            ):
                bad.append(f"{path.name}: {name}")
    assert not bad, f"{layer}/ imports what it may not: {bad}"
