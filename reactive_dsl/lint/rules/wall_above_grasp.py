"""L317: `grasp` with a wall on the TCP between the object and the pre-grasp pose above it.

The TCP approaches the pre-grasp pose above the object (L309 checks that one), then goes
down to the object's centre to close the gripper. A wall on the TCP that the pre-grasp pose
satisfies but the grasp point does not (``wall z >= h for tcp`` with ``h`` above the object)
stops the descent at the wall: the QP presses the arm into it until the outcome is
``infeasible``. The two worst wall crossings seen in soaks came from such programs.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.lint.rule import Rule
from reactive_dsl.lint.rules._scene import goal_point


def _check(program: Program, facts: Any) -> Iterator[Diagnostic]:
    ins = program.instruction
    target = ins.target
    if ins.action != "grasp" or getattr(target, "kind", None) != "object":
        return
    grasp = facts.target_position(target.name)
    approach = goal_point(program, facts)
    if grasp is None or approach is None:
        return
    for wall in ins.walls:
        if "tcp" not in wall.bodies:
            continue
        axis = wall.axis_index
        if wall.margin(float(approach[axis])) < 0.0:
            continue  # the pre-grasp pose is behind it already: L309
        margin = wall.margin(float(grasp[axis]))
        if margin < 0.0:
            yield RULE.finding(
                f"the TCP must reach {wall.axis} = {grasp[axis]:.3f} m to grasp the object, "
                f"{-margin * 1000:.0f} mm beyond this wall: the descent stops at the wall",
                wall.span,
                "bind the wall to other frames (`for elbow`), or move it past the object",
            )


RULE = Rule(
    code="L317",
    needs_robot=True,
    check=_check,
    bad_examples=("grasp orange wall z >= 0.1 for tcp", "grasp object wall z >= 6 cm"),
    good_examples=("grasp orange wall z >= 0.01 for tcp", "grasp orange wall z >= 0.1 for elbow"),
)
