"""L305: `track` of a point literal: a fixed point never moves, so this is `reach` + wait."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import PointTarget, Program
from reactive_dsl.lint.rule import Rule


def _check(program: Program, robot: Any) -> Iterator[Diagnostic]:
    ins = program.instruction
    if ins.action == "track" and isinstance(ins.target, PointTarget):
        yield RULE.finding(
            "`track` follows a moving target, but a point literal never moves",
            ins.target.span,
            "use `reach` for a fixed point, or track a scene object",
        )


RULE = Rule(
    code="L305",
    needs_robot=False,
    check=_check,
    bad_examples=("track [0.5, 0.0, 0.4]",),
    good_examples=("track orange", "reach [0.5, 0.0, 0.4]"),
)
