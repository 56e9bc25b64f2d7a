"""Turn a user's MJCF or URDF into the controller's Pinocchio model plus the arm's metadata.

The file is read once, by :func:`reactive_dsl.robot.plant.describe` (MuJoCo's own compiler:
includes, default classes, angle units and URDF conversion resolved exactly as the plant sees
them; the arm's joints, limits, frames and start pose chosen there). From that compiled plant
model we write a minimal MJCF holding only the body tree that carries the ``tcp`` frame, with
explicit inertias and the role frames as sites, and let ``pinocchio.buildModelFromMJCF`` parse
that (Pinocchio reads only the first top-level body tree of a scene; see PITFALLS). Joints
that are not on the chain from the root to the TCP (fingers) are locked at the start pose, so
the model has exactly the arm's ``n`` degrees of freedom. A continuous joint (no range) stays
a one-coordinate revolute joint with infinite limits.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin

from reactive_dsl.errors import RobotModelError
from reactive_dsl.robot.camera import CameraIntrinsics
from reactive_dsl.robot.plant import (
    DEFAULT_DDQ_MAX,
    DEFAULT_DQ_MAX,
    ROLES,
    ArmModel,
    RobotConfig,
    describe,
)

__all__ = ["DEFAULT_CAMERA", "DEFAULT_DDQ_MAX", "DEFAULT_DQ_MAX", "ROLES", "LoadedRobot", "load"]

DEFAULT_CAMERA = CameraIntrinsics.from_fovy(320, 240, 60.0)
#: Name prefix of the placeholder joints that keep Pinocchio's placements of rigid chains.
RIGID_PREFIX = "__rigid_body"


@dataclass
class LoadedRobot:
    """What :class:`~reactive_dsl.robot.Robot` needs, independent of the file format.

    Attributes:
        model: Reduced Pinocchio model with exactly the arm's ``n`` joints.
        frame_ids: Role name -> Pinocchio frame id (``tcp``, ``elbow`` and ``camera`` if any).
        aliases: Name in the user's file -> role name.
        q_home, dq_max, ddq_max, tau_max, friction_viscous, friction_coulomb: Shape ``(n,)``.
        camera: Intrinsics, or None when the robot has no camera frame.
        source: The file it came from.
        arm: What :func:`~reactive_dsl.robot.plant.describe` saw (limits' sources, drives,
            frames chosen, the plant model).
    """

    model: pin.Model
    frame_ids: dict[str, int]
    aliases: dict[str, str]
    q_home: np.ndarray
    dq_max: np.ndarray
    ddq_max: np.ndarray
    tau_max: np.ndarray
    friction_viscous: np.ndarray
    friction_coulomb: np.ndarray
    camera: CameraIntrinsics | None
    source: Path
    arm: ArmModel


def load(
    path: str | os.PathLike[str],
    names: dict[str, str | None],
    config: RobotConfig | None = None,
) -> LoadedRobot:
    """Load an MJCF (``.xml``/``.mjcf``) or URDF (``.urdf``) robot description.

    Args:
        path: The file.
        names: Role (``tcp``, ``elbow``, ``camera``) -> frame name in the file. A role left out
            (or None for tcp/elbow) is chosen by default (see ``plant.describe``); ``camera``
            None means no camera, and a missing camera named ``camera`` means "no camera".
        config: Limits, start pose and where the names came from (``.robot.toml``).

    Raises:
        RobotModelError: Whatever ``plant.describe`` refuses, or Pinocchio cannot build it.
    """
    cfg = config or RobotConfig()
    frames = dict(cfg.frames)
    for role, name in names.items():
        if name is not None or role == "camera":
            frames[role] = name
    cfg = RobotConfig(frames, dict(cfg.frame_origin), dict(cfg.limits), cfg.home, cfg.sidecar)
    return from_arm(describe(path, cfg))


def from_arm(arm: ArmModel) -> LoadedRobot:
    """The controller's model of a described arm (its plant model's arm subtree)."""
    import mujoco  # after reactive_dsl set MUJOCO_GL

    p = arm.path
    mm = arm.model
    md = mujoco.MjData(mm)
    if arm.key_id >= 0:
        mujoco.mj_resetDataKeyframe(mm, md, arm.key_id)
    for j, q in zip(arm.joint_ids, arm.q_home, strict=True):
        md.qpos[mm.jnt_qposadr[j]] = q
    mujoco.mj_kinematics(mm, md)

    frames = {r: (f.body, f.pos, f.quat) for r, f in arm.frames.items()}
    aliases = {f.name: r for r, f in arm.frames.items()}
    camera_intr: CameraIntrinsics | None = None
    if "camera" in arm.frames:
        ci = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_CAMERA, arm.frames["camera"].name)
        if ci >= 0:
            w, h = (int(v) for v in mm.cam_resolution[ci])
            if w <= 1 or h <= 1:
                w, h = DEFAULT_CAMERA.width, DEFAULT_CAMERA.height
            camera_intr = CameraIntrinsics.from_fovy(w, h, float(mm.cam_fovy[ci]))
        else:
            camera_intr = DEFAULT_CAMERA

    def root_of(b: int) -> int:
        while mm.body_parentid[b] != 0:
            b = int(mm.body_parentid[b])
        return b

    root = root_of(frames["tcp"][0])
    arm_joints = list(arm.joint_ids)
    joint_name = {j: mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
                  for j in range(mm.njnt)}  # fmt: skip

    xml = _subtree_xml(mm, md, root, frames, joint_name)
    fd, tmp = tempfile.mkstemp(suffix=".xml", prefix="rdsl_arm_")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(xml)
        try:
            full = pin.buildModelFromMJCF(tmp)
        except (RuntimeError, ValueError) as e:
            raise RobotModelError(f"{p}: Pinocchio cannot build the arm from this MJCF: {e}") from e
    finally:
        os.unlink(tmp)

    q_ref = pin.neutral(full)
    lock: list[int] = []
    arm_names = [joint_name[j] for j in arm_joints]
    by_name = {n: j for j, n in joint_name.items()}
    for jid in range(1, full.njoints):
        jn = full.names[jid]
        iq = full.joints[jid].idx_q
        if jn.startswith(RIGID_PREFIX):  # a placeholder of _subtree_xml: locked at 0
            q_ref[iq] = 0.0
        elif full.joints[jid].nq == 1:
            q_ref[iq] = md.qpos[mm.jnt_qposadr[by_name[jn]]]
        if jn not in arm_names:
            lock.append(jid)
    model = pin.buildReducedModel(full, lock, q_ref) if lock else full
    if list(model.names[1:]) != arm_names:
        raise RobotModelError(f"{p}: the controller's joints {list(model.names[1:])} are not "
                              f"the arm's {arm_names}")  # fmt: skip

    dofs = [int(mm.jnt_dofadr[j]) for j in arm_joints]
    return LoadedRobot(
        model=model,
        frame_ids={r: model.getFrameId(r, pin.FrameType.OP_FRAME) for r in frames},
        aliases=aliases,
        q_home=arm.q_home.copy(),
        dq_max=arm.dq_max.copy(),
        ddq_max=arm.ddq_max.copy(),
        tau_max=arm.tau_max.copy(),
        friction_viscous=mm.dof_damping[dofs].copy(),
        friction_coulomb=mm.dof_frictionloss[dofs].copy(),
        camera=camera_intr,
        source=p,
        arm=arm,
    )


def _fmt(v: np.ndarray) -> str:
    return " ".join(repr(float(x)) for x in v)


def _subtree_xml(mm, md, root: int, frames, joint_name: dict[int, str]) -> str:
    """A minimal MJCF of body ``root`` and its descendants, from the compiled MuJoCo model."""
    import mujoco

    children: dict[int, list[int]] = {}
    for b in range(1, mm.nbody):
        children.setdefault(int(mm.body_parentid[b]), []).append(b)
    lines = ['<mujoco model="arm">', '<compiler angle="radian"/>', "<worldbody>"]

    def emit(b: int, depth: int) -> None:
        ind = "  " * depth
        if b == root:  # the root's world pose at the reference configuration
            pos, quat = md.xpos[b], md.xquat[b]
        else:
            pos, quat = mm.body_pos[b], mm.body_quat[b]
        lines.append(f'{ind}<body name="body{b}" pos="{_fmt(pos)}" quat="{_fmt(quat)}">')
        if mm.body_mass[b] > 0:
            lines.append(
                f'{ind}  <inertial pos="{_fmt(mm.body_ipos[b])}" quat="{_fmt(mm.body_iquat[b])}"'
                f' mass="{float(mm.body_mass[b])!r}" diaginertia="{_fmt(mm.body_inertia[b])}"/>'
            )
        if b != root and mm.body_jntnum[b] == 0 and mm.body_jntnum[mm.body_parentid[b]] == 0:
            # Pinocchio (4.1) drops the placement of a jointless body whose parent is jointless
            # too (e.g. a flange body then a hand body): a placeholder joint, locked at 0 by
            # the caller, keeps the chain's placements (measured: 0.107 m lost otherwise).
            lines.append(f'{ind}  <joint name="{RIGID_PREFIX}{b}" type="hinge" axis="0 0 1"/>')
        for j in range(mm.body_jntadr[b], mm.body_jntadr[b] + mm.body_jntnum[b]):
            jt = int(mm.jnt_type[j])
            if jt == mujoco.mjtJoint.mjJNT_FREE:
                continue
            kind = {
                mujoco.mjtJoint.mjJNT_HINGE: "hinge",
                mujoco.mjtJoint.mjJNT_SLIDE: "slide",
                mujoco.mjtJoint.mjJNT_BALL: "ball",
            }[jt]
            dof = mm.jnt_dofadr[j]
            attrs = (
                f'name={quoteattr(joint_name[j])} type="{kind}" pos="{_fmt(mm.jnt_pos[j])}"'
                f' axis="{_fmt(mm.jnt_axis[j])}" damping="{float(mm.dof_damping[dof])!r}"'
                f' armature="{float(mm.dof_armature[dof])!r}"'
                f' frictionloss="{float(mm.dof_frictionloss[dof])!r}"'
            )
            if mm.jnt_limited[j] and kind != "ball":
                attrs += f' limited="true" range="{_fmt(mm.jnt_range[j])}"'
            lines.append(f"{ind}  <joint {attrs}/>")
        for role, (fb, fpos, fquat) in frames.items():
            if fb == b:
                lines.append(
                    f'{ind}  <site name="{role}" pos="{_fmt(fpos)}" quat="{_fmt(fquat)}"/>'
                )
        for c in children.get(b, []):
            emit(c, depth + 1)
        lines.append(f"{ind}</body>")

    # Pinocchio drops the placement of a top-level body: anchor the root under a massless body
    # at the world origin so the base keeps its pose in the world.
    lines.append('  <body name="world_anchor">')
    emit(root, 2)
    lines += ["  </body>", "</worldbody>", "</mujoco>"]
    return "\n".join(lines)
