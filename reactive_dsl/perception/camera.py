"""Pinhole camera in the OpenCV convention and the exact image of a sphere (paper eq. (30)).

Camera frame: ``x`` right, ``y`` down, ``z`` along the optical axis (OpenCV). A point
``p_cam = (x, y, z)`` with ``z > 0`` maps to pixel ``u = f x / z + c_u``, ``v = f y / z + c_v``.
Eq. (30) of the paper writes the same projection with ``e = -λ x / z + e_max / 2`` in a frame
whose ``x`` and ``y`` point the other way; the two agree up to that axis flip.

Pixel coordinates are *pixel-index* coordinates, as OpenCV's moments use them: the centre of
pixel ``(col, row)`` is at ``(u, v) = (col, row)``. MuJoCo renders an OpenGL frustum whose
optical axis passes through the middle of the image, i.e. at ``((W - 1) / 2, (H - 1) / 2)`` in
these coordinates (checked by rendering a sphere on the axis of a 320 x 240 camera: the blob's
centroid was (159.5, 119.5)). MuJoCo's ``fovy`` is the full *vertical* field of view and its
pixels are square, so ``f = (H / 2) / tan(fovy / 2)`` for both axes.

MuJoCo's own camera frame is ``x`` right, ``y`` up, ``z`` backwards; a MuJoCo ``cam_xmat``
becomes the OpenCV world-from-camera rotation through :func:`mujoco_to_opencv_rotation`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from reactive_dsl.errors import PerceptionError

FloatArray = NDArray[np.float64]

_MJ_TO_CV = np.diag([1.0, -1.0, -1.0])


def mujoco_to_opencv_rotation(cam_xmat: ArrayLike) -> FloatArray:
    """Convert MuJoCo's camera orientation to the OpenCV world-from-camera rotation.

    Args:
        cam_xmat: MuJoCo ``data.cam_xmat[i]``, shape (9,) or (3, 3): world-from-camera with
            the camera looking along its ``-z`` and ``y`` up.

    Returns:
        World-from-camera rotation, shape (3, 3), columns = OpenCV camera axes (x right,
        y down, z forward) in world coordinates.
    """
    return np.asarray(cam_xmat, dtype=np.float64).reshape(3, 3) @ _MJ_TO_CV


class SphereImage(NamedTuple):
    """Exact silhouette of a sphere under a pinhole camera (an ellipse).

    Attributes:
        u: Ellipse centre, column (px). Off the optical axis this lies slightly *outside*
            the projection of the sphere's centre.
        v: Ellipse centre, row (px).
        radius_px: Semi-axis along the radial direction (from the principal point through
            the centre), px. On the optical axis this is the plain apparent radius.
        minor_px: Semi-axis across the radial direction, px.
    """

    u: float
    v: float
    radius_px: float
    minor_px: float


@dataclass(frozen=True)
class PinholeCamera:
    """An ideal pinhole camera with square pixels, principal point at the image centre.

    Args:
        width: Image width, px.
        height: Image height, px.
        fovy_deg: Full vertical field of view, degrees (MuJoCo's ``fovy``).

    Attributes:
        f: Focal length, px (``λ`` of eq. (30)).
        cu: Principal point column, px (``(width - 1) / 2``).
        cv: Principal point row, px (``(height - 1) / 2``).
    """

    width: int
    height: int
    fovy_deg: float

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise PerceptionError(f"image size must be positive, got {self.width}x{self.height}")
        if not 0.0 < self.fovy_deg < 180.0:
            raise PerceptionError(f"fovy must lie in (0, 180) degrees, got {self.fovy_deg}")

    @property
    def f(self) -> float:
        """Focal length in pixels, ``(H / 2) / tan(fovy / 2)``."""
        return 0.5 * self.height / math.tan(math.radians(self.fovy_deg) / 2.0)

    @property
    def cu(self) -> float:
        """Principal point column in pixel-index coordinates, px."""
        return 0.5 * (self.width - 1)

    @property
    def cv(self) -> float:
        """Principal point row in pixel-index coordinates, px."""
        return 0.5 * (self.height - 1)

    def project(self, p_cam: ArrayLike) -> tuple[float, float]:
        """Project a point given in the camera frame (eq. (30), OpenCV axes).

        Args:
            p_cam: Point in the camera frame, shape (3,), m; ``z`` must be positive.

        Returns:
            ``(u, v)`` in px (may lie outside the image).

        Raises:
            PerceptionError: If the point is not in front of the camera.
        """
        x, y, z = (float(c) for c in np.asarray(p_cam, dtype=np.float64).reshape(3))
        if z <= 0.0:
            raise PerceptionError(f"point is not in front of the camera (z = {z:.4g} m)")
        return self.f * x / z + self.cu, self.f * y / z + self.cv

    def back_project(self, u: float, v: float, depth: float) -> FloatArray:
        """Point in the camera frame at pixel ``(u, v)`` and depth ``z``.

        Args:
            u: Column, px.
            v: Row, px.
            depth: Coordinate ``z`` along the optical axis (not the range), m.

        Returns:
            Point in the camera frame, shape (3,), m.
        """
        return np.array(
            [(u - self.cu) * depth / self.f, (v - self.cv) * depth / self.f, depth],
            dtype=np.float64,
        )

    def project_world(
        self, p_world: ArrayLike, cam_pos: ArrayLike, cam_rot: ArrayLike
    ) -> tuple[float, float]:
        """Project a world point through a camera pose: :meth:`project` of :func:`world_to_camera`.

        Args:
            p_world: Point in the world, shape (3,), m.
            cam_pos: Camera origin in the world, shape (3,), m.
            cam_rot: World-from-camera rotation (OpenCV axes), shape (3, 3).

        Returns:
            ``(u, v)`` in px.
        """
        return self.project(world_to_camera(p_world, cam_pos, cam_rot))

    def in_image(self, u: float, v: float, margin_px: float = 0.0) -> bool:
        """Whether pixel ``(u, v)`` lies inside the image shrunk by ``margin_px`` on every side."""
        return (
            -0.5 + margin_px <= u <= self.width - 0.5 - margin_px
            and -0.5 + margin_px <= v <= self.height - 0.5 - margin_px
        )

    def sphere_image(self, p_cam: ArrayLike, radius: float) -> SphereImage:
        """Exact image of a sphere: the ellipse cut from the image plane by its tangent cone.

        The cone from the optical centre has half-angle ``α = asin(R / D)`` (``D`` the range
        to the sphere's centre) around the ray at angle ``θ`` from the optical axis. Its
        radial extreme rays are at ``θ ± α``, so the ellipse spans ``f tan(θ - α)`` to
        ``f tan(θ + α)`` from the principal point along the radial direction; the cross
        semi-axis is ``f sin α / sqrt(cos²α - sin²θ)``. See ``docs/perception.md``.

        Args:
            p_cam: Sphere centre in the camera frame, shape (3,), m.
            radius: Sphere radius ``R``, m.

        Returns:
            The silhouette ellipse (px).

        Raises:
            PerceptionError: If the camera is inside the sphere or the silhouette is not a
                bounded ellipse (the sphere reaches behind the image plane's horizon).
        """
        p = np.asarray(p_cam, dtype=np.float64).reshape(3)
        rng = float(np.linalg.norm(p))
        if rng <= radius:
            raise PerceptionError(f"camera is inside the sphere (range {rng:.4g} m)")
        alpha = math.asin(radius / rng)
        rho = math.hypot(p[0], p[1])
        theta = math.atan2(rho, p[2])
        if theta + alpha >= 0.5 * math.pi:
            raise PerceptionError("sphere silhouette is unbounded (sphere beside the camera)")
        lo = self.f * math.tan(theta - alpha)
        hi = self.f * math.tan(theta + alpha)
        centre = 0.5 * (lo + hi)
        semi = 0.5 * (hi - lo)
        cross = self.f * math.sin(alpha) / math.sqrt(math.cos(alpha) ** 2 - math.sin(theta) ** 2)
        if rho > 0.0:
            cu_dir, cv_dir = float(p[0]) / rho, float(p[1]) / rho
        else:
            cu_dir, cv_dir = 1.0, 0.0
        return SphereImage(
            float(self.cu + centre * cu_dir), float(self.cv + centre * cv_dir), semi, cross
        )

    def sphere_from_image(self, u: float, v: float, radius_px: float, radius: float) -> FloatArray:
        """Invert :meth:`sphere_image`: sphere centre from its silhouette's centre and radial axis.

        With ``ρ`` the distance of the ellipse centre from the principal point and ``a`` its
        radial semi-axis, ``θ ± α = atan((ρ ± a) / f)``; the range is ``D = R / sin α`` (not
        ``f R / r``, which is only the small-angle, on-axis limit) and the centre lies at
        ``D (sin θ cos φ, sin θ sin φ, cos θ)``, ``φ`` the azimuth of ``(u, v)``.

        Args:
            u: Ellipse centre column, px.
            v: Ellipse centre row, px.
            radius_px: Radial semi-axis ``a``, px (must be positive).
            radius: Sphere radius ``R``, m.

        Returns:
            Sphere centre in the camera frame, shape (3,), m.

        Raises:
            PerceptionError: If ``radius_px`` is not positive.
        """
        if not radius_px > 0.0:
            raise PerceptionError(f"apparent radius must be positive, got {radius_px}")
        du, dv = u - self.cu, v - self.cv
        rho = math.hypot(du, dv)
        t_hi = math.atan((rho + radius_px) / self.f)
        t_lo = math.atan((rho - radius_px) / self.f)
        theta = 0.5 * (t_hi + t_lo)
        alpha = 0.5 * (t_hi - t_lo)
        rng = radius / math.sin(alpha)
        if rho > 0.0:
            cu_dir, cv_dir = du / rho, dv / rho
        else:
            cu_dir, cv_dir = 1.0, 0.0
        s = math.sin(theta)
        return np.array(
            [rng * s * cu_dir, rng * s * cv_dir, rng * math.cos(theta)], dtype=np.float64
        )


def world_to_camera(p_world: ArrayLike, cam_pos: ArrayLike, cam_rot: ArrayLike) -> FloatArray:
    """Express a world point in the camera frame: ``R^T (p_world - cam_pos)``.

    Args:
        p_world: Point in the world, shape (3,), m.
        cam_pos: Camera origin in the world, shape (3,), m.
        cam_rot: World-from-camera rotation (OpenCV axes), shape (3, 3).

    Returns:
        The point in the camera frame, shape (3,), m.
    """
    R = np.asarray(cam_rot, dtype=np.float64).reshape(3, 3)
    d = np.asarray(p_world, dtype=np.float64).reshape(3) - np.asarray(cam_pos, dtype=np.float64)
    return R.T @ d


def camera_to_world(p_cam: ArrayLike, cam_pos: ArrayLike, cam_rot: ArrayLike) -> FloatArray:
    """Express a camera-frame point in the world: ``cam_pos + R p_cam``.

    Args:
        p_cam: Point in the camera frame, shape (3,), m.
        cam_pos: Camera origin in the world, shape (3,), m.
        cam_rot: World-from-camera rotation (OpenCV axes), shape (3, 3).

    Returns:
        The point in the world, shape (3,), m.
    """
    R = np.asarray(cam_rot, dtype=np.float64).reshape(3, 3)
    return np.asarray(cam_pos, dtype=np.float64).reshape(3) + R @ np.asarray(
        p_cam, dtype=np.float64
    ).reshape(3)
