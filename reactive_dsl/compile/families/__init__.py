"""Constraint and objective families: one member per DSL modifier or built-in limit."""

from reactive_dsl.compile.families.base import Family
from reactive_dsl.compile.families.joints import JointInvariantBounds, TorqueLimits
from reactive_dsl.compile.families.task import (
    MinJointVelocity,
    TaskAccelBounds,
    TaskTracking,
    TaskVelocityBounds,
)
from reactive_dsl.compile.families.visibility import KeepVisibleConstraint
from reactive_dsl.compile.families.walls import WallConstraint

__all__ = [
    "Family",
    "JointInvariantBounds",
    "KeepVisibleConstraint",
    "MinJointVelocity",
    "TaskAccelBounds",
    "TaskTracking",
    "TaskVelocityBounds",
    "TorqueLimits",
    "WallConstraint",
]
