"""Every program in programs/ checks and lints clean; every program in programs/bad/ yields
exactly the code recorded in its header (`# expect: CODE at LINE:COL`) at that position."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from reactive_dsl.cli import read_source
from reactive_dsl.language import CODES, check
from reactive_dsl.lint import RULES, lint
from reactive_dsl.robot.facts import scene_facts

ROOT = Path(__file__).resolve().parents[2]
GOOD = sorted((ROOT / "programs").glob("*.task"))
BAD = sorted((ROOT / "programs" / "bad").glob("*.task"))
EXPECT = re.compile(rb"^# expect: ([EL]\d{3}) at (\d+):(\d+)\s*$")
#: Codes whose example cannot sensibly be a file in the repository; tested in test_cli.py.
#: L314 needs a robot without a camera (tested in test_lint_rules.py).
#: L316 needs a scene with an object that is not a sphere (tested in test_lint_rules.py).
NO_EXAMPLE_FILE = {"E110", "E112", "L314", "L316"}


def test_there_are_enough_programs() -> None:
    assert (ROOT / "programs" / "case_study.task") in GOOD
    assert len(GOOD) >= 9


@pytest.mark.parametrize("path", GOOD, ids=lambda p: p.name)
def test_good_program_is_clean(path: Path) -> None:
    program, diagnostics = check(path.read_text(encoding="utf-8"), str(path))
    assert diagnostics == []
    assert program is not None
    assert lint(program, scene_facts()) == []  # clean against the bundled robot and scene


def test_good_programs_use_every_action_and_modifier() -> None:
    actions: set[str] = set()
    kinds: set[str] = set()
    targets: set[str] = set()
    for path in GOOD:
        program, _ = check(path.read_text(encoding="utf-8"))
        assert program is not None
        actions.add(program.instruction.action)
        targets.add(program.instruction.target.kind)
        kinds.update(m.kind for m in program.instruction.modifiers)
    assert actions == {"reach", "grasp", "track"}
    assert targets == {"object", "point"}
    assert kinds == {
        "keep_visible",
        "wall",
        "compliant",
        "robust",
        "speed",
        "accel",
        "timeout",
        "tolerance",
    }


def _expected(path: Path) -> tuple[str, int, int]:
    match = EXPECT.match(path.read_bytes().split(b"\n", 1)[0])
    assert match, f"{path.name} lacks a `# expect: CODE at LINE:COL` header"
    return match.group(1).decode(), int(match.group(2)), int(match.group(3))


@pytest.mark.parametrize("path", BAD, ids=lambda p: p.name)
def test_bad_program_yields_exactly_its_code(path: Path) -> None:
    code, line, column = _expected(path)
    src = read_source(str(path))
    diagnostics = src.diagnostics
    if src.readable:
        program, diagnostics = check(src.text, str(path))
        if code.startswith("L"):
            assert program is not None and diagnostics == []
            robot_rule = next(r for r in RULES if r.code == code).needs_robot
            diagnostics = lint(program, scene_facts() if robot_rule else None)
        else:
            assert program is None
    assert [(d.code, d.span.line, d.span.column) for d in diagnostics] == [(code, line, column)]
    assert diagnostics[0].severity == CODES[code].severity


def test_every_code_has_an_example_program() -> None:
    covered = {_expected(p)[0] for p in BAD}
    assert covered | NO_EXAMPLE_FILE == set(CODES)
    assert not covered & NO_EXAMPLE_FILE


def test_every_code_is_documented() -> None:
    doc = (ROOT / "docs" / "language.md").read_text(encoding="utf-8")
    missing = [c for c in CODES if f"`{c}`" not in doc]
    assert missing == []
