"""Ground-truth "camera": detections projected from the object's true position, plus noise.

For ``--perception truth`` and for machines without offscreen rendering. It produces the same
:class:`~reactive_dsl.perception.detector.Detection` a rendered image would give (the exact
silhouette ellipse of the sphere, :meth:`PinholeCamera.sphere_image`) with the same timing as the
simulated camera: an image is captured every ``1 / rate_hz`` seconds (at the first control cycle
at or after the due time) and delivered ``latency_s`` after its capture, together with the
camera pose at capture time.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from reactive_dsl.errors import PerceptionError
from reactive_dsl.perception.camera import PinholeCamera, world_to_camera
from reactive_dsl.perception.detector import Detection
from reactive_dsl.perception.predictor import Frame

_EPS_T = 1e-9


class TruthSource:
    """Projected ground truth with configurable noise and the camera's rate and latency.

    Args:
        camera: Intrinsics of the simulated camera.
        object_radius: Sphere radius, m.
        rate_hz: Frame rate, Hz.
        latency_s: Delay between capture and delivery, s.
        pixel_noise_px: Standard deviation of the Gaussian noise on the centre ``(u, v)``, px.
        depth_noise_m: Standard deviation of the Gaussian noise on the range, m (it changes
            the apparent radius accordingly).
        dropout: Probability that a frame in which the object is visible has no detection.
        seed: Seed of the noise generator (``numpy.random.default_rng``).
        frame_timing: Optional callable ``(latency_s) -> (dropped, latency_s, stamp_error_s)``
            asked once per captured frame (a world's camera errors: dropped frames, latency
            jitter, an error on the capture time stamped on the frame).
    """

    def __init__(
        self,
        camera: PinholeCamera,
        object_radius: float,
        rate_hz: float = 30.0,
        latency_s: float = 0.05,
        pixel_noise_px: float = 0.0,
        depth_noise_m: float = 0.0,
        dropout: float = 0.0,
        seed: int | None = 0,
        frame_timing: Callable[[float], tuple[bool, float, float]] | None = None,
    ) -> None:
        if rate_hz <= 0.0 or latency_s < 0.0:
            raise PerceptionError(f"bad camera timing: rate {rate_hz} Hz, latency {latency_s} s")
        if not 0.0 <= dropout <= 1.0:
            raise PerceptionError(f"dropout must be a probability, got {dropout}")
        self.camera = camera
        self.object_radius = float(object_radius)
        self.period_s = 1.0 / float(rate_hz)
        self.latency_s = float(latency_s)
        self.pixel_noise_px = float(pixel_noise_px)
        self.depth_noise_m = float(depth_noise_m)
        self.dropout = float(dropout)
        self.rng = np.random.default_rng(seed)
        self._next_capture: float | None = None
        self._pending: deque[Frame] = deque()
        self._due: deque[float] = deque()
        self.frame_timing = frame_timing

    def detect(
        self, p_world: ArrayLike, cam_pos: ArrayLike, cam_rot: ArrayLike
    ) -> Detection | None:
        """The (noisy) detection an image taken now would give, without timing.

        Args:
            p_world: True object centre in the world, shape (3,), m.
            cam_pos: Camera origin in the world, shape (3,), m.
            cam_rot: World-from-camera rotation (OpenCV axes), shape (3, 3).

        Returns:
            The detection, or ``None`` if the sphere is behind the camera, around it, entirely
            outside the image, or the frame dropped out.
        """
        cam = self.camera
        p_cam = world_to_camera(p_world, cam_pos, cam_rot)
        rng_true = float(np.linalg.norm(p_cam))
        if p_cam[2] <= 0.0 or rng_true <= self.object_radius:
            return None
        if self.dropout > 0.0 and self.rng.random() < self.dropout:
            return None
        if self.depth_noise_m > 0.0:
            rng_noisy = max(
                rng_true + self.depth_noise_m * self.rng.standard_normal(),
                1.01 * self.object_radius,
            )
            p_cam = p_cam * (rng_noisy / rng_true)
        try:
            ell = cam.sphere_image(p_cam, self.object_radius)
        except PerceptionError:
            return None
        u, v = float(ell.u), float(ell.v)
        if self.pixel_noise_px > 0.0:
            u += self.pixel_noise_px * self.rng.standard_normal()
            v += self.pixel_noise_px * self.rng.standard_normal()
        # Axis-aligned half extents of the ellipse (radial axis a, cross axis b).
        du, dv = u - cam.cu, v - cam.cv
        rho = math.hypot(du, dv)
        eu, ev = (du / rho, dv / rho) if rho > 1e-9 else (1.0, 0.0)
        a, b = ell.radius_px, ell.minor_px
        hu = math.sqrt((a * eu) ** 2 + (b * ev) ** 2)
        hv = math.sqrt((a * ev) ** 2 + (b * eu) ** 2)
        lo_u, hi_u, lo_v, hi_v = -0.5, cam.width - 0.5, -0.5, cam.height - 0.5
        vis_u = max(0.0, min(u + hu, hi_u) - max(u - hu, lo_u)) / (2.0 * hu)
        vis_v = max(0.0, min(v + hv, hi_v) - max(v - hv, lo_v)) / (2.0 * hv)
        visible = vis_u * vis_v  # bounding-box approximation of the visible fraction
        if visible <= 0.0:
            return None
        touches = u - hu < lo_u or u + hu > hi_u or v - hv < lo_v or v + hv > hi_v
        return Detection(u, v, float(a), visible * math.pi * a * b, touches, visible)

    def step(
        self, t: float, p_world: ArrayLike, cam_pos: ArrayLike, cam_rot: ArrayLike
    ) -> Frame | None:
        """Advance to control time ``t``; capture if a frame is due, deliver one if ready.

        Call it every control cycle with the true object position and camera pose at ``t``.

        Args:
            t: Current time, s.
            p_world: True object centre in the world at ``t``, shape (3,), m.
            cam_pos: Camera origin in the world at ``t``, shape (3,), m.
            cam_rot: World-from-camera rotation (OpenCV axes) at ``t``, shape (3, 3).

        Returns:
            The oldest frame whose latency has elapsed (at most one per call; feed it to
            :meth:`TargetEstimator.add_frame` as ``add_frame(*frame)``), else ``None``.
        """
        t = float(t)
        if self._next_capture is None:
            self._next_capture = t
        if t >= self._next_capture - _EPS_T:
            dropped, latency, stamp_err = False, self.latency_s, 0.0
            if self.frame_timing is not None:
                dropped, latency, stamp_err = self.frame_timing(self.latency_s)
            if not dropped:
                det = self.detect(p_world, cam_pos, cam_rot)
                pos = np.array(cam_pos, dtype=np.float64).reshape(3)
                rot = np.array(cam_rot, dtype=np.float64).reshape(3, 3)
                due = t + latency
                i = len(self._due)  # keep delivery order (jitter may reorder frames)
                while i > 0 and self._due[i - 1] > due:
                    i -= 1
                self._pending.insert(i, Frame(t + stamp_err, det, pos, rot))
                self._due.insert(i, due)
            while self._next_capture <= t + _EPS_T:
                self._next_capture += self.period_s
        if self._pending and t >= self._due[0] - _EPS_T:
            self._due.popleft()
            return self._pending.popleft()
        return None
