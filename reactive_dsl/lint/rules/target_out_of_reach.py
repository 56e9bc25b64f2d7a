"""L310: the target is farther from the shoulder than the arm reaches."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.lint.rule import Rule
from reactive_dsl.lint.rules._scene import goal_point


def _check(program: Program, facts: Any) -> Iterator[Diagnostic]:
    goal = goal_point(program, facts)
    if goal is None:
        return
    dist = float(np.linalg.norm(goal - facts.shoulder))
    if dist > facts.reach_m:
        target = program.instruction.target
        yield RULE.finding(
            f"the target is {dist:.2f} m from the shoulder; the arm reaches {facts.reach_m:.2f} m",
            target.span,
            "bring the target closer to the robot's base",
        )


RULE = Rule(
    code="L310",
    needs_robot=True,
    check=_check,
    bad_examples=("reach [0.3, 0.4, 1.5]",),
    good_examples=("reach [0.3, 0.4, 0.5]",),
)
