"""The one place lint rules are registered: add a module under ``rules/`` and list it here."""

from __future__ import annotations

from reactive_dsl.lint.rule import Rule
from reactive_dsl.lint.rules import (
    accel_implausible,
    bound_beyond_robot,
    length_implausible,
    narrow_free_space,
    no_camera,
    redundant_wall,
    robust_without_constraint,
    speed_implausible,
    start_violates_wall,
    target_behind_wall,
    target_below_table,
    target_not_sphere,
    target_out_of_reach,
    tolerance_unresolvable,
    track_fixed_point,
    unknown_frame,
    unknown_object,
    wall_above_grasp,
)

#: Every rule, in the order findings are reported.
RULES: tuple[Rule, ...] = (
    redundant_wall.RULE,
    narrow_free_space.RULE,
    speed_implausible.RULE,
    accel_implausible.RULE,
    length_implausible.RULE,
    track_fixed_point.RULE,
    robust_without_constraint.RULE,
    tolerance_unresolvable.RULE,
    start_violates_wall.RULE,
    target_behind_wall.RULE,
    target_out_of_reach.RULE,
    target_below_table.RULE,
    bound_beyond_robot.RULE,
    unknown_object.RULE,
    no_camera.RULE,
    unknown_frame.RULE,
    target_not_sphere.RULE,
    wall_above_grasp.RULE,
)
