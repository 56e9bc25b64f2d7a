"""L306: `robust` without `wall` or `keep_visible`: robust bounds (section 5) tighten
constraints against measurement and model errors, and there is no constraint to tighten."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.lint.rule import Rule


def _check(program: Program, robot: Any) -> Iterator[Diagnostic]:
    ins = program.instruction
    if ins.robust is not None and not ins.walls and ins.keep_visible is None:
        yield RULE.finding(
            "`robust` has nothing to protect: there is no `wall` and no `keep_visible`",
            ins.robust.span,
            "robust bounds tighten wall and visibility constraints; add one or drop `robust`",
        )


RULE = Rule(
    code="L306",
    needs_robot=False,
    check=_check,
    bad_examples=("reach orange compliant robust",),
    good_examples=("reach orange keep_visible robust", "reach orange wall y >= 0.2 robust"),
)
