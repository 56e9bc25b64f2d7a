"""`--robot FILE`: a user's MJCF (arm or whole scene) or URDF, with its frame names.

Frame names come from, in order: the command-line options (``--tcp``, ``--elbow``,
``--camera``), a TOML file beside the robot file named ``<stem>.robot.toml``::

    [frames]
    tcp = "tool0"
    elbow = "link4"
    camera = "eye"      # a site, body or MuJoCo <camera>; omit for a robot without one

and finally the defaults ``tcp``, ``elbow``, ``camera``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from pydantic import BaseModel, ConfigDict, ValidationError

from reactive_dsl.errors import RobotModelError
from reactive_dsl.robot.bundled import SCENE_PATH
from reactive_dsl.robot.model import Robot
from reactive_dsl.tomlio import TomlError, read_toml


class _Frames(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    tcp: str = "tcp"
    elbow: str = "elbow"
    camera: str | None = "camera"


class _Sidecar(BaseModel):
    model_config = ConfigDict(extra="forbid")
    frames: _Frames = _Frames()


@dataclass(frozen=True)
class RobotChoice:
    """The robot a command uses, and the scene it can be simulated in (None for URDF)."""

    robot: Robot
    path: Path
    scene: Path | None
    frames: dict[str, str | None]

    @property
    def bundled(self) -> bool:
        return self.path == SCENE_PATH


def sidecar_path(path: Path) -> Path:
    return path.with_name(f"{path.stem}.robot.toml")


def read_frames(path: Path) -> dict[str, str | None]:
    """Frame names from the sidecar TOML, or the defaults."""
    side = sidecar_path(path)
    if not side.is_file():
        return _Frames().model_dump()
    try:
        data = read_toml(side)
        return _Sidecar.model_validate(data).frames.model_dump()
    except TomlError as e:
        raise RobotModelError(str(e)) from None
    except ValidationError as e:
        err = e.errors()[0]
        where = ".".join(str(x) for x in err["loc"])
        raise RobotModelError(f"{side}: field `{where}`: {err['msg']}") from None


def choose_robot(
    path: str | os.PathLike[str] | None,
    tcp: str | None = None,
    elbow: str | None = None,
    camera: str | None = None,
) -> RobotChoice:
    """The bundled arm (``path`` None) or a user's robot file with its frames.

    Raises:
        RobotModelError: Missing or bad file, bad sidecar, or a frame the file lacks.
    """
    if path is None:
        return RobotChoice(
            Robot.bundled(), SCENE_PATH, SCENE_PATH,
            {"tcp": "tcp", "elbow": "elbow", "camera": "camera"},
        )  # fmt: skip
    p = Path(path)
    if not p.is_file():
        raise RobotModelError(f"{p}: no such robot file")
    frames = read_frames(p)
    for role, name in (("tcp", tcp), ("elbow", elbow), ("camera", camera)):
        if name is not None:
            frames[role] = name
    robot = Robot.from_file(p, tcp=frames["tcp"], elbow=frames["elbow"], camera=frames["camera"])
    scene = None if p.suffix.lower() == ".urdf" else p
    return RobotChoice(robot, p, scene, frames)
