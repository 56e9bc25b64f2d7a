"""`--robot FILE`: a user's MJCF (arm or whole scene) or URDF, as published, with what the user
states beside it.

Frame names come from, in order: the command-line options (``--tcp``, ``--elbow``,
``--camera``), a TOML file beside the robot file named ``<stem>.robot.toml``, and finally the
defaults of :func:`reactive_dsl.robot.plant.describe` (a ``tcp`` site, else a flange site such
as ``attachment_site``, else the last body of the arm; elbow: the body of the middle joint)::

    home = [0, 0.6, 0, -1.6, 0, 1.0, 0]   # rad, one per arm joint (used without a keyframe)

    [frames]
    tcp = "tool0"       # a site or a body
    elbow = "link4"
    camera = "eye"      # a site, body or MuJoCo <camera>; "" for a robot without one

    [limits]            # what the file lacks (datasheet values); one number or one per joint
    tau_max = [320, 320, 176, 176, 110, 40, 40]   # N m
    dq_max = 1.5                                  # rad/s
    ddq_max = 10                                  # rad/s^2
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from pydantic import BaseModel, ConfigDict, ValidationError

from reactive_dsl.errors import RobotModelError
from reactive_dsl.robot.bundled import BUNDLED_FRAMES, SCENE_PATH
from reactive_dsl.robot.model import Robot
from reactive_dsl.robot.plant import ROLES, TASK_DOF, ArmModel, RobotConfig
from reactive_dsl.tomlio import TomlError, read_toml


class _Frames(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    tcp: str | None = None
    elbow: str | None = None
    camera: str | None = None


class _Limits(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)  # no booleans or strings as numbers
    tau_max: float | list[float] | None = None
    dq_max: float | list[float] | None = None
    ddq_max: float | list[float] | None = None


class _Sidecar(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    home: list[float] | None = None
    frames: _Frames = _Frames()
    limits: _Limits = _Limits()


@dataclass(frozen=True)
class RobotChoice:
    """The robot a command uses and the plant it is simulated in.

    Attributes:
        robot: The controller's model.
        path: The robot file.
        scene: The file the plant comes from (the robot file itself; a URDF is placed in the
            bundled world by ``plant.describe``).
        frames: Role -> the file's frame name chosen for it (camera None: no camera).
        arm: What the product saw in the file (the one model check lint and run share).
    """

    robot: Robot
    path: Path
    scene: Path
    frames: dict[str, str | None]
    arm: ArmModel

    @property
    def bundled(self) -> bool:
        return self.path == SCENE_PATH


def sidecar_path(path: Path) -> Path:
    return path.with_name(f"{path.stem}.robot.toml")


def read_config(path: Path) -> RobotConfig:
    """Frames, limits and ``home`` from the sidecar TOML (empty without one)."""
    side = sidecar_path(path)
    if not side.is_file():
        return RobotConfig()
    try:
        data = _Sidecar.model_validate(read_toml(side))
    except TomlError as e:
        raise RobotModelError(str(e)) from None
    except ValidationError as e:
        err = e.errors()[0]
        where = ".".join(str(x) for x in err["loc"])
        raise RobotModelError(f"{side}: field `{where}`: {err['msg']}") from None
    cfg = RobotConfig(sidecar=side, home=data.home)
    for role, name in data.frames.model_dump().items():
        if name is not None:
            cfg.frames[role] = name or None
            cfg.frame_origin[role] = f"{side.name} [frames]"
    cfg.limits = {k: v for k, v in data.limits.model_dump().items() if v is not None}
    return cfg


def read_frames(path: Path) -> dict[str, str | None]:
    """Role -> the frame name the sidecar TOML gives; None where it names none (tcp and elbow
    are then chosen from the file, and there is no camera unless one is named ``camera``)."""
    named = read_config(path).frames
    return {role: named.get(role) for role in ROLES}


def choose_robot(
    path: str | os.PathLike[str] | None,
    tcp: str | None = None,
    elbow: str | None = None,
    camera: str | None = None,
) -> RobotChoice:
    """The bundled arm (``path`` None) or a user's robot file with its frames and limits.

    Raises:
        RobotModelError: Missing or bad file, bad sidecar, a frame the file lacks, a model
            that cannot be driven, or fewer joints than a task needs (the one check ``rtask
            lint``, ``robot``, ``run`` and episodes share).
    """
    if path is None:
        robot = Robot.bundled()
        return RobotChoice(robot, SCENE_PATH, SCENE_PATH, dict(BUNDLED_FRAMES), robot.arm)
    p = Path(path)
    if not p.is_file():
        raise RobotModelError(f"{p}: no such robot file")
    cfg = read_config(p)
    for role, name in zip(ROLES, (tcp, elbow, camera), strict=True):
        if name is not None:
            cfg.frames[role] = name or None
            cfg.frame_origin[role] = f"--{role}"
    camera_name = cfg.frames.get("camera", "camera")
    robot = Robot.from_file(p, tcp=cfg.frames.get("tcp"), elbow=cfg.frames.get("elbow"),
                            camera=camera_name, config=cfg)  # fmt: skip
    if robot.n < TASK_DOF:
        raise RobotModelError(
            f"{p}: the arm has {robot.n} joints; a task controls the TCP's position and "
            f"orientation ({TASK_DOF} degrees of freedom), so it needs at least {TASK_DOF} "
            f"(joints: {', '.join(robot.joint_names)})"
        )
    frames: dict[str, str | None] = {r: robot.frame_names.get(r) for r in ROLES}
    return RobotChoice(robot, p, p, frames, robot.arm)
