"""Colour-blob detector for the orange target and its conversion to a 3D measurement.

Pipeline per frame (OpenCV, paper section 6: "off-the-shelf OpenCV, ~30 fps"): RGB -> HSV,
threshold a bright orange, morphological opening (speckle) and closing (specular highlight
holes), largest external contour, area and roundness gates, then the silhouette ellipse:

* a blob inside the image: centroid and second moments of the *filled* contour's pixels; the
  radial semi-axis is ``a = 2 sqrt(μ_rr - 1/12)`` (``μ_rr`` the central second moment along the
  direction from the principal point, ``1/12`` px² the pixel's own spread);
* a blob cut by the image border (``touches_border``): the sphere's tangent cone is fitted to
  the contour points that are *not* on the border (linear least squares, exact for a sphere,
  on the consensus of a RANSAC so that an occluder's edge, e.g. the gripper's fingers, is
  left out),
  and the ellipse is re-derived from that cone, so the depth does not collapse with the visible
  area. The fit is still less certain than a full blob; consumers weigh it accordingly
  (:class:`~reactive_dsl.perception.predictor.TargetEstimator` inflates its noise).

Depth uses the exact cone relation of :meth:`PinholeCamera.sphere_from_image`
(``D = R / sin α``), not the small-angle ``f R / r``; see ``docs/perception.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from reactive_dsl.errors import PerceptionError
from reactive_dsl.perception.camera import PinholeCamera, SphereImage, camera_to_world

FloatArray = NDArray[np.float64]


class Detection(NamedTuple):
    """One blob in one image (px).

    Attributes:
        u: Silhouette-ellipse centre, column, px (pixel-index coordinates).
        v: Silhouette-ellipse centre, row, px.
        radius_px: Silhouette semi-axis along the radial direction, px (the apparent radius).
        area: Visible blob area, px².
        touches_border: The blob is cut by the image border: ``(u, v, radius_px)`` come from a
            cone fit to the visible arc and are less certain (depth above all).
        confidence: Visible fraction of the expected silhouette area, in [0, 1]
            (about 1 for a whole blob, lower when cut by the border).
    """

    u: float
    v: float
    radius_px: float
    area: float
    touches_border: bool
    confidence: float


class TargetMeasurement(NamedTuple):
    """A detection turned into the object's position at the capture time.

    Attributes:
        t_capture: Capture time of the image, s.
        p_cam: Sphere centre in the camera frame (OpenCV axes), shape (3,), m.
        p_world: Sphere centre in the world, shape (3,), m.
        detection: The detection it came from.
    """

    t_capture: float
    p_cam: FloatArray
    p_world: FloatArray
    detection: Detection


def measure(
    detection: Detection,
    camera: PinholeCamera,
    object_radius: float,
    cam_pos: ArrayLike,
    cam_rot: ArrayLike,
    t_capture: float = 0.0,
) -> TargetMeasurement:
    """Turn a detection into the sphere's position in the camera frame and in the world.

    Args:
        detection: A blob from :meth:`ColorBlobDetector.detect` or a truth source.
        camera: Intrinsics of the image.
        object_radius: Known sphere radius ``R``, m.
        cam_pos: Camera origin in the world *at capture time*, shape (3,), m.
        cam_rot: World-from-camera rotation (OpenCV axes) at capture time, shape (3, 3).
        t_capture: Capture time, s (carried through).

    Returns:
        The measurement.
    """
    p_cam = camera.sphere_from_image(detection.u, detection.v, detection.radius_px, object_radius)
    return TargetMeasurement(
        float(t_capture), p_cam, camera_to_world(p_cam, cam_pos, cam_rot), detection
    )


def fit_sphere_cone(points_uv: ArrayLike, camera: PinholeCamera) -> tuple[FloatArray, float] | None:
    """Fit the tangent cone of a sphere to silhouette points (linear, exact for a sphere).

    Every silhouette ray ``d_i`` (unit) makes the angle ``α`` with the centre direction ``c``:
    ``d_i · c = cos α``. With ``w = c / cos α`` this is ``d_i · w = 1``, linear in ``w``.

    Args:
        points_uv: Silhouette points, shape (N, 2), px, ``N >= 3``.
        camera: Intrinsics.

    Returns:
        ``(c, alpha)``: unit centre direction in the camera frame, shape (3,), and the cone
        half-angle, rad; ``None`` if the points do not determine a cone.
    """
    pts = np.asarray(points_uv, dtype=np.float64).reshape(-1, 2)
    if pts.shape[0] < 3:
        return None
    rays = np.empty((pts.shape[0], 3))
    rays[:, 0] = (pts[:, 0] - camera.cu) / camera.f
    rays[:, 1] = (pts[:, 1] - camera.cv) / camera.f
    rays[:, 2] = 1.0
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    w, _res, rank, _sv = np.linalg.lstsq(rays, np.ones(pts.shape[0]), rcond=None)
    norm_w = float(np.linalg.norm(w))
    if rank < 3 or norm_w <= 1.0 or w[2] <= 0.0:
        return None
    return w / norm_w, math.acos(1.0 / norm_w)


def fit_sphere_cone_robust(
    points_uv: ArrayLike,
    camera: PinholeCamera,
    tol_px: float = 1.5,
    iterations: int = 60,
    seed: int = 0,
) -> tuple[FloatArray, float] | None:
    """:func:`fit_sphere_cone` on the consensus of the points (RANSAC, then least squares).

    A border-cut blob's free arc is not all silhouette: where something in front of the
    sphere cuts it (the gripper's fingers in the image corners of an eye-in-hand camera), the
    contour follows the occluder, and a least-squares cone through those points is off by
    tens of pixels (measured: 16 px at the image corner, growing as the sphere left the
    image). Minimal fits of three points are scored by how many points lie within
    ``tol_px`` of their cone (the angular residual ``(d·c − cos α) / sin α`` times the focal
    length); the best consensus is refitted by least squares. Seeded: the same points give
    the same answer.

    Args:
        points_uv: Silhouette candidate points, shape (N, 2), px.
        camera: Intrinsics.
        tol_px: Inlier distance from the cone, px.
        iterations: Number of minimal fits tried.
        seed: Seed of the sampling.

    Returns:
        As :func:`fit_sphere_cone`, or ``None`` if no consensus of at least half the points
        (and 8 points) determines a cone.
    """
    pts = np.asarray(points_uv, dtype=np.float64).reshape(-1, 2)
    n = pts.shape[0]
    if n < 8:
        return None
    rays = np.empty((n, 3))
    rays[:, 0] = (pts[:, 0] - camera.cu) / camera.f
    rays[:, 1] = (pts[:, 1] - camera.cv) / camera.f
    rays[:, 2] = 1.0
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    tol = tol_px / camera.f
    rng = np.random.default_rng(seed)
    # all minimal fits at once, d_i · w = 1 for three points per trial (a trial that drew a
    # point twice is singular and left out)
    idx = rng.integers(0, n, (iterations, 3))
    A = rays[idx]  # (iterations, 3, 3)
    ok = np.abs(np.linalg.det(A)) > 1e-12
    if not ok.any():
        return None
    w = np.linalg.solve(A[ok], np.ones((int(ok.sum()), 3, 1)))[:, :, 0]
    nw = np.linalg.norm(w, axis=1)
    valid = (nw > 1.0) & (w[:, 2] > 0.0)
    if not valid.any():
        return None
    c = w[valid] / nw[valid, None]
    cos_a = 1.0 / nw[valid]
    sin_a = np.sqrt(np.maximum(1.0 - cos_a * cos_a, 1e-12))
    inliers = np.abs(rays @ c.T - cos_a) <= tol * sin_a  # (n, trials)
    counts = inliers.sum(axis=0)
    j = int(np.argmax(counts))
    best, best_count = inliers[:, j], int(counts[j])
    if best_count < max(8, n // 2):
        return None
    return fit_sphere_cone(pts[best], camera)


@dataclass
class ColorBlobDetector:
    """HSV colour segmentation of a bright orange sphere (RGB ``1 0.5 0`` renders at H ≈ 15).

    Args:
        camera: Intrinsics of the images (needed for the radial axis and the border fit).
        hsv_low: Lower HSV bound, OpenCV scale (H in [0, 180), S and V in [0, 255]).
        hsv_high: Upper HSV bound, same scale.
        min_area_px: Smallest accepted blob area, px² (the area gate).
        min_fill: Smallest accepted ratio of the blob's area to its minimum enclosing
            circle's area for a whole blob (the roundness gate; a disc gives about 1,
            an ellipse of axis ratio k gives 1/k).
        min_confidence: Smallest accepted visible fraction of the expected silhouette
            (border-cut blobs below it are rejected).
        kernel_px: Side of the square structuring element of the opening and closing, px.
        border_px: A blob whose bounding box comes this close to the image edge is treated
            as cut by the border, px.

    Attributes:
        last_mask: The cleaned binary mask of the last call (for debugging and reports).
    """

    camera: PinholeCamera
    hsv_low: tuple[int, int, int] = (5, 120, 25)
    hsv_high: tuple[int, int, int] = (30, 255, 255)
    min_area_px: float = 12.0
    min_fill: float = 0.55
    min_confidence: float = 0.1
    kernel_px: int = 3
    border_px: int = 1

    def __post_init__(self) -> None:
        self._lo = np.array(self.hsv_low, dtype=np.uint8)
        self._hi = np.array(self.hsv_high, dtype=np.uint8)
        self._kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (self.kernel_px,) * 2)
        shape = (self.camera.height, self.camera.width)
        self._hsv = np.empty((*shape, 3), dtype=np.uint8)
        self.last_mask = np.zeros(shape, dtype=np.uint8)
        self._tmp = np.zeros(shape, dtype=np.uint8)

    def detect(self, image_rgb: NDArray[np.uint8]) -> Detection | None:
        """Find the target in one RGB image.

        Args:
            image_rgb: Image, shape (H, W, 3), uint8, RGB order (MuJoCo's renderer output).

        Returns:
            The largest blob passing the gates, or ``None`` if there is none.

        Raises:
            PerceptionError: If the image does not match the camera's size.
        """
        cam = self.camera
        if image_rgb.shape != (cam.height, cam.width, 3):
            raise PerceptionError(
                f"image of shape {image_rgb.shape} does not match the camera "
                f"({cam.height}, {cam.width}, 3)"
            )
        cv2.cvtColor(image_rgb, cv2.COLOR_RGB2HSV, dst=self._hsv)
        cv2.inRange(self._hsv, self._lo, self._hi, dst=self._tmp)
        cv2.morphologyEx(self._tmp, cv2.MORPH_OPEN, self._kernel, dst=self._tmp)
        cv2.morphologyEx(self._tmp, cv2.MORPH_CLOSE, self._kernel, dst=self.last_mask)
        contours, _ = cv2.findContours(self.last_mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        if not contours:
            return None
        contour = max(contours, key=cv2.contourArea)
        x, y, w, h = cv2.boundingRect(contour)
        # Fill the contour so that specular highlights and noise holes count as blob pixels.
        roi = np.zeros((h, w), dtype=np.uint8)
        cv2.drawContours(roi, [contour], 0, 255, thickness=cv2.FILLED, offset=(-x, -y))
        m = cv2.moments(roi, binaryImage=True)
        area = float(m["m00"])
        if area < self.min_area_px:
            return None
        b = self.border_px
        touches = x < b or y < b or x + w > cam.width - b or y + h > cam.height - b
        if touches:
            return self._from_border_arc(contour, area)
        u = x + m["m10"] / area
        v = y + m["m01"] / area
        (_, _), r_enc = cv2.minEnclosingCircle(contour)
        if area < self.min_fill * math.pi * (r_enc + 0.5) ** 2:
            return None
        du, dv = u - cam.cu, v - cam.cv
        rho = math.hypot(du, dv)
        eu, ev = (du / rho, dv / rho) if rho > 1e-9 else (1.0, 0.0)
        mu_rr = (eu * eu * m["mu20"] + 2.0 * eu * ev * m["mu11"] + ev * ev * m["mu02"]) / area
        mu_tt = (ev * ev * m["mu20"] - 2.0 * eu * ev * m["mu11"] + eu * eu * m["mu02"]) / area
        a = 2.0 * math.sqrt(max(mu_rr - 1.0 / 12.0, 0.25))
        b_minor = 2.0 * math.sqrt(max(mu_tt - 1.0 / 12.0, 0.25))
        confidence = min(1.0, area / (math.pi * a * b_minor))
        return Detection(float(u), float(v), a, area, False, confidence)

    def _from_border_arc(self, contour: NDArray[np.int32], area: float) -> Detection | None:
        """Detection of a border-cut blob from the cone fitted to its free (inner) arc."""
        cam = self.camera
        pts = contour.reshape(-1, 2)
        b = self.border_px
        free = (
            (pts[:, 0] >= b)
            & (pts[:, 1] >= b)
            & (pts[:, 0] <= cam.width - 1 - b)
            & (pts[:, 1] <= cam.height - 1 - b)
        )
        arc = pts[free].astype(np.float64)
        if arc.shape[0] < 8:
            return None
        ell = self._cone_ellipse(arc)
        if ell is None:
            return None
        # Contour pixels are the blob's outermost pixels; the true edge is half a pixel further
        # out from the silhouette's centre. Shift the arc and fit again.
        out = arc - np.array([ell.u, ell.v])
        arc += 0.5 * out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-9)
        ell = self._cone_ellipse(arc)
        if ell is None:
            return None
        confidence = min(1.0, area / (math.pi * ell.radius_px * ell.minor_px))
        if confidence < self.min_confidence:
            return None
        return Detection(float(ell.u), float(ell.v), float(ell.radius_px), area, True, confidence)

    def _cone_ellipse(self, arc: FloatArray) -> SphereImage | None:
        """Silhouette ellipse of the sphere whose tangent cone best fits the arc points
        (robustly: points on an occluder's edge are left out)."""
        fit = fit_sphere_cone_robust(arc, self.camera)
        if fit is None:
            return None
        c, alpha = fit
        if not 0.0 < alpha < 0.5 * math.pi:
            return None
        try:
            return self.camera.sphere_image(c / math.sin(alpha), 1.0)  # cone's sphere for R = 1
        except PerceptionError:
            return None
