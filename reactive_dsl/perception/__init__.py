"""Perception: the target's position from the eye-in-hand camera, at the control rate.

``camera``: pinhole intrinsics (OpenCV axes) and the exact image of a sphere (eq. (30));
``detector``: HSV colour blob -> :class:`Detection` -> :class:`TargetMeasurement`;
``predictor``: :class:`TargetEstimator`, latency-compensated world estimate every cycle, loss;
``truth``: :class:`TruthSource`, projected ground truth with noise, same rate and latency.
This layer imports neither the simulator, the controller nor the language.
"""

from reactive_dsl.perception.camera import (
    PinholeCamera,
    SphereImage,
    camera_to_world,
    mujoco_to_opencv_rotation,
    world_to_camera,
)
from reactive_dsl.perception.detector import (
    ColorBlobDetector,
    Detection,
    TargetMeasurement,
    fit_sphere_cone,
    measure,
)
from reactive_dsl.perception.predictor import Frame, TargetEstimate, TargetEstimator
from reactive_dsl.perception.truth import TruthSource

__all__ = [
    "ColorBlobDetector",
    "Detection",
    "Frame",
    "PinholeCamera",
    "SphereImage",
    "TargetEstimate",
    "TargetEstimator",
    "TargetMeasurement",
    "TruthSource",
    "camera_to_world",
    "fit_sphere_cone",
    "measure",
    "mujoco_to_opencv_rotation",
    "world_to_camera",
]
