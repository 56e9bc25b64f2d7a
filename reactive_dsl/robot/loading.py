"""Turn a user's MJCF or URDF into the controller's Pinocchio model plus the arm's metadata.

MJCF goes through MuJoCo's own compiler first (includes, default classes, angle units, meshes
and ``inertiafromgeom`` resolved exactly as the plant sees them). From the compiled model we
write a minimal MJCF holding only the body tree that carries the ``tcp`` frame, with explicit
inertias and the role frames as sites, and let ``pinocchio.buildModelFromMJCF`` parse that
(Pinocchio reads only the first top-level body tree of a scene; see PITFALLS). Joints that are
not on the chain from the root to the TCP (fingers, a free root joint) are locked at the
``home`` keyframe, so the model has exactly the arm's ``n`` degrees of freedom.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin

from reactive_dsl.errors import RobotModelError
from reactive_dsl.resources import check_model_files, check_model_numbers, default_mujoco_log
from reactive_dsl.robot.camera import CameraIntrinsics

#: Defaults when a robot file does not state them (documented in docs/robot.md).
DEFAULT_DQ_MAX = 2.0  # rad/s
DEFAULT_DDQ_MAX = 10.0  # rad/s^2
DEFAULT_CAMERA = CameraIntrinsics.from_fovy(320, 240, 60.0)
ROLES = ("tcp", "elbow", "camera")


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


def load(path: str | os.PathLike[str], names: dict[str, str | None]) -> LoadedRobot:
    """Load an MJCF (``.xml``/``.mjcf``) or URDF (``.urdf``) robot description.

    Args:
        path: The file.
        names: Role (``tcp``, ``elbow``, ``camera``) -> frame name in the file, or None to skip
            the camera. ``tcp`` and ``elbow`` must exist; a missing camera named ``camera``
            (the default) means "no camera", any other missing name is an error.

    Raises:
        RobotModelError: Unreadable or invalid file, missing frame, unsupported joint on the arm
            chain, or no torque limits.
    """
    p = Path(path)
    if not p.is_file():
        raise RobotModelError(f"{p}: robot file not found")
    if p.suffix.lower() == ".urdf":
        return _load_urdf(p, names)
    check_model_files(p)  # includes and asset files confined to the model's folder
    return _load_mjcf(p, names)


def _missing(p: Path, role: str, name: str, kinds: str, available: list[str]) -> RobotModelError:
    shown = ", ".join(sorted(available)[:20]) or "none"
    return RobotModelError(
        f"{p}: no {kinds} named '{name}' for the {role} frame (available: {shown})"
    )


def _camera_optional(role: str, name: str) -> bool:
    return role == "camera" and name == "camera"


# --------------------------------------------------------------------------------------- MJCF
def _load_mjcf(p: Path, names: dict[str, str | None]) -> LoadedRobot:
    import mujoco  # after reactive_dsl set MUJOCO_GL

    default_mujoco_log()  # never MUJOCO_LOG.TXT in the current folder
    try:
        mm = mujoco.MjModel.from_xml_path(str(p))
    except ValueError as e:
        raise RobotModelError(f"{p}: not a valid MJCF file: {e}") from e
    check_model_numbers(mm, p)
    md = mujoco.MjData(mm)
    key = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_KEY, "home")
    if key >= 0:
        mujoco.mj_resetDataKeyframe(mm, md, key)
    mujoco.mj_kinematics(mm, md)

    def name_of(obj: int, i: int) -> str:
        return mujoco.mj_id2name(mm, obj, i) or ""

    sites = [name_of(mujoco.mjtObj.mjOBJ_SITE, i) for i in range(mm.nsite)]
    bodies = [name_of(mujoco.mjtObj.mjOBJ_BODY, i) for i in range(mm.nbody)]
    cams = [name_of(mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(mm.ncam)]

    # role -> (body id, pos in body, quat in body)
    frames: dict[str, tuple[int, np.ndarray, np.ndarray]] = {}
    aliases: dict[str, str] = {}
    camera_intr: CameraIntrinsics | None = None
    for role in ROLES:
        name = names.get(role)
        if name is None:
            continue
        if name in sites:
            i = sites.index(name)
            frames[role] = (int(mm.site_bodyid[i]), mm.site_pos[i].copy(), mm.site_quat[i].copy())
        elif name in bodies and name != "world":
            frames[role] = (bodies.index(name), np.zeros(3), np.array([1.0, 0, 0, 0]))
        elif role == "camera" and name in cams:
            i = cams.index(name)
            # A MuJoCo camera looks along -z with y up; OpenCV's frame is it turned by pi about x.
            q = np.zeros(4)
            mujoco.mju_mulQuat(q, mm.cam_quat[i], np.array([0.0, 1.0, 0.0, 0.0]))
            frames[role] = (int(mm.cam_bodyid[i]), mm.cam_pos[i].copy(), q)
        elif _camera_optional(role, name):
            continue
        else:
            kinds = "site, body or camera" if role == "camera" else "site or body"
            raise _missing(p, role, name, kinds, [s for s in sites + bodies if s])
        aliases[name] = role
        if role == "camera":
            ci = cams.index(name) if name in cams else -1
            if ci >= 0:
                w, h = (int(v) for v in mm.cam_resolution[ci])
                if w <= 1 or h <= 1:
                    w, h = DEFAULT_CAMERA.width, DEFAULT_CAMERA.height
                camera_intr = CameraIntrinsics.from_fovy(w, h, float(mm.cam_fovy[ci]))
            else:
                camera_intr = DEFAULT_CAMERA

    # The body tree (child of world) that holds the TCP; every role frame must be in it.
    def root_of(b: int) -> int:
        while mm.body_parentid[b] != 0:
            b = int(mm.body_parentid[b])
        return b

    tcp_body = frames["tcp"][0]
    if tcp_body == 0:
        raise RobotModelError(f"{p}: the tcp frame '{names['tcp']}' is fixed to the world")
    root = root_of(tcp_body)
    for role, (b, _, _) in frames.items():
        if b == 0 or root_of(b) != root:
            raise RobotModelError(
                f"{p}: the {role} frame '{names[role]}' is not on the arm that carries the tcp"
            )

    # Arm joints: hinge/slide joints on the chain root -> tcp body, in tree order.
    chain: list[int] = []
    b = tcp_body
    while b != 0:
        chain.append(b)
        b = int(mm.body_parentid[b])
    chain.reverse()
    arm: list[int] = []
    for b in chain:
        for j in range(mm.body_jntadr[b], mm.body_jntadr[b] + mm.body_jntnum[b]):
            jt = int(mm.jnt_type[j])
            if jt in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
                arm.append(j)
            elif jt == mujoco.mjtJoint.mjJNT_FREE and b == root:
                continue  # a floating root is locked where the keyframe puts it
            else:
                raise RobotModelError(
                    f"{p}: joint '{name_of(mujoco.mjtObj.mjOBJ_JOINT, j)}' on the arm chain is a "
                    "ball or free joint; only hinge and slide joints can be controlled"
                )
    if not arm:
        raise RobotModelError(f"{p}: no hinge or slide joint between the base and the tcp")
    for j in arm:
        lo, hi = (float(v) for v in mm.jnt_range[j])
        finite = math.isfinite(lo) and math.isfinite(hi)  # MuJoCo unlimits a NaN range
        if not finite or (mm.jnt_limited[j] and not lo < hi):
            raise RobotModelError(
                f"{p}: joint '{name_of(mujoco.mjtObj.mjOBJ_JOINT, j)}' has range=\"{lo:g} {hi:g}\";"
                " a joint's range is two finite numbers, lower < upper (rad or m)"
            )
    joint_name = {j: name_of(mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}" for j in range(mm.njnt)}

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
    arm_names = [joint_name[j] for j in arm]
    for jid in range(1, full.njoints):
        jn = full.names[jid]
        mj = next(j for j, n in joint_name.items() if n == jn)
        iq = full.joints[jid].idx_q
        if full.joints[jid].nq == 1:
            q_ref[iq] = md.qpos[mm.jnt_qposadr[mj]]
        if jn not in arm_names:
            lock.append(jid)
    model = pin.buildReducedModel(full, lock, q_ref) if lock else full

    dofs = [int(mm.jnt_dofadr[j]) for j in arm]
    n = len(arm)
    tau_max = np.array([_torque_limit(mm, j, p, joint_name[j]) for j in arm])
    for j, t in zip(arm, tau_max, strict=True):
        if not (math.isfinite(t) and t > 0):
            raise RobotModelError(
                f"{p}: joint '{joint_name[j]}' has a torque limit of {t:g} N m; it must be "
                "positive and finite (its actuator's forcerange, ctrlrange x gain, or the "
                "joint's actuatorfrcrange)"
            )
    return LoadedRobot(
        model=model,
        frame_ids={r: model.getFrameId(r, pin.FrameType.OP_FRAME) for r in frames},
        aliases=aliases,
        q_home=np.array([md.qpos[mm.jnt_qposadr[j]] for j in arm], dtype=float),
        dq_max=_custom(mm, "dq_max", n, DEFAULT_DQ_MAX, p),
        ddq_max=_custom(mm, "ddq_max", n, DEFAULT_DDQ_MAX, p),
        tau_max=tau_max,
        friction_viscous=mm.dof_damping[dofs].copy(),
        friction_coulomb=mm.dof_frictionloss[dofs].copy(),
        camera=camera_intr,
        source=p,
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


def _torque_limit(mm, j: int, p: Path, name: str) -> float:
    """|tau| limit of joint ``j`` in N m: actuator force range x gear, else actuatorfrcrange."""
    import mujoco

    for a in range(mm.nu):
        if mm.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT or mm.actuator_trnid[a, 0] != j:
            continue
        gear = abs(float(mm.actuator_gear[a, 0]))
        if mm.actuator_forcelimited[a]:
            return gear * float(np.min(np.abs(mm.actuator_forcerange[a])))
        motor = mm.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE
        if mm.actuator_ctrllimited[a] and motor:
            return (
                gear
                * abs(float(mm.actuator_gainprm[a, 0]))
                * float(np.min(np.abs(mm.actuator_ctrlrange[a])))
            )
    if mm.jnt_actfrclimited[j]:
        return float(np.min(np.abs(mm.jnt_actfrcrange[j])))
    raise RobotModelError(
        f"{p}: joint '{name}' has no torque limit (give its actuator a forcerange or ctrlrange, "
        "or the joint an actuatorfrcrange)"
    )


def _custom(mm, key: str, n: int, default: float, p: Path) -> np.ndarray:
    """A per-joint vector from ``<custom><numeric name=key>``, else ``default`` everywhere."""
    import mujoco

    i = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_NUMERIC, key)
    if i < 0:
        return np.full(n, default)
    adr, size = int(mm.numeric_adr[i]), int(mm.numeric_size[i])
    if size != n:
        raise RobotModelError(
            f"{p}: custom numeric '{key}' has {size} values, the arm has {n} joints"
        )
    values = mm.numeric_data[adr : adr + size].astype(float)
    if not np.all(np.isfinite(values) & (values > 0)):
        raise RobotModelError(
            f"{p}: custom numeric '{key}' must be {n} positive finite numbers, got "
            f"{' '.join(f'{v:g}' for v in values)}"
        )
    return values


# --------------------------------------------------------------------------------------- URDF
def _load_urdf(p: Path, names: dict[str, str | None]) -> LoadedRobot:
    try:
        full = pin.buildModelFromUrdf(str(p))
    except (RuntimeError, ValueError) as e:
        raise RobotModelError(f"{p}: not a valid URDF file: {e}") from e
    all_names = [f.name for f in full.frames]
    found: dict[str, int] = {}
    aliases: dict[str, str] = {}
    for role in ROLES:
        name = names.get(role)
        if name is None:
            continue
        if full.existFrame(name):
            found[role] = full.getFrameId(name)
            aliases[name] = role
        elif not _camera_optional(role, name):
            raise _missing(p, role, name, "link or frame", all_names)
    tcp_joint = full.frames[found["tcp"]].parentJoint
    arm_ids = [int(j) for j in full.supports[tcp_joint] if j != 0]
    if not arm_ids:
        raise RobotModelError(f"{p}: no joint between the base and the tcp '{names['tcp']}'")
    for j in arm_ids:
        if full.joints[j].nq != 1 or full.joints[j].nv != 1:
            raise RobotModelError(
                f"{p}: joint '{full.names[j]}' on the arm chain is not a 1-dof joint"
            )
    # Role frames as explicit operational frames, so names never collide with links.
    for role, fid in list(found.items()):
        f = full.frames[fid]
        found[role] = full.addFrame(
            pin.Frame(role, f.parentJoint, f.placement, pin.FrameType.OP_FRAME)
        )
    lock = [j for j in range(1, full.njoints) if j not in arm_ids]
    q_ref = pin.neutral(full)
    model = pin.buildReducedModel(full, lock, q_ref) if lock else full
    lo, hi = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    tau = model.effortLimit.copy()
    bad = [model.names[i + 1] for i in range(model.nv) if not (0 < tau[i] < math.inf)]
    if bad:
        raise RobotModelError(f"{p}: joints {bad} have no <limit effort=...> torque limit")
    dq = model.velocityLimit.copy()
    dq[~((dq > 0) & np.isfinite(dq))] = DEFAULT_DQ_MAX
    return LoadedRobot(
        model=model,
        frame_ids={r: model.getFrameId(r, pin.FrameType.OP_FRAME) for r in found},
        aliases=aliases,
        q_home=np.clip(np.zeros(model.nq), lo, hi),
        dq_max=dq,
        ddq_max=np.full(model.nv, DEFAULT_DDQ_MAX),
        tau_max=tau,
        friction_viscous=model.damping.copy(),
        friction_coulomb=model.friction.copy(),
        camera=DEFAULT_CAMERA if "camera" in found else None,
        source=p,
    )
