"""L301: a wall implied by another (same axis, same direction, every frame covered)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.lint.rule import Rule


def _check(program: Program, robot: Any) -> Iterator[Diagnostic]:
    walls = program.instruction.walls
    for i, wall in enumerate(walls):
        for j, other in enumerate(walls):
            if i == j or other.axis != wall.axis or other.op != wall.op:
                continue
            if not set(wall.bodies) <= set(other.bodies):
                continue
            # `other` is at least as strict as `wall` on the allowed side (sign * value larger).
            stricter = other.sign * other.value_m > wall.sign * wall.value_m
            if stricter or (other.sign * other.value_m == wall.sign * wall.value_m and j < i):
                yield RULE.finding(
                    f"this wall is implied by the wall at {other.span.line}:{other.span.column}",
                    wall.span,
                    "remove it; the stricter wall already keeps these frames out",
                )
                break


RULE = Rule(
    code="L301",
    needs_robot=False,
    check=_check,
    bad_examples=("reach orange wall y >= 0.2 wall y >= 0.1",),
    good_examples=("reach orange wall y >= 0.2 wall y >= 0.1 for wrist",),
)
