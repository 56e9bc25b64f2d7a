"""The gripper: a position actuator on one finger, the fingers coupled to it, and grasp checks.

The actuator named ``gripper`` maps a command of 0 (open) .. 1 (closed) onto its
``ctrlrange="closed open"``; fingers coupled to the driven one by a joint equality count as
fingers too (for the measured opening and for :meth:`Gripper.holds`). A scene without such an
actuator, or whose ``gripper`` drives a tendon (a published hand's own convention), has no
gripper here (commands are ignored, the opening reads 0).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from reactive_dsl.errors import RobotModelError
from reactive_dsl.sim.actuation import GRIPPER_ACTUATOR

#: How far above its resting height an object must be to count as lifted, m.
LIFT_HEIGHT_M = 0.01


class Gripper:
    """The scene's gripper actuator and finger joints (or none).

    Raises:
        RobotModelError: The actuator exists without ``ctrlrange="closed open"``.

    Attributes:
        act: Actuator id, -1 when there is no gripper.
        finger_joints: Joint ids of the fingers (the driven one first).
        finger_qadr: Their ``qpos`` addresses.
        finger_geoms: One set of geom ids per finger body.
    """

    def __init__(self, mj: Any, m: Any, scene_path: str) -> None:
        a = mj.mj_name2id(m, mj.mjtObj.mjOBJ_ACTUATOR, GRIPPER_ACTUATOR)
        if a >= 0 and m.actuator_trntype[a] != mj.mjtTrn.mjTRN_JOINT:
            a = -1  # e.g. a published hand on a tendon: not this finger-servo convention
        self.act = a
        self.finger_joints: list[int] = []
        self.finger_geoms: list[set[int]] = []
        self.closed = self.open = 0.0
        if a >= 0:
            lo, hi = (float(v) for v in m.actuator_ctrlrange[a])
            if not m.actuator_ctrllimited[a] or hi <= lo:
                raise RobotModelError(
                    f"{scene_path}: actuator '{GRIPPER_ACTUATOR}' needs ctrlrange=\"closed open\""
                )
            self.closed, self.open = lo, hi
            j0 = int(m.actuator_trnid[a, 0])
            fingers = [j0]
            for e in range(m.neq):  # fingers coupled to the driven one by a joint equality
                if m.eq_type[e] == mj.mjtEq.mjEQ_JOINT:
                    j1, j2 = int(m.eq_obj1id[e]), int(m.eq_obj2id[e])
                    if j0 in (j1, j2) and j2 >= 0:
                        fingers.append(j2 if j1 == j0 else j1)
            self.finger_joints = fingers
            finger_bodies = {int(m.jnt_bodyid[j]) for j in fingers}
            self.finger_geoms = [
                {g for g in range(m.ngeom) if m.geom_bodyid[g] == b} for b in sorted(finger_bodies)
            ]
        self.finger_qadr = np.array([m.jnt_qposadr[j] for j in self.finger_joints])

    def command(self, ctrl: Any, gripper: float) -> None:
        """Map 0 open .. 1 closed (clipped) onto the actuator's control (no-op without one)."""
        if self.act >= 0:
            g = min(1.0, max(0.0, float(gripper)))
            ctrl[self.act] = self.open + g * (self.closed - self.open)

    def holds(self, m: Any, d: Any, body: int, rest_z: float) -> bool:
        """Body ``body`` is lifted > :data:`LIFT_HEIGHT_M` above ``rest_z`` and every finger
        touches it."""
        if not self.finger_joints:
            return False
        if d.xpos[body, 2] - rest_z <= LIFT_HEIGHT_M:
            return False
        obj = {g for g in range(m.ngeom) if m.geom_bodyid[g] == body}
        touched = [False] * len(self.finger_geoms)
        for g1, g2 in d.contact.geom[: d.ncon]:
            for k, fg in enumerate(self.finger_geoms):
                if (g1 in obj and g2 in fg) or (g2 in obj and g1 in fg):
                    touched[k] = True
        return all(touched)
