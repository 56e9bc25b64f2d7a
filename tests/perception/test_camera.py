"""Pinhole geometry: projection conventions and the exact image of a sphere."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from reactive_dsl.errors import PerceptionError
from reactive_dsl.perception import (
    PinholeCamera,
    camera_to_world,
    mujoco_to_opencv_rotation,
    world_to_camera,
)

CAM = PinholeCamera(320, 240, 45.0)


def test_intrinsics_follow_mujoco_fovy_and_pixel_centres() -> None:
    assert CAM.f == pytest.approx(120.0 / math.tan(math.radians(22.5)))
    assert (CAM.cu, CAM.cv) == (159.5, 119.5)
    # A point on the top edge of the vertical FOV images at the top edge of the image.
    z = 1.0
    y = -z * math.tan(math.radians(22.5))
    assert CAM.project([0.0, y, z])[1] == pytest.approx(-0.5)


def test_project_back_project_roundtrip_and_axes() -> None:
    u, v = CAM.project([0.1, 0.05, 0.5])
    assert u > CAM.cu and v > CAM.cv  # x right, y down
    np.testing.assert_allclose(CAM.back_project(u, v, 0.5), [0.1, 0.05, 0.5], atol=1e-12)
    with pytest.raises(PerceptionError):
        CAM.project([0.0, 0.0, -1.0])


def test_world_camera_transforms_are_inverse() -> None:
    rng = np.random.default_rng(3)
    q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    R = q * np.sign(np.linalg.det(q))
    pos, p = rng.standard_normal(3), rng.standard_normal(3)
    np.testing.assert_allclose(camera_to_world(world_to_camera(p, pos, R), pos, R), p, atol=1e-12)
    mj = R @ np.diag([1.0, -1.0, -1.0])
    np.testing.assert_allclose(mujoco_to_opencv_rotation(mj.ravel()), R, atol=1e-12)


def _silhouette_points(p: np.ndarray, radius: float, n: int = 720) -> np.ndarray:
    """Brute force: project the sphere's rim (tangent points of the cone) to pixels."""
    rng = np.linalg.norm(p)
    c = p / rng
    alpha = math.asin(radius / rng)
    a = np.cross(c, [0.0, 1.0, 0.0]) if abs(c[1]) < 0.9 else np.cross(c, [1.0, 0.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(c, a)
    phi = np.linspace(0, 2 * math.pi, n, endpoint=False)
    rays = math.cos(alpha) * c + math.sin(alpha) * (
        np.cos(phi)[:, None] * a + np.sin(phi)[:, None] * b
    )
    return np.column_stack(
        [CAM.f * rays[:, 0] / rays[:, 2] + CAM.cu, CAM.f * rays[:, 1] / rays[:, 2] + CAM.cv]
    )


@settings(max_examples=60, deadline=None)
@given(
    x=st.floats(-0.3, 0.3), y=st.floats(-0.2, 0.2), z=st.floats(0.12, 1.0), r=st.floats(0.01, 0.05)
)
def test_sphere_image_matches_brute_force_and_inverts(
    x: float, y: float, z: float, r: float
) -> None:
    p = np.array([x, y, z])
    if np.linalg.norm(p) < 1.5 * r or math.atan2(math.hypot(x, y), z) > math.radians(50):
        return
    ell = CAM.sphere_image(p, r)
    pts = _silhouette_points(p, r)
    # Centre = midpoint of the extreme points along the radial direction; semi-axes = extents.
    e = np.array([ell.u - CAM.cu, ell.v - CAM.cv])
    e = e / np.linalg.norm(e) if np.linalg.norm(e) > 1e-9 else np.array([1.0, 0.0])
    n = np.array([-e[1], e[0]])
    d = pts - [ell.u, ell.v]
    assert np.max(d @ e) == pytest.approx(ell.radius_px, rel=1e-4, abs=1e-4)
    assert -np.min(d @ e) == pytest.approx(ell.radius_px, rel=1e-4, abs=1e-4)
    assert np.max(np.abs(d @ n)) == pytest.approx(ell.minor_px, rel=1e-4, abs=1e-4)
    np.testing.assert_allclose(CAM.sphere_from_image(ell.u, ell.v, ell.radius_px, r), p, atol=1e-9)


def test_off_axis_silhouette_centre_differs_from_projected_centre() -> None:
    # Close and off-axis, the blob centroid lies pixels away from f x / z: use the exact model.
    p = np.array([0.09, 0.0, 0.25])
    ell = CAM.sphere_image(p, 0.04)
    assert ell.u - CAM.project(p)[0] > 2.0
    naive_depth = CAM.f * 0.04 / ell.radius_px
    assert abs(naive_depth - p[2]) > 0.005
