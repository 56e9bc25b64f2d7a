"""L315: a wall binds a frame the robot does not have."""

from __future__ import annotations

import difflib
from collections.abc import Iterator
from typing import Any

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.lint.rule import Rule


def _check(program: Program, facts: Any) -> Iterator[Diagnostic]:
    known = sorted(facts.start)
    for wall in program.instruction.walls:
        for body in wall.bodies:
            if body in facts.start:
                continue
            close = difflib.get_close_matches(body, known, n=1)
            hint = f"did you mean `{close[0]}`?" if close else "name one of the robot's frames"
            shown = ", ".join(f"`{k}`" for k in known)
            yield RULE.finding(
                f"the robot has no frame `{body}` (frames: {shown})", wall.span, hint
            )


RULE = Rule(
    code="L315",
    needs_robot=True,
    check=_check,
    bad_examples=("reach orange wall z >= 0.1 for wrist",),
    good_examples=("reach orange wall z >= 0.1 for tcp, elbow, camera",),
)
