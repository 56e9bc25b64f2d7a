"""L301: a wall implied by another (same axis, same direction, every frame covered)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.lint.rule import Rule


def _check(program: Program, robot: Any) -> Iterator[Diagnostic]:
    walls = program.instruction.walls
    # (side, strictness, frames) once per wall: the pair loop below stays cheap for many walls.
    keys = [((w.axis, w.op), w.sign * w.value_m, frozenset(w.bodies)) for w in walls]
    for i, (side, strictness, frames) in enumerate(keys):
        for j, (other_side, other_strictness, other_frames) in enumerate(keys):
            if i == j or other_side != side:
                continue
            # `other` is at least as strict as this wall (the earlier of two equal ones wins).
            if other_strictness < strictness or (other_strictness == strictness and j > i):
                continue
            if frames <= other_frames:
                other = walls[j]
                yield RULE.finding(
                    f"this wall is implied by the wall at {other.span.line}:{other.span.column}",
                    walls[i].span,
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
