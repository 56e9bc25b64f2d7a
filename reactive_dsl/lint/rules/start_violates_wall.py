"""L308: a frame already on the forbidden side of a wall at the start pose."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.lint.rule import Rule


def _check(program: Program, facts: Any) -> Iterator[Diagnostic]:
    for wall in program.instruction.walls:
        for body in wall.bodies:
            pos = facts.start.get(body)
            if pos is None:
                continue
            margin = wall.margin(float(pos[wall.axis_index]))
            if margin < 0.0:
                yield RULE.finding(
                    f"at the start pose `{body}` is already {-margin * 1000:.0f} mm on the "
                    f"wrong side of this wall ({wall.axis} = {pos[wall.axis_index]:.3f} m)",
                    wall.span,
                    "move the wall, or start the robot on its allowed side",
                )


RULE = Rule(
    code="L308",
    needs_robot=True,
    check=_check,
    bad_examples=("reach orange wall x >= 0.35 for tcp",),
    good_examples=("reach orange wall y >= 0.2",),
)
