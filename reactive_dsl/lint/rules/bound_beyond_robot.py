"""L312: a speed or acceleration bound beyond what the joints allow at the start pose."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.lint.rule import Rule
from reactive_dsl.lint.rules.accel_implausible import MAX_PLAUSIBLE_M_S2
from reactive_dsl.lint.rules.speed_implausible import MAX_PLAUSIBLE_M_S


def _check(program: Program, facts: Any) -> Iterator[Diagnostic]:
    ins = program.instruction
    # implausible bounds are L303/L304's (a unit slip), not this rule's
    speed, accel = ins.speed, ins.accel
    if speed is not None and facts.max_tcp_speed_m_s < speed.max_m_s <= MAX_PLAUSIBLE_M_S:
        yield RULE.finding(
            f"`speed <= {ins.speed.max_m_s:g} m/s` is beyond what the joints allow "
            f"(at most {facts.max_tcp_speed_m_s:.2f} m/s at the start pose)",
            ins.speed.span,
            "the joint velocity limits will bound the motion first",
        )
    if accel is not None and facts.max_tcp_accel_m_s2 < accel.max_m_s2 <= MAX_PLAUSIBLE_M_S2:
        yield RULE.finding(
            f"`accel <= {ins.accel.max_m_s2:g} m/s^2` is beyond what the joints allow "
            f"(at most {facts.max_tcp_accel_m_s2:.1f} m/s^2 at the start pose)",
            ins.accel.span,
            "the joint acceleration limits will bound the motion first",
        )


RULE = Rule(
    code="L312",
    needs_robot=True,
    check=_check,
    bad_examples=("reach orange speed <= 4 m/s",),
    good_examples=("reach orange speed <= 1 m/s",),
)
