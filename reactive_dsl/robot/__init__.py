"""Robot model: the bundled Panda-like arm and scene, and the controller's Pinocchio model.

:class:`Robot` is built from the same MJCF MuJoCo loads (see ``docs/robot.md``).
"""

from reactive_dsl.robot.bundled import ARM_PATH, ASSETS_DIR, SCENE_PATH
from reactive_dsl.robot.camera import CameraIntrinsics
from reactive_dsl.robot.model import Robot

__all__ = ["ARM_PATH", "ASSETS_DIR", "SCENE_PATH", "CameraIntrinsics", "Robot"]
