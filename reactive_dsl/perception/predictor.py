"""Latency-compensating target estimator: camera frames at 30 Hz in, world estimates at 250 Hz out.

The paper (section 6) extrapolates the camera's ~30 fps object pose to the 4 ms control rate.
We filter the object's *world* position with a constant-velocity Kalman filter whose
measurement noise comes from the pixel and apparent-radius noise through the camera geometry
(so a depth-poor measurement mainly corrects the bearing). Each frame enters at its *capture*
time with the camera pose of that instant, whatever the delay before it arrives; the estimate at
a control cycle ``t`` is the filtered state extrapolated from the last capture time to ``t``.
That is the latency compensation: the controller projects this world estimate through the
*current* camera pose itself (eqs. (30)–(33)), so the robot's own motion during the latency
never enters the estimate.

Motion is reported only when the filter is sure of it: the filtered velocity is used (for the
extrapolation and as the target's velocity) once it is significant, ``v̂ᵀ P_v⁻¹ v̂`` above the
99 % chi-square quantile, and is zero before. A resting object (the usual target) then gets no
velocity made of pixel noise, bias drift and the first frames' depth error, which the
extrapolation over the camera's latency turned into image-point errors of 10–15 px under a
push with no detector error at all; a moving one is tracked as before once its velocity
stands out of the noise (a few frames).

Loss: ``lost`` is True once more than ``grace_s`` has passed since the capture of the last
accepted detection (or since the estimator started, if it never had one); from then on the
estimate is not ``valid`` and the position stops moving. Before the first detection there is no
position at all (``valid`` False, position NaN). A detection after a loss restarts the track.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from reactive_dsl.errors import PerceptionError
from reactive_dsl.perception.camera import PinholeCamera
from reactive_dsl.perception.detector import Detection, measure

FloatArray = NDArray[np.float64]

#: 99.9 % quantile of the chi-square distribution with 3 degrees of freedom (innovation gate).
CHI2_3DOF_999 = 16.27
#: 99 % quantile of the same: a velocity estimate this far from zero (in its own covariance)
#: is motion, not noise.
CHI2_3DOF_99 = 11.34


class Frame(NamedTuple):
    """One camera frame's worth of perception, as :meth:`TargetEstimator.add_frame` takes it.

    Attributes:
        t_capture: Capture time of the image, s.
        detection: The detection, or ``None`` if the target was not found.
        cam_pos: Camera origin in the world at capture time, shape (3,), m.
        cam_rot: World-from-camera rotation (OpenCV axes) at capture time, shape (3, 3).
    """

    t_capture: float
    detection: Detection | None
    cam_pos: FloatArray
    cam_rot: FloatArray


class TargetEstimate(NamedTuple):
    """The object's estimated world state at one control cycle.

    The arrays belong to the estimator and are overwritten by its next :meth:`estimate`
    call; copy them to keep them.

    Attributes:
        position: Object centre in the world, shape (3,), m (NaN before the first detection).
        velocity: Object velocity in the world, shape (3,), m/s (zero when not valid).
        age_s: Time since the capture of the last accepted detection, s (``inf`` if none).
        valid: A position is available and the target is not lost.
        lost: No accepted detection for longer than the grace period.
    """

    position: FloatArray
    velocity: FloatArray
    age_s: float
    valid: bool
    lost: bool


class TargetEstimator:
    """Constant-velocity Kalman filter on the object's world position, extrapolated per cycle.

    Args:
        camera: Intrinsics of the detections.
        object_radius: Known sphere radius, m.
        grace_s: Time without an accepted detection after which the target is lost, s.
            Default 0.5 s: 15 frames at 30 Hz, long enough to ride out a few missed or
            rejected frames, short enough that the controller never steers for long on
            extrapolation alone.
        pixel_sigma_px: Standard deviation of the detected centre, px. Default 1 px, a real
            blob detector's centroid noise (the `within` errors: ±2 px uniform, σ 1.15 px).
            It was 0.5 px, our rendered detector's: against a real camera's noise and drifting
            bias the gate then rejected good detections, the track restarted and its first
            frames' velocity threw the image point 20 px off (one of 200 randomized
            episodes lost the target so; with 1 px none did on three seeds but the ones
            that touched the table).
        radius_sigma_px: Standard deviation of the detected apparent radius, px.
        border_inflation: Factor on both sigmas for detections cut by the image border.
        accel_psd: Power spectral density of the white-acceleration process noise, m²/s³.
            The default 1e-3 smooths the velocity of a slowly moving object (mean error
            ~1 mm at 0.1 m/s with 0.3 px / 2 mm noise); raise it for faster manoeuvres.
        gate_chi2: Innovation gate (squared Mahalanobis distance, 3 dof); a measurement
            beyond it is rejected as an outlier.
        motion_chi2: Significance of the filtered velocity (squared Mahalanobis distance
            from zero, 3 dof) above which the object counts as moving; 0 always uses it.
        max_rejections: After this many consecutive rejected detections the track restarts
            at the newest one (the object really moved, e.g. it was knocked away).
        t_start: Start time of the estimator, s; by default the first time it is called.
    """

    def __init__(
        self,
        camera: PinholeCamera,
        object_radius: float,
        grace_s: float = 0.5,
        pixel_sigma_px: float = 1.0,
        radius_sigma_px: float = 0.3,
        border_inflation: float = 3.0,
        accel_psd: float = 1e-3,
        gate_chi2: float = CHI2_3DOF_999,
        motion_chi2: float = CHI2_3DOF_99,
        max_rejections: int = 3,
        t_start: float | None = None,
    ) -> None:
        if object_radius <= 0.0:
            raise PerceptionError(f"object radius must be positive, got {object_radius}")
        if grace_s <= 0.0:
            raise PerceptionError(f"grace period must be positive, got {grace_s}")
        self.camera = camera
        self.object_radius = float(object_radius)
        self.grace_s = float(grace_s)
        self.pixel_sigma_px = float(pixel_sigma_px)
        self.radius_sigma_px = float(radius_sigma_px)
        self.border_inflation = float(border_inflation)
        self.accel_psd = float(accel_psd)
        self.gate_chi2 = float(gate_chi2)
        self.motion_chi2 = float(motion_chi2)
        self.max_rejections = int(max_rejections)
        self._x = np.zeros(6)
        self._P = np.zeros((6, 6))
        self._F = np.eye(6)
        self._Q = np.zeros((6, 6))
        self._pos_out = np.full(3, np.nan)
        self._vel_out = np.zeros(3)
        self._vel_state = np.zeros(3)
        self.reset(t_start)

    # ------------------------------------------------------------------ state handling
    def reset(self, t_start: float | None = None) -> None:
        """Forget the track (no position until the next detection).

        Args:
            t_start: Time from which the grace period runs before a first detection, s.
        """
        self._has_track = False
        self._t_state = -math.inf
        self._t_last_frame = -math.inf
        self._t_start = t_start
        self._rejections = 0
        self._pos_out.fill(np.nan)
        self._vel_out.fill(0.0)
        self._vel_state.fill(0.0)
        self.n_accepted = 0
        self.n_rejected = 0
        self.n_missed = 0

    @property
    def has_track(self) -> bool:
        """Whether a detection was ever accepted since the last reset."""
        return self._has_track

    @property
    def last_detection_time(self) -> float:
        """Capture time of the last accepted detection, s (``-inf`` if none)."""
        return self._t_state

    def _measurement_cov(
        self, det: Detection, p_cam: FloatArray, cam_rot: FloatArray
    ) -> FloatArray:
        """Measurement covariance in the world, m², from the pixel and radius noise."""
        f = self.camera.f
        rng = float(np.linalg.norm(p_cam))
        k = self.border_inflation if det.touches_border else 1.0
        sig_lat = k * self.pixel_sigma_px * rng / f
        sig_rng = k * self.radius_sigma_px * rng * rng / (f * self.object_radius)
        d = p_cam / rng
        # Lateral noise in the plane orthogonal to the line of sight, range noise along it.
        cov_cam = sig_lat**2 * (np.eye(3) - np.outer(d, d)) + sig_rng**2 * np.outer(d, d)
        return cam_rot @ cov_cam @ cam_rot.T

    def _start_track(self, t: float, z: FloatArray, Rm: FloatArray) -> None:
        self._x[:3] = z
        self._x[3:] = 0.0
        self._P.fill(0.0)
        self._P[:3, :3] = Rm
        self._P[3:, 3:] = np.eye(3)  # (1 m/s)² prior: the object may be moving
        self._has_track = True
        self._rejections = 0

    def add_frame(
        self,
        t_capture: float,
        detection: Detection | None,
        cam_pos: ArrayLike,
        cam_rot: ArrayLike,
    ) -> bool:
        """Feed one camera frame (call it when the frame *arrives*, with its capture time).

        Args:
            t_capture: Capture time of the image, s. Frames not newer than the last one
                are ignored.
            detection: The detection in that image, or ``None`` if the target was not seen.
            cam_pos: Camera origin in the world at capture time, shape (3,), m.
            cam_rot: World-from-camera rotation (OpenCV axes) at capture time, shape (3, 3).

        Returns:
            Whether the frame's detection was accepted into the track.
        """
        t = float(t_capture)
        if self._t_start is None:
            self._t_start = t
        if t <= self._t_last_frame:
            return False
        self._t_last_frame = t
        if detection is None:
            self.n_missed += 1
            return False
        R = np.asarray(cam_rot, dtype=np.float64).reshape(3, 3)
        m = measure(detection, self.camera, self.object_radius, cam_pos, R, t)
        Rm = self._measurement_cov(detection, m.p_cam, R)
        if not self._has_track or t - self._t_state > self.grace_s:
            self._start_track(t, m.p_world, Rm)
            return self._accept(t)
        dt = t - self._t_state
        F, Q = self._F, self._Q
        F[:3, 3:] = dt * np.eye(3)
        q = self.accel_psd
        Q[:3, :3] = (q * dt**3 / 3.0) * np.eye(3)
        Q[:3, 3:] = Q[3:, :3] = (q * dt**2 / 2.0) * np.eye(3)
        Q[3:, 3:] = (q * dt) * np.eye(3)
        x_pred = F @ self._x
        P_pred = F @ self._P @ F.T + Q
        y = m.p_world - x_pred[:3]
        S = P_pred[:3, :3] + Rm
        d2 = float(y @ np.linalg.solve(S, y))
        if d2 > self.gate_chi2:
            self._rejections += 1
            self.n_rejected += 1
            if self._rejections >= self.max_rejections:
                self._start_track(t, m.p_world, Rm)
                return self._accept(t)
            return False
        K = np.linalg.solve(S, P_pred[:3, :]).T  # (6, 3); S and P symmetric
        self._x = x_pred + K @ y
        self._P = P_pred - K @ P_pred[:3, :]
        self._P = 0.5 * (self._P + self._P.T)
        self._rejections = 0
        return self._accept(t)

    def _accept(self, t: float) -> bool:
        self._t_state = t
        v = self._x[3:]
        Pv = self._P[3:, 3:]
        try:
            moving = float(v @ np.linalg.solve(Pv, v)) > self.motion_chi2
        except np.linalg.LinAlgError:  # a singular velocity covariance: certain of it
            moving = True
        if moving:
            self._vel_state[:] = v
        else:
            self._vel_state.fill(0.0)
        self.n_accepted += 1
        return True

    def estimate(self, t: float) -> TargetEstimate:
        """The object's world state extrapolated to time ``t`` (cheap: call it every cycle).

        Args:
            t: Current control time, s.

        Returns:
            The estimate; its arrays are reused by the next call.
        """
        if self._t_start is None:
            self._t_start = t
        if not self._has_track:
            return TargetEstimate(
                self._pos_out, self._vel_out, math.inf, False, t - self._t_start > self.grace_s
            )
        age = t - self._t_state
        if age > self.grace_s:
            # Lost: hold the last extrapolated position, claim no velocity.
            np.multiply(self._vel_state, self.grace_s, out=self._pos_out)
            self._pos_out += self._x[:3]
            self._vel_out.fill(0.0)
            return TargetEstimate(self._pos_out, self._vel_out, age, False, True)
        np.multiply(self._vel_state, age, out=self._pos_out)
        self._pos_out += self._x[:3]
        self._vel_out[:] = self._vel_state
        return TargetEstimate(self._pos_out, self._vel_out, age, True, False)

    def covariance(self) -> FloatArray:
        """Covariance of the filtered state ``[p; v]`` at the last detection, shape (6, 6)."""
        return self._P.copy()
