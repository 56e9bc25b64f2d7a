"""Perception timings: detector per 320x240 frame (MuJoCo renders if available), estimate().

Run: ``python benchmarks/bench_perception.py``. Prints one line per measurement.

Needs: only the package's own dependencies (``pip install .``); the render timing needs EGL.
"""

from __future__ import annotations

import time

import numpy as np

import reactive_dsl  # noqa: F401  (MUJOCO_GL=egl before mujoco)
from reactive_dsl.perception import (
    ColorBlobDetector,
    PinholeCamera,
    TargetEstimator,
    TruthSource,
)

CAM = PinholeCamera(320, 240, 45.0)
R_DOWN = np.diag([1.0, -1.0, -1.0])
CAM_POS = np.array([0.0, 0.0, 0.6])


def _render_frames() -> list[np.ndarray] | None:
    """A few MuJoCo renders of the orange on a table, or None without offscreen GL."""
    try:
        import mujoco

        xml = """<mujoco><visual><quality offsamples="0" numslices="64" numstacks="32"/></visual>
        <worldbody><light pos="0 0 2" dir="0 0 -1"/>
        <geom type="box" size="1 1 0.02" pos="0 0 -0.02" rgba="0.55 0.55 0.55 1"/>
        <body mocap="true" pos="0 0 0.04"><geom type="sphere" size="0.04" rgba="1 0.5 0 1"/></body>
        <camera name="eye" pos="0 0 0.6" fovy="45"/></worldbody></mujoco>"""
        model = mujoco.MjModel.from_xml_string(xml)
        data = mujoco.MjData(model)
        renderer = mujoco.Renderer(model, 240, 320)
    except Exception as exc:  # rendering unavailable: fall back to synthetic frames
        print(f"rendering unavailable ({exc}); timing synthetic frames")
        return None
    frames = []
    for x in np.linspace(-0.15, 0.15, 8):
        data.mocap_pos[0] = [x, 0.3 * x, 0.04]
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera="eye")
        for flag in (
            mujoco.mjtRndFlag.mjRND_SHADOW,
            mujoco.mjtRndFlag.mjRND_REFLECTION,
            mujoco.mjtRndFlag.mjRND_SKYBOX,
        ):
            renderer.scene.flags[flag] = 0
        frames.append(renderer.render().copy())
    renderer.close()
    return frames


def _synthetic_frames() -> list[np.ndarray]:
    import cv2

    frames = []
    for x in np.linspace(60, 260, 8):
        img = np.full((240, 320, 3), 128, np.uint8)
        cv2.circle(img, (int(x), 120), 21, (255, 128, 0), -1)
        frames.append(img)
    return frames


def bench_detector(n: int = 400) -> None:
    frames = _render_frames() or _synthetic_frames()
    det = ColorBlobDetector(CAM)
    for f in frames:
        det.detect(f)
    times = []
    for k in range(n):
        t0 = time.perf_counter()
        det.detect(frames[k % len(frames)])
        times.append(time.perf_counter() - t0)
    t = np.array(times) * 1e3
    print(
        f"detect 320x240: mean {t.mean():.3f} ms, median {np.median(t):.3f} ms, "
        f"max {t.max():.3f} ms"
    )


def bench_estimator(n: int = 200_000) -> None:
    src = TruthSource(CAM, 0.04, pixel_noise_px=0.3, depth_noise_m=0.002)
    est = TargetEstimator(CAM, 0.04)
    p = np.array([0.02, 0.01, 0.04])
    for k in range(30):
        est.add_frame(k / 30, src.detect(p, CAM_POS, R_DOWN), CAM_POS, R_DOWN)
    t0 = time.perf_counter()
    for k in range(n):
        est.estimate(1.0 + 1e-6 * k % 0.3)
    dt = (time.perf_counter() - t0) / n
    print(f"estimate(): {dt * 1e6:.2f} µs per call")
    det = src.detect(p, CAM_POS, R_DOWN)
    m = 5000
    t0 = time.perf_counter()
    for k in range(m):
        est.add_frame(2.0 + k / 30, det, CAM_POS, R_DOWN)
    print(f"add_frame(): {(time.perf_counter() - t0) / m * 1e6:.1f} µs per frame")


if __name__ == "__main__":
    bench_detector()
    bench_estimator()
