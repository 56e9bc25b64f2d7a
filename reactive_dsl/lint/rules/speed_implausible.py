"""L303: a speed bound beyond any arm the language targets (usually mm/s written as m/s)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.lint.rule import Rule

#: Fastest Cartesian TCP speed (m/s) considered plausible without knowing the robot.
MAX_PLAUSIBLE_M_S = 5.0


def _check(program: Program, robot: Any) -> Iterator[Diagnostic]:
    speed = program.instruction.speed
    if speed is not None and speed.max_m_s > MAX_PLAUSIBLE_M_S:
        yield RULE.finding(
            f"a speed bound of {speed.max_m_s:g} m/s is beyond any arm "
            f"(plausible: up to {MAX_PLAUSIBLE_M_S:g} m/s)",
            speed.span,
            "a bare number is in m/s; did you mean mm/s, e.g. `speed <= 300 mm/s`?",
        )


RULE = Rule(
    code="L303",
    needs_robot=False,
    check=_check,
    bad_examples=("reach orange speed <= 300",),
    good_examples=("reach orange speed <= 300 mm/s",),
)
