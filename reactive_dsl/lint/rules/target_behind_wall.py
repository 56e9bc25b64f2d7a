"""L309: the target lies on the forbidden side of a wall that binds the TCP."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.lint.rule import Rule
from reactive_dsl.lint.rules._scene import goal_point


def _check(program: Program, facts: Any) -> Iterator[Diagnostic]:
    goal = goal_point(program, facts)
    if goal is None:
        return
    for wall in program.instruction.walls:
        if "tcp" not in wall.bodies:
            continue
        margin = wall.margin(float(goal[wall.axis_index]))
        if margin < 0.0:
            yield RULE.finding(
                f"the target is {-margin * 1000:.0f} mm behind this wall: the TCP can only "
                "stop at the wall",
                wall.span,
                "move the wall or the target, or bind the wall to other frames (`for elbow`)",
            )


RULE = Rule(
    code="L309",
    needs_robot=True,
    check=_check,
    bad_examples=("reach [0.5, 0.0, 0.3] wall y >= 0.2",),
    good_examples=("reach [0.5, 0.3, 0.3] wall y >= 0.2",),
)
