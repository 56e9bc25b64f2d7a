"""Paths of the bundled assets (shipped inside the wheel under ``reactive_dsl/robot/assets``)."""

from __future__ import annotations

from pathlib import Path

ASSETS_DIR = Path(__file__).resolve().parent / "assets"
#: Whole scene: arm (included), table, orange, cameras, keyframe ``home``. MuJoCo loads this.
SCENE_PATH = ASSETS_DIR / "scene.xml"
#: The arm alone (what Pinocchio can parse directly).
ARM_PATH = ASSETS_DIR / "panda_arm.xml"
#: How outputs name the bundled arm (``summary.json`` → ``robot.name``).
BUNDLED_ROBOT_NAME = "bundled 7-DOF arm"
