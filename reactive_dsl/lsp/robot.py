"""Which robot the server lints against: the client's choice, the workspace's, or the bundled.

In order: ``initializationOptions`` ``{"robot": FILE, "tcp": .., "elbow": .., "camera": ..}``
(a relative FILE is taken from the workspace root); else the one ``<stem>.robot.toml`` in the
workspace root whose robot file ``<stem>.xml`` / ``<stem>.urdf`` sits beside it (frames from
that TOML, as ``rtask lint --robot`` reads them); else the bundled arm in its scene.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from reactive_dsl.errors import ReactiveDSLError

_ROBOT_SUFFIXES = (".xml", ".urdf", ".mjcf")


@dataclass(frozen=True)
class RobotConfig:
    """Where the robot comes from; ``path`` None is the bundled arm."""

    path: Path | None = None
    tcp: str | None = None
    elbow: str | None = None
    camera: str | None = None

    def describe(self) -> str:
        return "the bundled arm" if self.path is None else str(self.path)


def configure(options: Any, root: Path | None) -> RobotConfig:
    """The robot named by ``initializationOptions`` or the workspace root (see the module)."""
    opts = options if isinstance(options, dict) else {}
    frames = {k: str(opts[k]) for k in ("tcp", "elbow", "camera") if opts.get(k)}
    if opts.get("robot"):
        path = Path(str(opts["robot"])).expanduser()
        if not path.is_absolute() and root is not None:
            path = root / path
        return RobotConfig(path, **frames)
    if root is not None and root.is_dir():
        found = []
        for side in sorted(root.glob("*.robot.toml")):
            stem = side.name.removesuffix(".robot.toml")
            found += [root / (stem + s) for s in _ROBOT_SUFFIXES if (root / (stem + s)).is_file()]
        if len(found) == 1:
            return RobotConfig(found[0], **frames)
    return RobotConfig(None)


def load_facts(config: RobotConfig) -> Any:
    """Lint facts of the configured robot.

    Raises:
        ReactiveDSLError: The robot file is missing, unreadable or unusable.
    """
    from reactive_dsl.robot.choice import choose_robot
    from reactive_dsl.robot.facts import facts_for, scene_facts

    if config.path is None:
        return scene_facts()
    choice = choose_robot(config.path, config.tcp, config.elbow, config.camera)
    return facts_for(choice.robot, choice.scene)


__all__ = ["ReactiveDSLError", "RobotConfig", "configure", "load_facts"]
