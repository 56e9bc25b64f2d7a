"""Detector on images drawn with OpenCV (shaded discs): runs on every machine, no rendering."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from reactive_dsl.errors import PerceptionError
from reactive_dsl.perception import ColorBlobDetector, PinholeCamera, measure

CAM = PinholeCamera(320, 240, 45.0)
R_BALL = 0.04
I3 = np.eye(3)


def _draw(p_cam: np.ndarray, rng: np.random.Generator, distractor: bool = False) -> np.ndarray:
    """Grey noisy background, the sphere's exact silhouette with Lambert shading and a highlight.

    Returns:
        RGB image, shape (H, W, 3), uint8.
    """
    img = np.clip(120 + 8 * rng.standard_normal((CAM.height, CAM.width, 3)), 0, 255).astype(
        np.uint8
    )
    ell = CAM.sphere_image(p_cam, R_BALL)
    # Pixel-centre sampling of the exact silhouette (a pixel is orange when its centre's ray
    # lies inside the sphere's tangent cone), like an OpenGL render without multisampling;
    # cv2.ellipse would also paint the outline pixels and bias the radius by ~0.5 px.
    uu_g, vv_g = np.meshgrid(np.arange(CAM.width), np.arange(CAM.height))
    rays = np.dstack([(uu_g - CAM.cu) / CAM.f, (vv_g - CAM.cv) / CAM.f, np.ones(uu_g.shape)])
    rays /= np.linalg.norm(rays, axis=2, keepdims=True)
    c = p_cam / np.linalg.norm(p_cam)
    cos_alpha = math.sqrt(1.0 - (R_BALL / np.linalg.norm(p_cam)) ** 2)
    mask = rays @ c >= cos_alpha
    vv, uu = np.nonzero(mask)
    # Shade by a pseudo-normal from the light at the upper left; the rim stays dim but orange.
    q = np.column_stack([(uu - ell.u) / ell.radius_px, (vv - ell.v) / ell.radius_px])
    nz = np.sqrt(np.clip(1 - (q**2).sum(1), 0, 1))
    light = np.array([-0.4, -0.4, 0.82])
    shade = 0.15 + 0.85 * np.clip(q[:, 0] * light[0] + q[:, 1] * light[1] + nz * light[2], 0, 1)
    img[vv, uu] = (np.array([255.0, 128.0, 0.0]) * shade[:, None]).astype(np.uint8)
    hl = (uu - (ell.u - 0.35 * ell.radius_px)) ** 2 + (vv - (ell.v - 0.35 * ell.radius_px)) ** 2
    spot = hl < (0.15 * ell.radius_px) ** 2
    img[vv[spot], uu[spot]] = (255, 245, 235)  # specular highlight: a hole in the hue mask
    if distractor:
        cv2.circle(img, (20, 20), 3, (255, 128, 0), -1)  # a smaller orange speck elsewhere
    return img


@pytest.mark.parametrize("z", [0.15, 0.3, 0.5, 0.8])
@pytest.mark.parametrize("offset", [(0.0, 0.0), (0.25, -0.15), (-0.2, 0.2)])
def test_shaded_disc_centroid_and_depth(z: float, offset: tuple[float, float]) -> None:
    rng = np.random.default_rng(7)
    p = np.array([offset[0] * z, offset[1] * z, z])
    ell = CAM.sphere_image(p, R_BALL)
    det = ColorBlobDetector(CAM).detect(_draw(p, rng, distractor=True))
    assert det is not None
    m = measure(det, CAM, R_BALL, np.zeros(3), I3)
    err_px = math.hypot(det.u - ell.u, det.v - ell.v)
    err_mm = abs(m.p_cam[2] - z) * 1e3
    msg = f"z={z} m offset={offset}: centroid err {err_px:.3f} px, depth err {err_mm:.2f} mm"
    if det.touches_border:
        assert err_px < 1.5 and err_mm < 0.03 * z * 1e3, msg
    else:
        assert err_px < 0.5, msg
        assert err_mm < 0.02 * z * 1e3, msg


def test_border_cut_disc_is_flagged_with_bounded_depth() -> None:
    rng = np.random.default_rng(1)
    for z in (0.2, 0.4, 0.7):
        r = CAM.f * R_BALL / z
        # Centre exactly on the right border: half the sphere is out of the image.
        p = CAM.back_project(CAM.width - 0.5, CAM.cv, z)
        det = ColorBlobDetector(CAM).detect(_draw(p, rng))
        assert det is not None and det.touches_border, f"z={z}: border blob not flagged"
        m = measure(det, CAM, R_BALL, np.zeros(3), I3)
        err_mm = float(np.linalg.norm(m.p_cam - p)) * 1e3
        assert err_mm < 0.05 * z * 1e3, f"z={z} m (r={r:.1f} px): 3D err {err_mm:.1f} mm"
        assert det.confidence < 0.8, f"z={z}: confidence {det.confidence:.2f} for half a blob"


@pytest.mark.parametrize("z", [0.15, 0.25])
def test_border_cut_disc_behind_an_occluder_in_the_corner(z: float) -> None:
    """The eye-in-hand camera sees the gripper's fingertips as dark squares in its bottom
    corners. A sphere cut by the corner then has part of its contour along a fingertip,
    which is no silhouette; a least-squares cone through it put the world point 68 mm off
    (22 px) in a recorded run. The robust fit leaves those points out."""
    rng = np.random.default_rng(3)
    p = CAM.back_project(20.0, CAM.height - 12.0, z)  # centre near the bottom-left corner
    img = _draw(p, rng)
    img[CAM.height - 12 :, :10] = 20  # a fingertip in front of the sphere
    det = ColorBlobDetector(CAM).detect(img)
    assert det is not None and det.touches_border
    m = measure(det, CAM, R_BALL, np.zeros(3), I3)
    err_mm = float(np.linalg.norm(m.p_cam - p)) * 1e3
    assert err_mm < 0.02 * z * 1e3, f"z={z} m: 3D err {err_mm:.1f} mm"


def test_no_target_and_gates() -> None:
    rng = np.random.default_rng(0)
    grey = np.clip(120 + 8 * rng.standard_normal((240, 320, 3)), 0, 255).astype(np.uint8)
    det = ColorBlobDetector(CAM)
    assert det.detect(grey) is None
    speck = grey.copy()
    cv2.circle(speck, (100, 100), 1, (255, 128, 0), -1)
    assert det.detect(speck) is None, "a 1-px-radius speck must fail the area gate"
    bar = grey.copy()
    cv2.rectangle(bar, (50, 100), (250, 106), (255, 128, 0), -1)
    assert det.detect(bar) is None, "a thin bar must fail the roundness gate"
    with pytest.raises(PerceptionError):
        det.detect(np.zeros((10, 10, 3), np.uint8))
