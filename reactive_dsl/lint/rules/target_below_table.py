"""L311: a point target below the table top (the arm would have to go through it)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.lint.rule import Rule
from reactive_dsl.lint.rules._scene import goal_point


def _check(program: Program, facts: Any) -> Iterator[Diagnostic]:
    goal = goal_point(program, facts)
    if goal is None or facts.table_top_z is None:
        return
    if goal[2] < facts.table_top_z:
        yield RULE.finding(
            f"the target is {(facts.table_top_z - goal[2]) * 1000:.0f} mm below the table "
            f"top (z = {facts.table_top_z:.3f} m)",
            program.instruction.target.span,
            "raise the target above the table",
        )


RULE = Rule(
    code="L311",
    needs_robot=True,
    check=_check,
    bad_examples=("reach [0.4, 0.3, -0.05]",),
    good_examples=("reach [0.4, 0.3, 0.05]",),
)
