"""Detector accuracy on real MuJoCo renders: centroid (px) and depth (mm) over a sweep of poses."""

from __future__ import annotations

import numpy as np
import pytest

import reactive_dsl  # noqa: F401  (sets MUJOCO_GL=egl before mujoco is imported)
from reactive_dsl.perception import (
    ColorBlobDetector,
    PinholeCamera,
    measure,
    mujoco_to_opencv_rotation,
    world_to_camera,
)

from .conftest import look_rotation

mujoco = pytest.importorskip("mujoco")

W, H, FOVY, R_BALL = 320, 240, 45.0, 0.04
BALL = np.array([0.0, 0.0, R_BALL])

MJCF = f"""
<mujoco>
  <visual>
    <quality offsamples="0" numslices="64" numstacks="32"/>
    <headlight ambient="0.2 0.2 0.2" diffuse="0.5 0.5 0.5"/>
  </visual>
  <worldbody>
    <light pos="0.3 -0.2 1.5" dir="-0.2 0.13 -1" diffuse="0.7 0.7 0.7"/>
    <geom name="table" type="box" size="1.5 1.5 0.02" pos="0 0 -0.02" rgba="0.55 0.55 0.55 1"/>
    <geom name="orange" type="sphere" size="{R_BALL}" pos="{BALL[0]} {BALL[1]} {BALL[2]}"
          rgba="1 0.5 0 1"/>
    <camera name="eye" pos="0 0 1" fovy="{FOVY}"/>
  </worldbody>
</mujoco>
"""


@pytest.fixture(scope="module")
def scene():
    model = mujoco.MjModel.from_xml_string(MJCF)
    data = mujoco.MjData(model)
    try:
        renderer = mujoco.Renderer(model, H, W)
    except Exception as exc:  # no GL context on this machine: EGL missing or unusable
        pytest.skip(f"MuJoCo offscreen rendering unavailable (MUJOCO_GL=egl): {exc}")
    yield model, data, renderer
    renderer.close()


def _render(scene, cam_pos: np.ndarray, R_cv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    model, data, renderer = scene
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, (R_cv @ np.diag([1.0, -1.0, -1.0])).ravel())
    model.cam_pos[0] = cam_pos
    model.cam_quat[0] = quat
    mujoco.mj_forward(model, data)
    renderer.update_scene(data, camera="eye")
    for flag in (
        mujoco.mjtRndFlag.mjRND_SHADOW,
        mujoco.mjtRndFlag.mjRND_REFLECTION,
        mujoco.mjtRndFlag.mjRND_SKYBOX,
    ):
        renderer.scene.flags[flag] = 0
    img = renderer.render()
    return img, mujoco_to_opencv_rotation(data.cam_xmat[0])


def _poses(cam: PinholeCamera, partial: bool):
    """(camera position, rotation) around the ball: distance x elevation x image offset."""
    for dist in (0.15, 0.25, 0.4, 0.6, 0.8):
        for k, elev in enumerate((40.0, 65.0, 88.0)):
            az = np.radians(30.0 + 100.0 * k)
            el = np.radians(elev)
            pos = BALL + dist * np.array(
                [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)]
            )
            r_px = cam.f * R_BALL / dist
            if partial:
                # Centre 0.3 r inside the right border, or 0.2 r beyond the bottom border.
                targets = [
                    (W - 0.5 - 0.3 * r_px, cam.cv + 10.0),
                    (cam.cu - 20.0, H - 0.5 + 0.2 * r_px),
                ]
            else:
                room_u = W / 2 - 1.3 * r_px - 3
                room_v = H / 2 - 1.3 * r_px - 3
                targets = [(cam.cu, cam.cv)]
                if room_u > 0 and room_v > 0:
                    targets += [
                        (cam.cu + room_u, cam.cv - room_v),
                        (cam.cu - 0.7 * room_u, cam.cv + room_v),
                    ]
            for u, v in targets:
                yield dist, pos, look_rotation(pos, BALL, u, v, cam)


def _sweep(scene, partial: bool):
    cam = PinholeCamera(W, H, FOVY)
    det = ColorBlobDetector(cam)
    rows = []
    for dist, pos, R in _poses(cam, partial):
        img, R_mj = _render(scene, pos, R)
        np.testing.assert_allclose(R_mj, R, atol=1e-6)
        p_cam = world_to_camera(BALL, pos, R)
        truth = cam.sphere_image(p_cam, R_BALL)
        d = det.detect(img)
        assert d is not None, (
            f"no detection at distance {dist} m, true centre ({truth.u:.1f}, {truth.v:.1f})"
        )
        m = measure(d, cam, R_BALL, pos, R)
        rows.append(
            (
                dist,
                np.hypot(d.u - truth.u, d.v - truth.v),
                abs(m.p_cam[2] - p_cam[2]) * 1e3,
                np.linalg.norm(m.p_world - BALL) * 1e3,
                d.touches_border,
            )
        )
    return np.array(rows, dtype=float)


def test_render_sweep_whole_blobs(scene) -> None:
    rows = _sweep(scene, partial=False)
    assert len(rows) >= 25 and not rows[:, 4].any()
    px, dz, dp = rows[:, 1], rows[:, 2], rows[:, 3]
    rel = dz / (rows[:, 0] * 1e3)
    summary = (
        f"{len(rows)} renders: centroid err max {px.max():.3f} px (mean {px.mean():.3f}); "
        f"depth err max {dz.max():.2f} mm (mean {dz.mean():.2f}), max {100 * rel.max():.2f} % "
        f"of range; 3D err max {dp.max():.2f} mm"
    )
    print(summary)
    assert px.max() < 0.2, summary
    assert rel.max() < 0.015 and dz.max() < 12.0, summary
    near = rows[:, 0] <= 0.25
    assert dz[near].max() < 1.5, summary


def test_render_sweep_border_cut_blobs_are_flagged_and_sane(scene) -> None:
    rows = _sweep(scene, partial=True)
    assert rows[:, 4].all(), "every border-cut blob must be flagged touches_border"
    px, dz = rows[:, 1], rows[:, 2]
    rel = dz / (rows[:, 0] * 1e3)
    summary = (
        f"{len(rows)} border-cut renders: centre err max {px.max():.2f} px (mean {px.mean():.2f}); "
        f"depth err max {dz.max():.1f} mm, max {100 * rel.max():.2f} % of range"
    )
    print(summary)
    assert px.max() < 1.0, summary
    assert rel.max() < 0.03, summary
