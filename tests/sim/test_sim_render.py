"""Eye-in-hand camera: the orange is in view at the start, frames arrive after the latency."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

import reactive_dsl  # noqa: F401  (sets MUJOCO_GL=egl before mujoco is imported)
from reactive_dsl.errors import RenderError
from reactive_dsl.perception import PinholeCamera
from reactive_dsl.robot import Robot
from reactive_dsl.sim import Sim

mujoco = pytest.importorskip("mujoco")

LATENCY = 0.05
RATE = 30.0


def _camera_sim(**kw) -> Sim:
    try:
        return Sim(camera=True, **kw)
    except RenderError as e:
        pytest.skip(f"offscreen rendering unavailable on this machine (EGL): {e}")


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.bundled()


def _orange_blob(image: np.ndarray) -> tuple[int, float, float]:
    """Quick HSV check: pixel count and centroid (u, v) of the bright-orange pixels."""
    hsv = cv2.cvtColor(image, cv2.COLOR_RGB2HSV)
    mask = cv2.inRange(hsv, (5, 150, 120), (25, 255, 255))
    v, u = np.nonzero(mask)
    if not u.size:
        return 0, np.nan, np.nan
    return int(u.size), float(u.mean()), float(v.mean())


def _projection(sim: Sim, robot: Robot, cam_pos: np.ndarray, cam_rot: np.ndarray):
    """Centre (u, v) of the orange's exact silhouette ellipse, and its camera-frame position."""
    spec = robot.camera
    c = cam_rot.T @ (sim.body_position("orange") - cam_pos)
    ell = PinholeCamera(spec.width, spec.height, spec.fovy_deg).sphere_image(c, 0.04)
    return ell.u, ell.v, c


def test_orange_is_detected_at_the_start_pose(robot: Robot) -> None:
    sim = _camera_sim()
    sim.reset()
    img = sim.render_camera()
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    count, u, v = _orange_blob(img)
    pu, pv, c = _projection(sim, robot, *sim.camera_pose())
    r_px = robot.camera.focal_px * 0.04 / np.linalg.norm(c)
    assert count == pytest.approx(np.pi * r_px**2, rel=0.3)
    assert abs(u - pu) < 2.0 and abs(v - pv) < 2.0
    # Nothing else in the view is orange (the wall marker and the sites are hidden).
    img2 = img.copy()
    cv2.circle(img2, (round(pu), round(pv)), round(r_px * 1.5), (0, 0, 0), -1)
    assert _orange_blob(img2)[0] == 0
    sim.close()


def test_frames_are_delivered_after_the_latency(robot: Robot) -> None:
    """Frames taken at t arrive at the first cycle at or after t + latency, and show time t."""
    sim = _camera_sim(camera_rate_hz=RATE, camera_latency_s=LATENCY)
    m = sim.reset()
    q_ref, dq_ref = m.q.copy(), np.zeros(7)
    dq_ref[0] = 0.5  # swing the base: the orange moves ~4 px in the image per latency
    poses = {0: sim.camera_pose()}
    frames = []
    for k in range(1, round(1.0 / sim.dt) + 1):
        q_ref += dq_ref * sim.dt
        robot.update(q_ref, dq_ref)
        m = sim.step(q_ref, dq_ref, robot.h, 0.0)  # q_ref: the set-point for the period's end
        poses[k] = sim.camera_pose()
        f = sim.camera_frame()
        if f is not None:
            assert f.t_available == pytest.approx(sim.t, abs=1e-9)
            frames.append((f, poses[round(f.t_capture / sim.dt)], poses[k]))
        assert sim.camera_frame() is None  # each frame once
    assert len(frames) == pytest.approx(RATE * (1.0 - LATENCY), abs=1.5)
    t_cap = np.array([f.t_capture for f, _, _ in frames])
    # Captured at the first cycle at or after each 1/30 s tick.
    due = np.arange(len(t_cap)) / RATE
    assert np.all(t_cap >= due - 1e-9) and np.all(t_cap < due + sim.dt)
    for f, (pos_c, rot_c), (pos_d, rot_d) in frames:
        assert LATENCY - 1e-9 <= f.t_available - f.t_capture < LATENCY + sim.dt
        np.testing.assert_allclose(f.cam_pos, pos_c)
        np.testing.assert_allclose(f.cam_rot, rot_c)
        _, u, v = _orange_blob(f.image)
        pu, pv, _ = _projection(sim, robot, pos_c, rot_c)
        assert np.hypot(u - pu, v - pv) < 1.5  # the image shows the world at capture time...
        du, dv, _ = _projection(sim, robot, pos_d, rot_d)
        assert np.hypot(u - du, v - dv) > 2.5  # ...not at delivery time
    sim.close()


def test_zero_latency_delivers_in_the_same_cycle() -> None:
    sim = _camera_sim(camera_latency_s=0.0)
    m = sim.reset()
    f = sim.camera_frame()
    assert f is not None and f.t_capture == 0.0 and f.t_available == 0.0
    sim.step(m.q, np.zeros(7), m.tau, 0.0)
    assert sim.camera_frame() is None
    sim.close()


def test_external_view_renders() -> None:
    sim = _camera_sim()
    sim.reset()
    img = sim.render_external(320, 240)
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    assert img.std() > 10  # not a blank frame
    sim.close()


def test_rendering_failure_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    def no_gl(*args, **kwargs):
        raise RuntimeError("eglInitialize failed")

    monkeypatch.setattr(mujoco, "Renderer", no_gl)
    with pytest.raises(RenderError, match=r"eglInitialize failed.*--perception truth"):
        Sim(camera=True)
    sim = Sim()  # without a camera the Sim still runs ...
    sim.reset()
    with pytest.raises(RenderError, match="without a camera"):
        sim.camera_frame()  # ... and says why there are no frames
    with pytest.raises(RenderError, match="--perception truth"):
        sim.render_external()
