"""Paths and frame names of the bundled assets (shipped in the wheel under ``robot/assets``).

The bundled scene's own names live here and nowhere else: the runtime reads frames through the
mapping a robot was loaded with (:attr:`reactive_dsl.robot.Robot.frame_names`).
"""

from __future__ import annotations

from pathlib import Path

ASSETS_DIR = Path(__file__).resolve().parent / "assets"
#: Whole scene: arm (included), table, orange, cameras, keyframe ``home``. MuJoCo loads this.
SCENE_PATH = ASSETS_DIR / "scene.xml"
#: The arm alone (what Pinocchio can parse directly).
ARM_PATH = ASSETS_DIR / "panda_arm.xml"
#: The world without an arm (floor, table, orange, external camera): a URDF arm goes in it.
WORLD_PATH = ASSETS_DIR / "world.xml"
#: Role -> the bundled scene's frame (all sites).
BUNDLED_FRAMES = {"tcp": "tcp", "elbow": "elbow", "camera": "camera"}
