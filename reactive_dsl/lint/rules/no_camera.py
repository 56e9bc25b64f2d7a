"""L314: `keep_visible` on a robot without an eye-in-hand camera."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.lint.rule import Rule


def _check(program: Program, facts: Any) -> Iterator[Diagnostic]:
    kv = program.instruction.keep_visible
    if kv is not None and facts.robot.camera is None:
        yield RULE.finding(
            "`keep_visible` needs an eye-in-hand camera, and this robot has none",
            kv.span,
            "name the camera frame of the robot file, or drop `keep_visible`",
        )


RULE = Rule(
    code="L314",
    needs_robot=True,
    check=_check,
    bad_examples=(),  # the bundled arm has a camera; tested with a camera-less robot
    good_examples=("reach orange keep_visible",),
)
