"""Camera (or projected ground truth) -> detector -> estimator -> ``Measurements``, per cycle.

``camera``: every frame the simulator delivers (30 Hz, after its latency) goes through the
OpenCV detector; ``truth``: the true projection with pixel noise at the same rate and latency,
for tests and machines without rendering. Either way the controller sees only the estimator's
extrapolated world position, never the simulator's state.
"""

from __future__ import annotations

from typing import Any

from reactive_dsl.errors import PerceptionError
from reactive_dsl.perception.camera import PinholeCamera
from reactive_dsl.perception.detector import ColorBlobDetector
from reactive_dsl.perception.predictor import TargetEstimator
from reactive_dsl.perception.truth import TruthSource
from reactive_dsl.runtime.interpreter import Measurements

MODES = ("camera", "truth")


class PerceptionLoop:
    """Feeds one target's estimate into :class:`Measurements` every control cycle."""

    def __init__(self, mode: str, sim: Any, robot: Any, target: str, cfg: Any) -> None:
        if mode not in MODES:
            raise PerceptionError(f"unknown perception `{mode}`; use one of: {', '.join(MODES)}")
        if robot.camera is None:
            raise PerceptionError("the robot has no camera: use a point target")
        spec = robot.camera
        self.camera = PinholeCamera(spec.width, spec.height, spec.fovy_deg)
        self.sim = sim
        self.target = target
        radius = sim.object_radius(target)
        self.estimator = TargetEstimator(self.camera, radius)
        self.mode = mode
        #: The world's detector and camera-timing errors (``sim.errors``), or None.
        self.errors = getattr(sim, "errors", None)
        if mode == "truth":
            self.source = TruthSource(
                self.camera,
                radius,
                latency_s=cfg.camera_latency_s,
                pixel_noise_px=cfg.truth_noise_px,
                seed=cfg.seed,
                frame_timing=None if self.errors is None else self.errors.frame_timing,
            )
        else:
            self.detector = ColorBlobDetector(self.camera)

    def _corrupt(self, t: float, det: Any) -> Any:
        """The detection with the world's pixel bias, drift and noise (if any)."""
        if det is None or self.errors is None:
            return det
        u, v = self.errors.corrupt_pixel(t, det.u, det.v)
        return det._replace(u=u, v=v)

    def update(self, t: float, m: Measurements) -> None:
        """Advance to time ``t`` and write the target estimate into ``m``."""
        sim = self.sim
        if self.mode == "truth":
            cam_pos, cam_rot = sim.camera_pose()
            frame = self.source.step(t, sim.body_position(self.target), cam_pos, cam_rot)
            if frame is not None:
                det = self._corrupt(frame.t_capture, frame.detection)
                self.estimator.add_frame(frame.t_capture, det, frame.cam_pos, frame.cam_rot)
        else:
            cf = sim.camera_frame()
            if cf is not None:
                det = self._corrupt(cf.t_capture, self.detector.detect(cf.image))
                self.estimator.add_frame(cf.t_capture, det, cf.cam_pos, cf.cam_rot)
        est = self.estimator.estimate(t)
        m.target_position = est.position
        m.target_velocity = est.velocity
        m.target_valid = est.valid
        m.target_lost = est.lost
        m.target_source = self.mode
