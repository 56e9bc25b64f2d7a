"""L304: an acceleration bound beyond any arm the language targets."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.lint.rule import Rule

#: Largest Cartesian TCP acceleration (m/s²) considered plausible without knowing the robot.
MAX_PLAUSIBLE_M_S2 = 50.0


def _check(program: Program, robot: Any) -> Iterator[Diagnostic]:
    accel = program.instruction.accel
    if accel is not None and accel.max_m_s2 > MAX_PLAUSIBLE_M_S2:
        yield RULE.finding(
            f"an acceleration bound of {accel.max_m_s2:g} m/s^2 is beyond any arm "
            f"(plausible: up to {MAX_PLAUSIBLE_M_S2:g} m/s^2)",
            accel.span,
            "a bare number is in m/s^2; did you mean mm/s^2?",
        )


RULE = Rule(
    code="L304",
    needs_robot=False,
    check=_check,
    bad_examples=("reach orange accel <= 1500",),
    good_examples=("reach orange accel <= 1500 mm/s^2",),
)
