"""Helpers shared by the robot-aware rules: the goal point a program's target implies."""

from __future__ import annotations

from typing import Any

import numpy as np

from reactive_dsl.language.defaults import APPROACH_HEIGHT_M
from reactive_dsl.language.model import Program


def goal_point(program: Program, facts: Any) -> np.ndarray | None:
    """Where the TCP is sent: a point literal, or above a scene object; None if unknown."""
    target = program.instruction.target
    if getattr(target, "kind", None) == "point":
        return np.asarray(target.xyz, dtype=float)
    pos = facts.target_position(target.name)
    if pos is None:
        return None
    return pos + np.array([0.0, 0.0, APPROACH_HEIGHT_M])
