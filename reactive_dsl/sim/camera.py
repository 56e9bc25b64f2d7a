"""Cameras and rendering: the eye-in-hand camera (rate, latency, pose) and the video camera.

The eye-in-hand camera is rendered offscreen (``MUJOCO_GL=egl``, set by the package) at
``rate_hz``; each image is delivered ``latency_s`` after its capture, at the first control
cycle at or after that time (:meth:`EyeCamera.frame`). The fixed ``external`` camera renders
full visuals for videos.
"""

from __future__ import annotations

import math
import os
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from reactive_dsl.errors import RenderError

FloatArray = NDArray[np.float64]

#: Name of the eye-in-hand camera (a ``<camera>``; a ``<site>`` of the same name gives its
#: OpenCV-convention pose).
EYE_CAMERA = "camera"
#: Name of the fixed camera for videos.
EXTERNAL_CAMERA = "external"

EPS_T = 1e-9
RENDER_HINT = (
    "offscreen rendering needs EGL (MUJOCO_GL=egl, set by reactive_dsl); run with "
    "`--perception truth` to use the projected ground truth instead of camera images"
)


@dataclass(frozen=True)
class CameraFrame:
    """One eye-in-hand image, delivered ``latency`` after it was taken.

    Attributes:
        t_capture: Time the image was taken, s.
        t_available: Time it was delivered (the first control cycle at or after
            ``t_capture + camera_latency_s``), s.
        image: RGB image, shape ``(H, W, 3)``, uint8 (row 0 at the top).
        cam_pos: Camera origin in the world at capture time, shape ``(3,)``, m.
        cam_rot: World-from-camera rotation at capture time, OpenCV axes (x right, y down,
            z forward), shape ``(3, 3)``.
    """

    t_capture: float
    t_available: float
    image: NDArray[np.uint8]
    cam_pos: FloatArray
    cam_rot: FloatArray


def gl_backend() -> str:
    """The OpenGL backend MuJoCo picked when it was imported: ``egl``, ``glfw``, ``osmesa``..."""
    try:
        from mujoco.rendering.classic import gl_context
    except ImportError:  # older mujoco layouts
        try:
            from mujoco import gl_context  # type: ignore[no-redef]
        except ImportError:
            return "unknown"
    cls = getattr(gl_context, "GLContext", None)
    return getattr(cls, "__module__", "none").rsplit(".", 1)[-1] if cls else "none"


def make_renderer(mj: Any, m: Any, width: int, height: int, eye: bool) -> Any:
    """An offscreen ``mujoco.Renderer`` (no multisampling for the eye camera).

    Raises:
        RenderError: No usable offscreen backend.
    """
    display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    if gl_backend() == "glfw" and not display:
        # GLFW without a display aborts the process instead of raising: refuse up front.
        raise RenderError(
            "MuJoCo chose the GLFW backend, which needs a display: mujoco was imported "
            "before reactive_dsl could set MUJOCO_GL=egl (import reactive_dsl first, or "
            f"export MUJOCO_GL=egl); {RENDER_HINT}"
        )
    offsamples = m.vis.quality.offsamples
    if eye:  # multisampling triples the cost of a software-rendered frame
        m.vis.quality.offsamples = 0
    try:
        r = mj.Renderer(m, height=height, width=width)
    except Exception as e:  # EGL missing or unusable: any of several error types
        raise RenderError(f"cannot create an offscreen renderer: {e}; {RENDER_HINT}") from e
    finally:
        m.vis.quality.offsamples = offsamples
    return r


class EyeCamera:
    """The eye-in-hand camera: its pose, its renderer and the queue of delayed frames.

    Args:
        mj: The ``mujoco`` module.
        m, d: Model and data.
        name: Name of the ``<camera>`` (and of the site with its OpenCV pose, if any).
        cam_id, site_id: Their ids (-1 when absent).
        rate_hz, latency_s: Frame rate, Hz, and delivery delay, s.
        dt: Control period, s (frames are delivered on control cycles).
    """

    def __init__(
        self,
        mj: Any,
        m: Any,
        d: Any,
        name: str,
        cam_id: int,
        site_id: int,
        rate_hz: float,
        latency_s: float,
        dt: float,
    ) -> None:
        self._mj, self._m, self._d = mj, m, d
        self.name = name
        self.cam = cam_id
        self.site = site_id
        self.rate_hz = float(rate_hz)
        self.latency_s = float(latency_s)
        self._dt = dt
        self._period = 1.0 / self.rate_hz
        self._next_capture = 0.0
        self._pending: deque[CameraFrame] = deque()
        self.renderer: Any = None
        self._opt: Any = None

    def pose(self) -> tuple[FloatArray, FloatArray]:
        """Origin ``(3,)`` m and world-from-camera rotation ``(3, 3)``, OpenCV axes."""
        d = self._d
        if self.site >= 0:
            return d.site_xpos[self.site].copy(), d.site_xmat[self.site].reshape(3, 3).copy()
        if self.cam < 0:
            raise KeyError(f"the scene has no camera or site '{self.name}'")
        R = d.cam_xmat[self.cam].reshape(3, 3) * np.array([1.0, -1.0, -1.0])
        return d.cam_xpos[self.cam].copy(), R

    def open(self) -> None:
        """Create the renderer (flat, fast settings; no markers or sites in the image)."""
        mj, m = self._mj, self._m
        w, h = (int(v) for v in m.cam_resolution[self.cam])
        if w <= 1 or h <= 1:
            w, h = 320, 240
        r = make_renderer(mj, m, w, h, eye=True)
        for flag in (mj.mjtRndFlag.mjRND_SHADOW, mj.mjtRndFlag.mjRND_REFLECTION):
            r.scene.flags[flag] = 0
        r.scene.flags[mj.mjtRndFlag.mjRND_SKYBOX] = 0
        self._opt = mj.MjvOption()
        self._opt.geomgroup[3] = 0  # markers for people (the wall), not for the robot
        self._opt.sitegroup[:] = 0
        self.renderer = r

    def render(self) -> NDArray[np.uint8]:
        try:
            self.renderer.update_scene(self._d, camera=self.cam, scene_option=self._opt)
            return self.renderer.render()
        except Exception as e:
            msg = f"rendering the eye-in-hand camera failed: {e}; {RENDER_HINT}"
            raise RenderError(msg) from e

    def reset(self) -> None:
        self._pending.clear()
        self._next_capture = 0.0

    def due(self, t: float) -> bool:
        return t >= self._next_capture - EPS_T

    def capture(self, t: float, timing: tuple[bool, float, float] | None = None) -> None:
        """Take an image now; it becomes available ``latency_s`` later.

        Args:
            t: Now, s.
            timing: The world's camera errors for this frame, ``(dropped, latency_s,
                stamp_error_s)`` (:meth:`reactive_dsl.sim.errors.ErrorModel.frame_timing`);
                None: delivered after ``latency_s``, stamped exactly.
        """
        dropped, latency, stamp_err = (False, self.latency_s, 0.0) if timing is None else timing
        if not dropped:
            pos, rot = self.pose()
            img = self.render()
            due = t + latency
            # Deliver at the first control cycle at or after capture + latency.
            t_avail = math.ceil((due - EPS_T) / self._dt) * self._dt
            frame = CameraFrame(t + stamp_err, t_avail, img, pos, rot.copy())
            i = len(self._pending)  # in delivery order (latency jitter may reorder frames)
            while i > 0 and self._pending[i - 1].t_available > t_avail:
                i -= 1
            self._pending.insert(i, frame)
        while self._next_capture <= t + EPS_T:
            self._next_capture += self._period
        # Keep at most one delivered-but-unclaimed frame (the newest), like a camera driver.
        while len(self._pending) >= 2 and self._pending[1].t_available <= t + EPS_T:
            self._pending.popleft()

    def frame(self, t: float) -> CameraFrame | None:
        """The newest frame available by ``t``, once (older ones are dropped); else None."""
        t = t + EPS_T
        frame = None
        while self._pending and self._pending[0].t_available <= t:
            frame = self._pending.popleft()
        return frame

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None


class ExternalCamera:
    """The fixed ``external`` camera for videos (full visuals, wall marker shown)."""

    def __init__(self, mj: Any, m: Any, d: Any, cam_id: int) -> None:
        self._mj, self._m, self._d = mj, m, d
        self.cam = cam_id
        self._renderers: dict[tuple[int, int], Any] = {}
        self._opt: Any = None

    def render(self, width: int, height: int) -> NDArray[np.uint8]:
        key = (int(width), int(height))
        r = self._renderers.get(key)
        if r is None:
            r = self._renderers[key] = make_renderer(self._mj, self._m, key[0], key[1], eye=False)
        if self._opt is None:
            self._opt = self._mj.MjvOption()
            self._opt.geomgroup[3] = 1  # show the wall marker in videos
        try:
            r.update_scene(self._d, camera=self.cam, scene_option=self._opt)
            return r.render()
        except Exception as e:
            raise RenderError(f"rendering the external camera failed: {e}; {RENDER_HINT}") from e

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()
