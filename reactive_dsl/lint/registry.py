"""The one place lint rules are registered: add a module under ``rules/`` and list it here."""

from __future__ import annotations

from reactive_dsl.lint.rule import Rule
from reactive_dsl.lint.rules import (
    accel_implausible,
    narrow_free_space,
    redundant_wall,
    robust_without_constraint,
    speed_implausible,
    tolerance_unresolvable,
    track_fixed_point,
)

#: Every rule, in the order findings are reported.
RULES: tuple[Rule, ...] = (
    redundant_wall.RULE,
    narrow_free_space.RULE,
    speed_implausible.RULE,
    accel_implausible.RULE,
    track_fixed_point.RULE,
    robust_without_constraint.RULE,
    tolerance_unresolvable.RULE,
)
