"""What robot-aware lint needs to know about the robot and its scene, computed once.

``rtask lint`` runs static checks (no simulation): frame positions at the start pose, the
scene's free objects, the table top, how far and how fast the arm can reach.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from reactive_dsl.resources import check_model_numbers, default_mujoco_log
from reactive_dsl.robot.bundled import SCENE_PATH
from reactive_dsl.robot.model import Robot
from reactive_dsl.robot.plant import TCP

REACH_SAMPLES = 4000


@dataclass(frozen=True)
class SceneObject:
    """A free body of the scene (a possible target)."""

    name: str
    position: np.ndarray  # (3,) m, at rest
    radius: float | None  # sphere radius, m, if it is a sphere


@dataclass
class SceneFacts:
    """Robot and scene, as the robot-aware lint rules see them.

    Attributes:
        robot: The controller's model.
        start: Frame name -> world position at the start pose (``q_home``), m.
        objects: The scene's free bodies by name (None: no scene is known).
        designated_object: Name behind the target ``object``, or None.
        table_top_z: Height of the highest static support surface under the objects, m.
        shoulder: World position of the second joint's axis (the centre of the workspace), m.
        reach_m: Largest TCP distance from ``shoulder`` over sampled configurations, m.
        max_tcp_speed_m_s: TCP speed the joints allow at the start pose, m/s (upper bound).
        max_tcp_accel_m_s2: TCP acceleration the joints allow at the start pose (upper bound).
    """

    robot: Robot
    start: dict[str, np.ndarray]
    objects: dict[str, SceneObject] | None = field(default_factory=dict)
    designated_object: str | None = None
    table_top_z: float | None = None
    shoulder: np.ndarray = field(default_factory=lambda: np.zeros(3))
    reach_m: float = 0.0
    max_tcp_speed_m_s: float = 0.0
    max_tcp_accel_m_s2: float = 0.0

    def target_position(self, name: str) -> np.ndarray | None:
        """Rest position of a scene object (``object`` = the designated one), or None."""
        if self.objects is None:
            return None
        if name == "object":
            name = self.designated_object or ""
        obj = self.objects.get(name)
        return None if obj is None else obj.position


def _scene_objects(
    scene: Path, robot: Robot
) -> tuple[dict[str, SceneObject], str | None, float | None]:
    import mujoco  # after reactive_dsl set MUJOCO_GL

    default_mujoco_log()  # never MUJOCO_LOG.TXT in the current folder
    arm = robot.arm
    if Path(scene).resolve() == arm.path.resolve():
        m = arm.model  # the plant run simulates (a URDF: inside the bundled world)
        key = arm.key_id
    else:
        m = mujoco.MjModel.from_xml_path(str(scene))
        key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
    check_model_numbers(m, scene)  # a NaN quaternion segfaults mj_forward
    d = mujoco.MjData(m)
    if key >= 0:
        mujoco.mj_resetDataKeyframe(m, d, key)
    mujoco.mj_forward(m, d)
    objects: dict[str, SceneObject] = {}
    for b in range(1, m.nbody):
        j = int(m.body_jntadr[b])
        if j < 0 or m.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE:
            continue
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b)
        radius = None
        for g in range(m.ngeom):
            if m.geom_bodyid[g] == b and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
                radius = float(m.geom_size[g, 0])
                break
        objects[name] = SceneObject(name, d.xpos[b].copy(), radius)
    designated = None
    t = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TEXT, "designated_object")
    if t >= 0:
        adr, size = int(m.text_adr[t]), int(m.text_size[t])
        designated = bytes(m.text_data[adr : adr + size - 1]).decode() or None
    elif objects:
        designated = next(iter(objects))
    # the highest top of a world-fixed box geom below the objects: the table
    table = None
    for g in range(m.ngeom):
        if m.geom_bodyid[g] != 0 or m.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX:
            continue
        top = float(d.geom_xpos[g, 2] + m.geom_size[g, 2])
        below = all(top <= o.position[2] + 1e-6 for o in objects.values())
        if below and (table is None or top > table):
            table = top
    return objects, designated, table


def _reach(robot: Robot, seed: int = 0) -> tuple[np.ndarray, float]:
    """Shoulder position and the largest sampled TCP distance from it."""
    rng = np.random.default_rng(seed)
    robot.update(robot.q_home, np.zeros(robot.n))
    model, data = robot.model, robot.data
    shoulder = data.oMi[2].translation.copy() if model.njoints > 2 else data.oMi[1].translation
    i = robot.frame_index(TCP)
    best = 0.0
    zero = np.zeros(robot.n)
    # a continuous joint (no limits) covers every angle within one turn
    bounded = np.isfinite(robot.q_min) & np.isfinite(robot.q_max)
    bounded &= (robot.q_max - robot.q_min) < 1e3
    lo = np.where(bounded, robot.q_min, -np.pi)
    hi = np.where(bounded, robot.q_max, np.pi)
    for _ in range(REACH_SAMPLES):
        q = rng.uniform(lo, hi)
        robot.update(q, zero)
        best = max(best, float(np.linalg.norm(robot.pos[i] - shoulder)))
    return shoulder.copy(), best


@lru_cache(maxsize=4)
def _facts_cached(scene: str) -> SceneFacts:
    return _build(Robot.from_file(scene) if scene != str(SCENE_PATH) else Robot.bundled(), scene)


def facts_for(robot: Robot, scene: str | os.PathLike[str] | None) -> SceneFacts:
    """Facts about ``robot`` in ``scene`` (None: a robot without a scene, e.g. a URDF; the
    rules about scene objects and the table are skipped then)."""
    return _build(robot, scene)


def _build(robot: Robot, scene: str | os.PathLike[str] | None) -> SceneFacts:
    if scene is None:
        objects, designated, table = None, None, None
    else:
        objects, designated, table = _scene_objects(Path(scene), robot)
    shoulder, reach = _reach(robot)
    robot.update(robot.q_home, np.zeros(robot.n))
    start = {name: robot.pos[robot.frame_index(name)].copy() for name in robot.frames}
    J = robot.jac[robot.frame_index(TCP)][:3]
    speed = float(np.linalg.norm(np.abs(J) @ robot.dq_max))
    accel = float(np.linalg.norm(np.abs(J) @ robot.ddq_max))
    return SceneFacts(
        robot=robot, start=start, objects=objects, designated_object=designated,
        table_top_z=table, shoulder=shoulder, reach_m=reach,
        max_tcp_speed_m_s=speed, max_tcp_accel_m_s2=accel,
    )  # fmt: skip


def scene_facts(scene: str | os.PathLike[str] = SCENE_PATH) -> SceneFacts:
    """Facts about the bundled (or a given) scene and its arm; cached per scene file."""
    return _facts_cached(str(scene))
