"""MuJoCo's interactive viewer on a run: live (``rtask run --viewer``) or replayed (``rtask view``).

Both open ``mujoco.viewer.launch_passive`` on a display copy of the scene (the viewer never
writes into the simulator) and draw the same overlays as user scene geoms: the program's
walls (translucent magenta planes), the goal the controller steers to and the perceived
target, the planned path (the trajectory generator plans a straight line from the TCP to the
goal), the path the TCP has taken, and the push as an arrow ending at the TCP.

Live, :class:`LiveViewer.on_cycle` is the run loop's optional per-cycle hook: it returns at
once except every ``1 / SYNC_HZ`` s of wall time, when it copies the state, redraws the
overlays and syncs; it also paces the run to real time. Both happen after the controller's
step, so its timings (``cycle_us``, ``qp_us``) do not include them.
"""

from __future__ import annotations

import itertools
import os
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from reactive_dsl.errors import RenderError

#: Viewer refreshes per second of wall time (the run loop is 250 Hz; a screen shows ~60).
SYNC_HZ = 30.0
#: The executed path is drawn through every this many cycles (25 Hz at 250 Hz).
TRAIL_EVERY = 10
#: At most this many segments of the executed path are drawn (the last ones).
TRAIL_MAX = 400
#: Metres of arrow per newton of push.
PUSH_M_PER_N = 0.004

WALL_RGBA = (1.0, 0.0, 1.0, 0.35)
GOAL_RGBA = (0.1, 0.9, 0.2, 0.9)
ESTIMATE_RGBA = (1.0, 0.85, 0.0, 0.9)
PLAN_RGBA = (0.1, 0.9, 0.2, 1.0)
TRAIL_RGBA = (0.2, 0.5, 1.0, 1.0)
PUSH_RGBA = (1.0, 0.45, 0.0, 1.0)


def display_problem() -> str | None:
    """Why no window can open here (no X or Wayland display), or None when one can."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return "the viewer needs a display, and neither DISPLAY nor WAYLAND_DISPLAY is set"
    return None


def _walls(program: Any) -> list[tuple[int, float]]:
    walls = getattr(getattr(program, "instruction", None), "walls", ()) or ()
    return sorted({("xyz".index(w.axis), float(w.value_m)) for w in walls})


class Overlays:
    """The user scene geoms drawn over the model, refreshed from the trace at one cycle."""

    def __init__(self, mujoco: Any, program: Any) -> None:
        self.mj = mujoco
        self.walls = _walls(program)
        self.lo: np.ndarray | None = None
        self.hi: np.ndarray | None = None
        self.enabled = True

    def _bounds(self, cols: Mapping[str, np.ndarray], upto: int) -> tuple[np.ndarray, np.ndarray]:
        if self.lo is None or self.hi is None:
            pts = [
                np.asarray(cols[c][: max(upto, 1)])
                for c in ("tcp_true", "elbow_true", "goal")
                if c in cols
            ]
            allp = np.vstack(pts) if pts else np.zeros((1, 3))
            allp = allp[np.all(np.isfinite(allp), axis=1)]
            self.lo = allp.min(axis=0) - 0.4
            self.hi = allp.max(axis=0) + 0.4
            self.lo[2] = max(0.0, self.lo[2]) if allp[:, 2].min() >= 0.0 else self.lo[2]
        return self.lo, self.hi

    def _geom(self, scn: Any, kind: Any, size, pos, rgba) -> Any:
        if scn.ngeom >= scn.maxgeom:
            return None
        g = scn.geoms[scn.ngeom]
        self.mj.mjv_initGeom(
            g,
            kind,
            np.asarray(size, float),
            np.asarray(pos, float),
            np.eye(3).ravel(),
            np.asarray(rgba, np.float32),
        )
        scn.ngeom += 1
        return g

    def _connector(self, scn: Any, kind: Any, width: float, a, b, rgba) -> None:
        g = self._geom(scn, kind, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), rgba)
        if g is not None:
            self.mj.mjv_connector(g, kind, width, np.asarray(a, float), np.asarray(b, float))

    def draw(self, scn: Any, cols: Mapping[str, np.ndarray], k: int) -> None:
        """Replace the scene's user geoms with the overlays of cycle ``k``."""
        mj = self.mj
        scn.ngeom = 0
        if not self.enabled:
            return
        lo, hi = self._bounds(cols, k + 1)
        for axis, value in self.walls:
            centre, half = (lo + hi) / 2.0, (hi - lo) / 2.0
            centre[axis], half[axis] = value, 0.002
            self._geom(scn, mj.mjtGeom.mjGEOM_BOX, half, centre, WALL_RGBA)
        tcp = np.asarray(cols["tcp_true"][k], float) if "tcp_true" in cols else None
        goal = np.asarray(cols["goal"][k], float) if "goal" in cols else None
        if goal is not None and np.all(np.isfinite(goal)):
            self._geom(scn, mj.mjtGeom.mjGEOM_SPHERE, (0.015, 0, 0), goal, GOAL_RGBA)
            if tcp is not None and np.linalg.norm(goal - tcp) > 1e-3:
                self._connector(scn, mj.mjtGeom.mjGEOM_CAPSULE, 0.003, tcp, goal, PLAN_RGBA)
        if "target_est" in cols:
            est = np.asarray(cols["target_est"][k], float)
            if np.all(np.isfinite(est)):
                self._geom(scn, mj.mjtGeom.mjGEOM_SPHERE, (0.01, 0, 0), est, ESTIMATE_RGBA)
        if "tcp_true" in cols and k >= TRAIL_EVERY:
            idx = np.arange(k % TRAIL_EVERY, k + 1, TRAIL_EVERY)[-TRAIL_MAX - 1 :]
            pts = np.asarray(cols["tcp_true"][idx], float)
            for a, b in itertools.pairwise(pts):
                self._connector(scn, mj.mjtGeom.mjGEOM_CAPSULE, 0.002, a, b, TRAIL_RGBA)
        if "push" in cols and tcp is not None:
            f = np.asarray(cols["push"][k], float)
            if np.linalg.norm(f) > 1e-6:
                self._connector(
                    scn, mj.mjtGeom.mjGEOM_ARROW, 0.01, tcp - f * PUSH_M_PER_N, tcp, PUSH_RGBA
                )


def _display_copy(model: Any) -> Any:
    """A copy of ``model`` that renders fast in software: no shadows, no reflections.

    Shadows and reflections cost most of a software-rendered frame (PITFALLS: 55-96 ms ->
    ~4.5 ms at 320 x 240 offscreen); the viewer then shows its first frame quickly and leaves
    the cores to the controller. The simulation's own model is never touched.
    """
    import copy

    m = copy.copy(model)
    m.light_castshadow[:] = 0
    m.mat_reflectance[:] = 0.0
    return m


class _Window:
    """A passive viewer on a display copy of ``model``; closes cleanly (joins its thread)."""

    def __init__(self, mujoco: Any, model: Any) -> None:
        import mujoco.viewer

        self.mj = mujoco
        self.model = model = _display_copy(model)
        self.data = mujoco.MjData(model)
        before = set(threading.enumerate())
        try:
            self.handle = mujoco.viewer.launch_passive(
                model, self.data, show_left_ui=False, show_right_ui=False
            )
        except Exception as e:  # GLFW cannot initialise or open a window: several types
            raise RenderError(f"cannot open MuJoCo's viewer: {e}") from e
        self._threads = [t for t in threading.enumerate() if t not in before]

    @property
    def open(self) -> bool:
        return self.handle.is_running()

    def show(self, qpos: np.ndarray | None, overlays: Overlays, cols, k: int) -> None:
        if not self.handle.is_running():
            return
        with self.handle.lock():
            if qpos is not None:
                self.data.qpos[:] = qpos
            self.mj.mj_forward(self.model, self.data)
            overlays.draw(self.handle.user_scn, cols, k)
        self.handle.sync()

    def close(self) -> None:
        self.handle.close()
        # The render thread may still swap buffers for a moment: wait for it, so the process
        # never exits under it (that aborted with GLXBadDrawable under Xvfb).
        for t in self._threads:
            t.join(timeout=5.0)


class LiveViewer:
    """The run loop's per-cycle hook that shows the run as it happens.

    Args:
        program: The program being run (its walls are drawn).
        realtime: Pace the run so simulated time does not run ahead of wall time.
    """

    def __init__(self, program: Any, *, realtime: bool = True) -> None:
        import mujoco

        self.mj = mujoco
        self.overlays = Overlays(mujoco, program)
        self.realtime = realtime
        self.window: _Window | None = None
        self._next = 0.0
        self._t0: tuple[float, float] | None = None
        self.syncs = 0

    def on_cycle(self, k: int, trace: Any, sim: Any) -> None:
        """Called by the run loop after cycle ``k`` is recorded (cheap except every 1/30 s)."""
        now = time.perf_counter()
        t = float(trace.cols["t"][k])
        if self._t0 is None:
            self._t0 = (now, t)
        if now < self._next:
            return
        if self.window is None:
            self.window = _Window(self.mj, sim.model)
        self.window.show(sim.data.qpos, self.overlays, trace.cols, k)
        self.syncs += 1
        if self.realtime:
            ahead = (t - self._t0[1]) - (time.perf_counter() - self._t0[0])
            if ahead > 0:
                time.sleep(min(ahead, 1.0))
        self._next = time.perf_counter() + 1.0 / SYNC_HZ

    def close(self) -> None:
        if self.window is not None:
            self.window.close()


def replay(
    program: Any,
    trace: Mapping[str, np.ndarray],
    *,
    scene: str | None = None,
    speed: float = 1.0,
    hold: bool = True,
    overlays: bool = True,
) -> int:
    """Replay a recorded run in the viewer at ``speed`` times real time.

    Args:
        program: The program that ran (walls, target).
        trace: The recorded ``trace.npz``.
        scene: The MJCF scene it ran in (None: the bundled one).
        speed: Simulated seconds per second of wall time (> 0).
        hold: Keep the last frame on screen until the window is closed.
        overlays: Draw the walls, goal, paths and push.

    Returns:
        Frames shown.

    Raises:
        RenderError: No display, or the viewer cannot open.
    """
    import mujoco

    from reactive_dsl.report.video import _Replay

    problem = display_problem()
    if problem is not None:
        raise RenderError(problem)
    t = np.asarray(trace["t"], dtype=float)
    if t.size == 0:
        raise RenderError("the trace holds no cycles to replay")

    class _Config:
        pass

    cfg = _Config()
    cfg.scene = scene  # type: ignore[attr-defined]
    cfg.eye_camera = "camera"  # type: ignore[attr-defined]
    if scene:  # a user's robot file: the plant its run simulated (frames from its sidecar)
        from reactive_dsl.robot.bundled import SCENE_PATH
        from reactive_dsl.robot.choice import choose_robot

        if Path(scene).resolve() != SCENE_PATH.resolve():
            cfg.arm = choose_robot(scene).arm  # type: ignore[attr-defined]
    rp = _Replay(program, cfg, trace)
    layer = Overlays(mujoco, program)
    layer.enabled = overlays
    window = _Window(mujoco, rp.model)
    shown = 0
    try:
        start = time.perf_counter()
        k = 0
        while k < t.size and window.open:
            rp.set_state(trace, k)
            window.show(rp.data.qpos, layer, trace, k)
            shown += 1
            wake = start + (t[k] - t[0]) / speed + 1.0 / SYNC_HZ
            time.sleep(max(0.0, wake - time.perf_counter()))
            elapsed = (time.perf_counter() - start) * speed
            k = max(k + 1, int(np.searchsorted(t, t[0] + elapsed)))
        if k >= t.size:
            rp.set_state(trace, t.size - 1)
            window.show(rp.data.qpos, layer, trace, t.size - 1)
        while hold and window.open:
            time.sleep(1.0 / SYNC_HZ)
    finally:
        window.close()
    return shown
