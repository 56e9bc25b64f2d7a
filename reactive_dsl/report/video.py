"""``DIR/run.mp4``: the recorded run replayed in a fresh MuJoCo model, after the run.

The arm's joints are set from the trace's ``q`` and the target object placed at its recorded
``object_true``; nothing is simulated again, so the video shows exactly the recorded motion
and rendering never touches the controller's timings. Each frame puts the external view (the
program's walls drawn as translucent planes, the push as an arrow) beside the eye-in-hand view
(the target's true pixel, the perceived target, the ``keep_visible`` margin, where the wall
meets the table).
"""

from __future__ import annotations

import contextlib
import itertools
import math
import os
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from reactive_dsl.errors import RenderError
from reactive_dsl.report.inputs import STATUS_NAMES
from reactive_dsl.runtime.trace import PHASES

#: Frames per second of the video (one frame every 10 control cycles at 250 Hz).
FPS = 25.0
#: Size of the external view, px; the eye-in-hand view is scaled to the same height.
EXTERNAL_SIZE = (640, 480)
_WALL_RGBA = (1.0, 0.15, 0.1, 0.22)
_WALL_BGR = (40, 40, 230)
_TRUE_BGR = (60, 220, 60)
_EST_BGR = (0, 215, 255)
_MARGIN_BGR = (200, 200, 200)
_PUSH_BGR = (0, 140, 255)
_HINT = "rendering needs EGL (MUJOCO_GL=egl); use --no-video to skip the video"


@dataclass(frozen=True)
class VideoInfo:
    """What :func:`write_video` wrote.

    Attributes:
        path: The mp4 file.
        frames: Frames written.
        fps: Frames per second.
        size: ``(width, height)`` of a frame, px.
        render_s: Wall time spent rendering and encoding, s.
        codec: ``"h264"`` (browsers play it) or ``"mp4v"`` (MPEG-4 Part 2, the fallback where
            OpenCV's build has no H.264 encoder, as in the opencv-python wheels).
    """

    path: Path
    frames: int
    fps: float
    size: tuple[int, int]
    render_s: float
    codec: str = "h264"


#: What the run says when the video could not be H.264.
MP4V_NOTE = (
    "encoded as MPEG-4 Part 2 (mp4v): this OpenCV build has no H.264 encoder, and browsers "
    "do not play mp4v; a desktop player does, or convert it: "
    "ffmpeg -i run.mp4 -c:v libx264 -pix_fmt yuv420p run-h264.mp4"
)


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """Silence C-level stderr: probing for an encoder makes FFmpeg and OpenCV log errors."""
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


def open_writer(cv2: Any, path: Path, fps: float, size: tuple[int, int]) -> tuple[Any, str]:
    """An mp4 writer: H.264 (``avc1``) where OpenCV has the encoder, else ``mp4v``.

    Returns:
        The opened writer and its codec, ``"h264"`` or ``"mp4v"``.

    Raises:
        RenderError: Neither encoder opens.
    """
    with _quiet_stderr():
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"avc1"), fps, size)
    if writer.isOpened():
        return writer, "h264"
    writer.release()
    path.unlink(missing_ok=True)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, size)
    if not writer.isOpened():
        raise RenderError(f"cannot open an H.264 or mp4v video writer for {path}")
    return writer, "mp4v"


@dataclass(frozen=True)
class _Wall:
    axis: int
    value: float


def _check_backend() -> None:
    """Refuse up front where creating a GL context would abort the process (GLFW, no display)."""
    backend = os.environ.get("MUJOCO_GL", "").lower()
    display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    if backend in ("", "glfw") and not display:
        raise RenderError(f"MUJOCO_GL={backend or '(unset)'} needs a display; {_HINT}")


def _renderer(mujoco: Any, model: Any, width: int, height: int) -> Any:
    # no multisampling: it doubles the cost of a software-rendered frame (measured: 640 x 480
    # in ~15 ms without, ~35 ms with 4 samples)
    model.vis.quality.offsamples = 0
    try:
        r = mujoco.Renderer(model, height=height, width=width)
    except Exception as e:  # EGL missing or unusable: several error types
        raise RenderError(f"cannot create an offscreen renderer: {e}; {_HINT}") from e
    # shadows, reflections and the skybox cost most of a software-rendered frame
    for flag in ("mjRND_SHADOW", "mjRND_REFLECTION", "mjRND_SKYBOX"):
        r.scene.flags[getattr(mujoco.mjtRndFlag, flag)] = 0
    return r


def _frame_cycles(t: np.ndarray, fps: float) -> np.ndarray:
    """Index of the cycle shown in each frame: real time, ``fps`` frames per second."""
    if len(t) == 0:
        return np.zeros(0, dtype=int)
    times = np.arange(t[0], t[-1] + 1e-9, 1.0 / fps)
    k = np.searchsorted(t, times - 1e-9)
    return np.clip(k, 0, len(t) - 1)


def _walls(program: Any) -> list[_Wall]:
    walls = getattr(getattr(program, "instruction", None), "walls", ()) or ()
    return [_Wall("xyz".index(w.axis), float(w.value_m)) for w in walls]


def _wall_box(
    wall: _Wall, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre, half-sizes and corners of the wall's patch over the workspace box ``lo..hi``."""
    c = (lo + hi) / 2.0
    h = (hi - lo) / 2.0
    c[wall.axis] = wall.value
    h[wall.axis] = 0.001
    corners = []
    a, b = (i for i in range(3) if i != wall.axis)
    for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        p = c.copy()
        p[a] += sa * h[a]
        p[b] += sb * h[b]
        corners.append(p)
    return c, h, np.array(corners)


def _workspace(trace: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """A box around everything the run moved (TCP, elbow, object) and the table top."""
    pts = [np.asarray(trace[c]) for c in ("tcp_true", "elbow_true") if c in trace]
    obj = trace.get("object_true")
    if obj is not None and np.any(obj):
        pts.append(np.asarray(obj))
    allp = np.vstack(pts) if pts else np.zeros((1, 3))
    lo = allp.min(axis=0) - 0.25
    hi = allp.max(axis=0) + 0.25
    if allp[:, 2].min() >= 0.0:  # all above the table top (z = 0): the walls stand on it
        lo[2] = 0.0
    return lo, hi


def _add_wall_geoms(mujoco: Any, scene: Any, boxes: Sequence[tuple[np.ndarray, np.ndarray]]):
    eye3 = np.eye(3).ravel()
    for centre, half in boxes:
        if scene.ngeom >= scene.maxgeom:
            return
        g = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(
            g, mujoco.mjtGeom.mjGEOM_BOX, half, centre, eye3, np.asarray(_WALL_RGBA, np.float32)
        )
        scene.ngeom += 1


def _project_mj_camera(
    p: np.ndarray, pos: np.ndarray, xmat: np.ndarray, fovy_deg: float, size: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """Pixels ``(N, 2)`` and depths ``(N,)`` of world points in a MuJoCo camera (looks along -z)."""
    w, h = size
    f = 0.5 * h / math.tan(math.radians(fovy_deg) / 2.0)
    c = (np.atleast_2d(p) - pos) @ xmat.reshape(3, 3)
    depth = -c[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = np.c_[w / 2 + f * c[:, 0] / depth, h / 2 - f * c[:, 1] / depth]
    return uv, depth


def _project_cv(
    p: np.ndarray, pos: np.ndarray, rot: np.ndarray, f: float, cu: float, cv: float
) -> tuple[np.ndarray, np.ndarray]:
    """Pixels and depths of world points in an OpenCV-convention camera (z along the axis)."""
    c = (np.atleast_2d(p) - pos) @ rot
    depth = c[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = np.c_[f * c[:, 0] / depth + cu, f * c[:, 1] / depth + cv]
    return uv, depth


def _densify(ring: np.ndarray, n: int) -> np.ndarray:
    """``n`` points along each segment of a polyline (so it can be clipped point by point)."""
    return np.vstack([np.linspace(a, b, n) for a, b in itertools.pairwise(ring)])


def _polyline(cv2: Any, img: np.ndarray, uv: np.ndarray, ok: np.ndarray, colour, scale=1.0):
    """Draw the visible (``ok``) runs of a projected polyline."""
    pts = np.round(uv * scale).astype(np.int64)
    run: list[np.ndarray] = []
    for i in range(len(pts)):
        if ok[i] and np.all(np.abs(pts[i]) < 1e5):
            run.append(pts[i])
            continue
        if len(run) > 1:
            cv2.polylines(img, [np.array(run, np.int32)], False, colour, 2, cv2.LINE_AA)
        run = []
    if len(run) > 1:
        cv2.polylines(img, [np.array(run, np.int32)], False, colour, 2, cv2.LINE_AA)


def _label(cv2: Any, img: np.ndarray, text: str, org: tuple[int, int], colour=(255, 255, 255)):
    """Text on a dark box (legible after mp4 compression); returns the x just past the box."""
    font = cv2.FONT_HERSHEY_SIMPLEX
    (w, h), base = cv2.getTextSize(text, font, 0.5, 1)
    x, y = org
    cv2.rectangle(img, (x - 4, y - h - 5), (x + w + 4, y + base + 2), (30, 30, 30), -1)
    cv2.putText(img, text, (x, y), font, 0.5, colour, 1, cv2.LINE_AA)
    return x + w + 12


def _mark_feature(cv2: Any, img: np.ndarray, uv: np.ndarray, colour, cross: bool) -> None:
    """Mark a pixel, or an arrow at the border pointing to it when it is outside the image."""
    h, w = img.shape[:2]
    u, v = float(uv[0]), float(uv[1])
    if not (math.isfinite(u) and math.isfinite(v)):
        return
    if 0 <= u < w and 0 <= v < h:
        p = (round(u), round(v))
        if cross:
            cv2.drawMarker(img, p, colour, cv2.MARKER_CROSS, 22, 2, cv2.LINE_AA)
        else:
            cv2.circle(img, p, 13, colour, 2, cv2.LINE_AA)
        return
    c = np.array([w / 2, h / 2])
    d = np.array([u, v]) - c
    s = min((w / 2 - 12) / max(abs(d[0]), 1e-9), (h / 2 - 12) / max(abs(d[1]), 1e-9))
    tip = c + d * s
    tail = tip - d / np.linalg.norm(d) * 40
    cv2.arrowedLine(img, tuple(np.round(tail).astype(int).tolist()),
                    tuple(np.round(tip).astype(int).tolist()), colour, 3, cv2.LINE_AA,
                    tipLength=0.4)  # fmt: skip


class _Replay:
    """A fresh scene whose state is set from the trace, frame by frame."""

    def __init__(self, program: Any, config: Any, trace: Mapping[str, np.ndarray]) -> None:
        import mujoco

        from reactive_dsl.sim import Sim

        self.mj = mujoco
        scene = getattr(config, "scene", None)
        eye = getattr(config, "eye_camera", "camera") or "camera"
        arm = getattr(config, "arm", None)
        if arm is not None:
            self.sim = Sim(eye_camera=eye, arm=arm)
        else:
            self.sim = Sim(scene, eye_camera=eye) if scene else Sim()
        m = self.model = self.sim.model
        self.data = self.sim.data
        names = trace.get("joint_names")
        names = [str(s) for s in names.tolist()] if names is not None else self.sim.joint_names
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
        if any(i < 0 for i in ids):
            ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in self.sim.joint_names]
        self.qadr = np.array([m.jnt_qposadr[i] for i in ids])
        self.obj_adr = self._object_qpos(program, trace)
        self.fingers = self._fingers()
        self.ext_cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "external")
        self.eye_cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, eye)
        if self.eye_cam < 0:  # a robot without a camera: the external view alone
            self.eye_size, self.eye_fovy, self.eye_f = (0, 0), 0.0, 0.0
            self.ext_fovy = float(m.cam_fovy[self.ext_cam]) if self.ext_cam >= 0 else 45.0
            return
        w, h = (int(v) for v in m.cam_resolution[self.eye_cam])
        self.eye_size = (w, h) if w > 1 and h > 1 else (320, 240)
        self.eye_fovy = float(m.cam_fovy[self.eye_cam])
        self.eye_f = 0.5 * self.eye_size[1] / math.tan(math.radians(self.eye_fovy) / 2.0)
        self.ext_fovy = float(m.cam_fovy[self.ext_cam]) if self.ext_cam >= 0 else 45.0

    def _object_qpos(self, program: Any, trace: Mapping[str, np.ndarray]) -> int | None:
        mj, m = self.mj, self.model
        obj = trace.get("object_true")
        if obj is None or not np.any(obj):
            return None
        target = getattr(getattr(program, "instruction", None), "target", None)
        name = getattr(target, "name", None)
        if name == "object":
            name = self.sim.designated_object
        b = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, name) if name else -1
        if b < 0 or m.body_jntnum[b] < 1:
            return None
        j = int(m.body_jntadr[b])
        return int(m.jnt_qposadr[j]) if m.jnt_type[j] == mj.mjtJoint.mjJNT_FREE else None

    def _fingers(self) -> tuple[list[int], float, float]:
        """qpos addresses of the gripper's joints (the actuated one and those coupled to it)."""
        mj, m = self.mj, self.model
        a = mj.mj_name2id(m, mj.mjtObj.mjOBJ_ACTUATOR, "gripper")
        if a < 0 or m.actuator_trntype[a] != mj.mjtTrn.mjTRN_JOINT:
            return [], 0.0, 0.0
        j0 = int(m.actuator_trnid[a, 0])
        joints = [j0]
        for e in range(m.neq):
            if m.eq_type[e] == mj.mjtEq.mjEQ_JOINT and int(m.eq_obj1id[e]) == j0:
                joints.append(int(m.eq_obj2id[e]))
        closed, opened = (float(v) for v in m.actuator_ctrlrange[a])
        return [int(m.jnt_qposadr[j]) for j in joints], closed, opened

    def set_state(self, trace: Mapping[str, np.ndarray], k: int) -> None:
        d = self.data
        d.qpos[self.qadr] = trace["q"][k]
        if self.obj_adr is not None:
            d.qpos[self.obj_adr : self.obj_adr + 3] = trace["object_true"][k]
        adrs, closed, opened = self.fingers
        if adrs and "gripper" in trace:
            g = min(1.0, max(0.0, float(trace["gripper"][k])))
            d.qpos[adrs] = opened + g * (closed - opened)
        self.mj.mj_forward(self.model, d)


def write_video(
    program: Any,
    config: Any,
    trace: Mapping[str, np.ndarray],
    out_path: Path,
    *,
    fps: float = FPS,
    size: tuple[int, int] = EXTERNAL_SIZE,
    progress: Callable[[int, int], None] | None = None,
) -> VideoInfo:
    """Replay a recorded run and write the external and eye-in-hand views side by side.

    Args:
        program: The typed program that ran (its walls, target and ``keep_visible`` margin).
        config: The run's :class:`~reactive_dsl.runtime.run.RunConfig` (a ``scene`` attribute,
            if it has one, names the MJCF scene; default the bundled one).
        trace: The run's trace (``t``, ``q``; ``object_true``, ``feature_true``, ``target_est``,
            ``push``, ``tcp_true``, ``gripper``, ``phase``, ``status`` if present).
        out_path: The mp4 file to write (its folder is created).
        fps: Frames per second; frames sample the run in real time.
        size: ``(width, height)`` of the external view, px.
        progress: Called with ``(frames done, frames total)`` now and then.

    Returns:
        What was written.

    Raises:
        RenderError: Offscreen rendering or mp4 encoding is unavailable, or the trace is empty.
    """
    import cv2

    t0 = time.perf_counter()
    t = np.asarray(trace.get("t", np.zeros(0)), dtype=float)
    if t.size == 0 or "q" not in trace:
        raise RenderError("the trace holds no cycles to replay")
    _check_backend()
    rp = _Replay(program, config, trace)
    mj = rp.mj
    width, height = (int(v) for v in size)
    ext = _renderer(mj, rp.model, width, height)
    try:
        eye = _renderer(mj, rp.model, *rp.eye_size) if rp.eye_cam >= 0 else None
    except RenderError:
        ext.close()
        raise
    ext_opt = mj.MjvOption()
    ext_opt.geomgroup[3] = 0  # the scene's fixed wall marker: the program's walls are drawn
    eye_opt = mj.MjvOption()
    eye_opt.geomgroup[3] = 0
    eye_opt.sitegroup[:] = 0
    scale = height / rp.eye_size[1] if eye is not None else 0.0
    eye_w = round(rp.eye_size[0] * scale)
    frame_size = (width + eye_w, height)
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    try:
        writer, codec = open_writer(cv2, out_path, fps, frame_size)
    except RenderError:
        ext.close()
        if eye is not None:
            eye.close()
        raise
    lo, hi = _workspace(trace)
    walls = _walls(program)
    boxes = [_wall_box(w, lo, hi) for w in walls]
    kv = getattr(getattr(program, "instruction", None), "keep_visible", None)
    margin = float(kv.margin_px) if kv is not None else None
    frames = _frame_cycles(t, fps)
    has = {c: c in trace and np.asarray(trace[c]).size > 0 for c in trace}
    try:
        for i, k in enumerate(frames.tolist()):
            rp.set_state(trace, k)
            ext.update_scene(rp.data, camera=rp.ext_cam, scene_option=ext_opt)
            _add_wall_geoms(mj, ext.scene, [(c, h) for c, h, _ in boxes])
            left = cv2.cvtColor(ext.render(), cv2.COLOR_RGB2BGR)
            _overlay_external(cv2, left, rp, trace, k, boxes, has)
            if eye is None:
                writer.write(np.ascontiguousarray(left))
            else:
                eye.update_scene(rp.data, camera=rp.eye_cam, scene_option=eye_opt)
                right = cv2.cvtColor(eye.render(), cv2.COLOR_RGB2BGR)
                right = cv2.resize(right, (eye_w, height), interpolation=cv2.INTER_LINEAR)
                _overlay_eye(cv2, right, rp, trace, k, walls, lo, hi, margin, scale, has)
                writer.write(np.ascontiguousarray(np.hstack([left, right])))
            if progress is not None and i % 10 == 0:
                progress(i, len(frames))
    except RenderError:
        raise
    except Exception as e:  # a GL failure mid-way
        raise RenderError(f"rendering the replay failed: {e}; {_HINT}") from e
    finally:
        writer.release()
        ext.close()
        if eye is not None:
            eye.close()
    if progress is not None:
        progress(len(frames), len(frames))
    return VideoInfo(out_path, len(frames), fps, frame_size, time.perf_counter() - t0, codec)


def _overlay_external(cv2, img, rp: _Replay, trace, k: int, boxes, has) -> None:
    d = rp.data
    size = (img.shape[1], img.shape[0])
    if rp.ext_cam >= 0:
        pos, xmat = d.cam_xpos[rp.ext_cam], d.cam_xmat[rp.ext_cam]
        for _, _, corners in boxes:
            dense = _densify(np.vstack([corners, corners[:1]]), 20)
            uv, depth = _project_mj_camera(dense, pos, xmat, rp.ext_fovy, size)
            _polyline(cv2, img, uv, depth > 0.05, _WALL_BGR)
        if has.get("push") and has.get("tcp_true"):
            f = np.asarray(trace["push"][k], dtype=float)
            mag = float(np.linalg.norm(f))
            if mag > 1e-6:
                a = np.asarray(trace["tcp_true"][k], dtype=float)
                tail = a - f / mag * 0.05 - f * 0.004  # 4 mm per N, ending 5 cm short of the TCP
                uv, depth = _project_mj_camera(np.vstack([tail, a - f / mag * 0.05]), pos,
                                               xmat, rp.ext_fovy, size)  # fmt: skip
                if np.all(depth > 0.05) and np.all(np.isfinite(uv)):
                    p0, p1 = (tuple(np.round(x).astype(int).tolist()) for x in uv)
                    cv2.arrowedLine(img, p0, p1, _PUSH_BGR, 4, cv2.LINE_AA, tipLength=0.3)
                    _label(cv2, img, f"push {mag:.0f} N", (p0[0] + 5, p0[1] - 8), _PUSH_BGR)
    t = float(trace["t"][k])
    text = f"t = {t:5.2f} s"
    if has.get("phase"):
        ph = int(trace["phase"][k])
        text += f"   {PHASES[ph] if 0 <= ph < len(PHASES) else ph}"
    if has.get("status"):
        st = int(trace["status"][k])
        if st > 0:
            text += f"   QP {STATUS_NAMES[st] if st < len(STATUS_NAMES) else st}"
    _label(cv2, img, text, (10, 22))
    _label(cv2, img, "external view", (10, img.shape[0] - 12))


def _overlay_eye(cv2, img, rp: _Replay, trace, k, walls, lo, hi, margin, scale, has) -> None:
    pos, rot = rp.sim.camera_pose()
    f, (w, h) = rp.eye_f, rp.eye_size
    cu, cv = (w - 1) / 2.0, (h - 1) / 2.0
    # where each wall meets the table top (z = 0), or its outline for a horizontal wall
    for wall in walls:
        _, _, corners = _wall_box(wall, lo, hi)
        if wall.axis == 2:
            ring = np.vstack([corners, corners[:1]])
        else:
            ring = corners[corners[:, 2] <= lo[2] + 1e-9]
            ring = ring.copy()
            ring[:, 2] = 0.0
        dense = _densify(ring, 60)
        uv, depth = _project_cv(dense, pos, rot, f, cu, cv)
        _polyline(cv2, img, uv, depth > 0.02, _WALL_BGR, scale)
    if margin is not None:
        m0 = round(margin * scale)
        cv2.rectangle(img, (m0, m0), (img.shape[1] - 1 - m0, img.shape[0] - 1 - m0),
                      _MARGIN_BGR, 1, cv2.LINE_AA)  # fmt: skip
    if has.get("target_est"):
        est = np.asarray(trace["target_est"][k], dtype=float)
        if np.all(np.isfinite(est)):
            uv, depth = _project_cv(est, pos, rot, f, cu, cv)
            if depth[0] > 0.02:
                _mark_feature(cv2, img, uv[0] * scale, _EST_BGR, cross=False)
    if has.get("feature_true"):
        ft = np.asarray(trace["feature_true"][k], dtype=float)
        if np.all(np.isfinite(ft)):
            _mark_feature(cv2, img, ft * scale, _TRUE_BGR, cross=True)
            fm, on = trace.get("feature_margin"), trace.get("visibility_on")
            in_force = on is None or not np.any(on) or bool(on[k])
            if fm is not None and not fm[k] >= 0.0 and in_force:
                _label(cv2, img, "target outside the image", (10, 48), (80, 80, 255))
    _label(cv2, img, "eye-in-hand camera", (10, img.shape[0] - 12))
    if has.get("feature_true") or has.get("target_est"):
        x = _label(cv2, img, "+ true target", (10, 22), _TRUE_BGR)
        _label(cv2, img, "o perceived", (x, 22), _EST_BGR)
