"""A recorded run as a Rerun recording (``.rrd``), built from the trace after the run.

Nothing here runs in the control loop: :func:`write_rerun` reads a finished trace (a run's
``Trace`` columns, or a ``trace.npz`` and its ``summary.json``) and sends it to a file sink
column by column (``send_columns``), so a 20 s run (5000 cycles) costs well under a second of
logging. Everything lies on two timelines: ``sim_time`` (simulated seconds) and ``cycle``.

Entities:

- ``world/``: the TCP and elbow (points and their paths), the arm as a line through its
  joints (when the scene can be loaded), the target (true and estimated), the goal, the
  reference ``x_ref``, the push as an arrow at the TCP, and every wall as a translucent plane;
- ``joints/{position,velocity,torque}/<joint>``: each joint's state with its limits beside it
  (``.../min``, ``.../max``);
- ``walls/<wall>``: each wall's signed margin (m); ``camera/``: eye-in-hand images rendered
  from a replay of the trace with the perceived target on them, the target's true pixel track
  inside the image borders and the ``keep_visible`` margin, and its margin (px);
- ``qp/``: active rows (total and per block), slack per relaxable block, the solve status;
- ``timings/<part>_us``: wall time of each part of the controller's step;
- ``summary`` and ``program``: the run's summary and source, as text.

Requires ``rerun-sdk`` (``pip install 'reactive-dsl[rerun]'``); written for rerun-sdk 0.46
(``RecordingStream.send_columns``, ``rr.TimeColumn(..., duration=...)``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from reactive_dsl.errors import RenderError
from reactive_dsl.jsonio import dumps
from reactive_dsl.report.inputs import STATUS_NAMES, walls_of
from reactive_dsl.runtime.trace import PHASES, TIMINGS

#: The Rerun application id of the recordings this module writes.
APPLICATION_ID = "rtask"
#: The arm's pose is logged at this rate (every 10th cycle at 250 Hz), Hz.
ARM_RATE_HZ = 25.0
#: Eye-in-hand images per simulated second (rendered after the run from the trace).
IMAGES_HZ = 5.0
#: Metres of arrow per newton of push.
PUSH_M_PER_N = 0.004

_COLOURS = {
    "tcp": (40, 120, 255),
    "elbow": (160, 90, 220),
    "target": (255, 140, 0),
    "estimate": (255, 215, 0),
    "goal": (60, 200, 60),
    "reference": (120, 200, 255),
    "arm": (200, 200, 200),
    "push": (255, 80, 0),
    "wall": (230, 40, 40, 56),
    "border": (200, 200, 200),
}


@dataclass(frozen=True)
class RerunInfo:
    """What :func:`write_rerun` wrote: the file, cycles and entity paths logged."""

    path: Path
    cycles: int
    entities: tuple[str, ...]
    images: int = 0
    images_error: str | None = None


def _rerun() -> Any:
    try:
        import rerun as rr
    except ImportError as e:
        from reactive_dsl.errors import ReactiveDSLError

        raise ReactiveDSLError(
            "Rerun recordings need rerun-sdk: pip install 'reactive-dsl[rerun]'"
        ) from e
    return rr


def _names(trace: Mapping[str, np.ndarray], key: str, n: int, prefix: str) -> list[str]:
    raw = trace.get(key)
    names = [str(s) for s in np.asarray(raw).tolist()] if raw is not None else []
    return names if len(names) == n else [f"{prefix}{i + 1}" for i in range(n)]


def _path_part(name: str) -> str:
    """An entity path part for a free-form name (``wall y>=0.2 [tcp]`` -> ``wall_y_ge_0.2_tcp``)."""
    name = name.replace(">=", "_ge_").replace("<=", "_le_")
    out = "".join(c if c.isalnum() or c in "_-." else "_" for c in name).strip("_")
    while "__" in out:
        out = out.replace("__", "_")
    return out or "unnamed"


class _Log:
    """A recording stream with the run's two timelines, bound once."""

    def __init__(self, rr: Any, path: Path, t: np.ndarray) -> None:
        self.rr = rr
        self.rec = rr.RecordingStream(APPLICATION_ID)
        self.rec.save(str(path))
        self.t = t
        self.entities: list[str] = []

    def _index(self, rows: np.ndarray | None = None) -> list[Any]:
        rr = self.rr
        t = self.t if rows is None else self.t[rows]
        cycles = np.arange(self.t.size) if rows is None else np.flatnonzero(rows)
        return [rr.TimeColumn("sim_time", duration=t), rr.TimeColumn("cycle", sequence=cycles)]

    def columns(self, entity: str, columns: Any, rows: np.ndarray | None = None) -> None:
        self.rec.send_columns(entity, indexes=self._index(rows), columns=columns)
        self.entities.append(entity)

    def scalars(self, entity: str, values: np.ndarray, rows: np.ndarray | None = None) -> None:
        v = np.asarray(values, dtype=float)
        if rows is not None:
            v = v[rows]
        self.columns(entity, self.rr.Scalars.columns(scalars=v), rows)

    def limit(self, entity: str, value: float) -> None:
        """A constant (a limit) as a two-point series over the whole run."""
        if not math.isfinite(value) or self.t.size == 0:
            return
        rows = np.zeros(self.t.size, dtype=bool)
        rows[[0, -1]] = True
        self.scalars(entity, np.full(self.t.size, value), rows)

    def static(self, entity: str, archetype: Any) -> None:
        self.rec.log(entity, archetype, static=True)
        self.entities.append(entity)

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()


def _finite_rows(a: np.ndarray) -> np.ndarray:
    return np.all(np.isfinite(a), axis=1)


def _workspace(trace: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    pts = [
        np.asarray(trace[c], dtype=float)
        for c in ("tcp_true", "elbow_true", "object_true")
        if c in trace and np.asarray(trace[c]).size
    ]
    allp = np.vstack(pts) if pts else np.zeros((1, 3))
    allp = allp[_finite_rows(allp)]
    lo, hi = allp.min(axis=0) - 0.25, allp.max(axis=0) + 0.25
    lo[2] = min(lo[2], 0.0)
    return lo, hi


def _arm_chain(scene: str | None, joint_names: list[str]) -> tuple[Any, Any, np.ndarray, list[int]]:
    """MuJoCo model, data, qpos addresses of the joints and the bodies from base to the last."""
    import mujoco

    from reactive_dsl.robot.bundled import SCENE_PATH

    m = mujoco.MjModel.from_xml_path(str(scene or SCENE_PATH))
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in joint_names]
    if not ids or any(i < 0 for i in ids):
        raise ValueError("the scene does not have the trace's joints")
    adr = np.array([m.jnt_qposadr[i] for i in ids])
    chain = []
    b = int(m.jnt_bodyid[ids[-1]])
    while b > 0:
        chain.append(b)
        b = int(m.body_parentid[b])
    return m, mujoco.MjData(m), adr, chain[::-1]


def write_rerun(
    trace: Mapping[str, np.ndarray],
    out_path: Path,
    *,
    summary: Mapping[str, Any] | None = None,
    margin_px: float | None = None,
    images_hz: float = IMAGES_HZ,
) -> RerunInfo:
    """Write a recorded run as a Rerun recording.

    Args:
        trace: The run's columns (as :func:`~reactive_dsl.runtime.trace.load_trace` returns
            them, or ``Trace`` columns plus ``trace_meta``): at least ``t``; each other entity
            is logged when its columns are there.
        out_path: The ``.rrd`` file to write (its folder is created).
        summary: The run's ``summary.json`` content (logged as text; its program gives the
            ``keep_visible`` margin when ``margin_px`` is None).
        margin_px: The ``keep_visible`` margin to draw inside the image, px.
        images_hz: Eye-in-hand images per simulated second, rendered from a replay of the
            trace (offscreen, EGL); 0 for none. Without a renderer the pixel track stays.

    Returns:
        What was written.

    Raises:
        ReactiveDSLError: rerun-sdk is not installed, or the trace holds no cycles.
    """
    rr = _rerun()
    t = np.asarray(trace.get("t", np.zeros(0)), dtype=float)
    if t.size == 0:
        from reactive_dsl.errors import ReactiveDSLError

        raise ReactiveDSLError("the trace holds no cycles to record")
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    if margin_px is None and summary is not None:
        margin_px = _margin_of(str(summary.get("program", "")))
    source = str(summary.get("program", "")) if summary is not None else ""
    log = _Log(rr, out_path, t)
    images, images_error = 0, None
    try:
        if images_hz > 0:
            try:
                images = _images(rr, log, trace, source, images_hz)
            except RenderError as e:
                images_error = str(e)
        _world(rr, log, trace)
        _joints(log, trace)
        _walls(rr, log, trace)
        _camera(rr, log, trace, margin_px)
        _qp(log, trace)
        _timings(log, trace)
        if summary is not None:
            _text(rr, log, summary)
    finally:
        log.close()
    return RerunInfo(out_path, int(t.size), tuple(log.entities), images, images_error)


def _images(rr: Any, log: _Log, trace: Mapping[str, np.ndarray], source: str, hz: float) -> int:
    """Eye-in-hand images of a replay of the trace, with the perceived target projected on them.

    The trace holds no images: each one is rendered from the recorded joint and object
    positions (as ``run.mp4`` is), so it shows what the camera saw, not what the detector got.
    """
    from reactive_dsl.language import check
    from reactive_dsl.report.video import _check_backend, _project_cv, _renderer, _Replay

    if "q" not in trace:
        return 0
    _check_backend()
    program = check(source)[0] if source else None
    scene = str(np.asarray(trace.get("scene", "")).item() or "") or None

    class _Config:
        eye_camera = "camera"

    cfg = _Config()
    cfg.scene = scene  # type: ignore[attr-defined]
    try:
        rp = _Replay(program, cfg, trace)
    except (ValueError, OSError) as e:
        raise RenderError(f"cannot load the run's scene: {e}") from e
    size = np.asarray(trace.get("image_size", []), dtype=int)
    if size.size == 2 and tuple(size.tolist()) != rp.eye_size:
        raise RenderError(f"the scene's camera is {rp.eye_size}, the trace's {tuple(size)}")
    mj = rp.mj
    renderer = _renderer(mj, rp.model, *rp.eye_size)
    opt = mj.MjvOption()
    opt.geomgroup[3] = 0
    opt.sitegroup[:] = 0
    t = np.asarray(trace["t"], dtype=float)
    frames = np.unique(np.searchsorted(t, np.arange(t[0], t[-1] + 1e-9, 1.0 / hz) - 1e-9))
    frames = frames[frames < t.size]
    w, h = rp.eye_size
    cu, cv = (w - 1) / 2.0, (h - 1) / 2.0
    est = np.asarray(trace["target_est"], dtype=float) if "target_est" in trace else None
    try:
        for k in frames.tolist():
            rp.set_state(trace, k)
            renderer.update_scene(rp.data, camera=rp.eye_cam, scene_option=opt)
            img = renderer.render()
            log.rec.set_time("sim_time", duration=float(t[k]))
            log.rec.set_time("cycle", sequence=k)
            log.rec.log("camera/image", rr.Image(img))
            if est is not None and np.all(np.isfinite(est[k])):
                pos, rot = rp.sim.camera_pose()
                uv, depth = _project_cv(est[k], pos, rot, rp.eye_f, cu, cv)
                if depth[0] > 0.02:
                    log.rec.log(
                        "camera/estimate",
                        rr.Points2D(uv, colors=[_COLOURS["estimate"]], radii=[5.0]),
                    )
    except Exception as e:  # a GL failure mid-way: several error types
        raise RenderError(f"rendering the camera images failed: {e}") from e
    finally:
        renderer.close()
        log.rec.reset_time()
    log.entities += ["camera/image", "camera/estimate"]
    return int(frames.size)


def _margin_of(source: str) -> float | None:
    from reactive_dsl.language import check

    program, _ = check(source) if source else (None, [])
    kv = program.instruction.keep_visible if program is not None else None
    return float(kv.margin_px) if kv is not None else None


def _world(rr: Any, log: _Log, trace: Mapping[str, np.ndarray]) -> None:
    log.static("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP)
    for col, name in (("tcp_true", "tcp"), ("elbow_true", "elbow")):
        if col not in trace:
            continue
        p = np.asarray(trace[col], dtype=float)
        c = _COLOURS[name]
        log.columns(
            f"world/{name}",
            rr.Points3D.columns(
                positions=p, colors=np.tile(c, (len(p), 1)), radii=np.full(len(p), 0.012)
            ),
        )
        log.static(f"world/{name}_path", rr.LineStrips3D([p], colors=[c], radii=[0.002]))
    for col, name in (
        ("object_true", "target"),
        ("target_est", "estimate"),
        ("goal", "goal"),
        ("x_ref", "reference"),
    ):
        if col not in trace or not np.asarray(trace[col]).size:
            continue
        p = np.asarray(trace[col], dtype=float)[:, :3]
        rows = _finite_rows(p) & np.any(p != 0.0, axis=1)
        if not rows.any():
            continue
        c = _COLOURS[name]
        k = int(rows.sum())
        log.columns(
            f"world/{name}",
            rr.Points3D.columns(
                positions=p[rows],
                colors=np.tile(c, (k, 1)),
                radii=np.full(k, 0.02 if name == "target" else 0.008),
            ),
            rows,
        )
        if name == "reference":
            log.static(
                "world/reference_path", rr.LineStrips3D([p[rows]], colors=[c], radii=[0.001])
            )
    if "push" in trace and "tcp_true" in trace:
        f = np.asarray(trace["push"], dtype=float)
        rows = np.linalg.norm(f, axis=1) > 1e-9
        # The arrow ends at the TCP: it shows where the push comes from and how hard.
        tip = np.asarray(trace["tcp_true"], dtype=float)
        vec = f * PUSH_M_PER_N
        if rows.any():
            log.columns(
                "world/push",
                rr.Arrows3D.columns(origins=(tip - vec)[rows], vectors=vec[rows]),
                rows,
            )
            off = ~rows & np.concatenate([[False], rows[:-1]])  # the cycle a push ends
            if off.any():
                log.columns(
                    "world/push",
                    rr.Arrows3D.columns(
                        origins=np.zeros((int(off.sum()), 3)), vectors=np.zeros((int(off.sum()), 3))
                    ),
                    off,
                )
    _arm(rr, log, trace)


def _arm(rr: Any, log: _Log, trace: Mapping[str, np.ndarray]) -> None:
    if "q" not in trace:
        return
    import mujoco

    q = np.asarray(trace["q"], dtype=float)
    names = _names(trace, "joint_names", q.shape[1], "joint")
    scene = str(np.asarray(trace.get("scene", "")).item() or "") or None
    try:
        m, d, adr, chain = _arm_chain(scene, names)
    except (ValueError, OSError):
        return  # a scene that is gone or changed: the TCP and elbow paths remain
    t = np.asarray(trace["t"], dtype=float)
    step = (
        max(1, round(1.0 / (ARM_RATE_HZ * float(np.median(np.diff(t))) or 1.0)))
        if t.size > 1
        else 1
    )
    tcp = np.asarray(trace["tcp_true"], dtype=float) if "tcp_true" in trace else None
    for k in range(0, len(q), step):
        d.qpos[adr] = q[k]
        mujoco.mj_kinematics(m, d)
        pts = [d.xpos[b].copy() for b in chain]
        if tcp is not None:
            pts.append(tcp[k])
        log.rec.set_time("sim_time", duration=float(t[k]))
        log.rec.set_time("cycle", sequence=k)
        log.rec.log(
            "world/arm", rr.LineStrips3D([np.array(pts)], colors=[_COLOURS["arm"]], radii=[0.015])
        )
    log.rec.reset_time()
    log.entities.append("world/arm")


def _joints(log: _Log, trace: Mapping[str, np.ndarray]) -> None:
    for col, kind, lim_lo, lim_hi in (
        ("q", "position", "q_min", "q_max"),
        ("dq", "velocity", None, "dq_max"),
        ("tau", "torque", None, "tau_max"),
    ):
        if col not in trace:
            continue
        v = np.asarray(trace[col], dtype=float)
        names = _names(trace, "joint_names", v.shape[1], "joint")
        hi = np.asarray(trace[lim_hi], dtype=float) if lim_hi in trace else None
        lo = np.asarray(trace[lim_lo], dtype=float) if lim_lo in trace else None
        for j, name in enumerate(names):
            base = f"joints/{kind}/{_path_part(name)}"
            log.scalars(base, v[:, j])
            if hi is not None and hi.size == len(names):
                log.limit(base + "/max", float(hi[j]))
                log.limit(base + "/min", float(lo[j]) if lo is not None else -float(hi[j]))


def _walls(rr: Any, log: _Log, trace: Mapping[str, np.ndarray]) -> None:
    walls = walls_of(trace)
    if not walls:
        return
    lo, hi = _workspace(trace)
    drawn: set[tuple[int, float]] = set()
    for w in walls:
        if (w.index, w.value) in drawn:
            continue
        drawn.add((w.index, w.value))
        centre, half = (lo + hi) / 2.0, (hi - lo) / 2.0
        centre[w.index], half[w.index] = w.value, 0.001
        op = ">=" if w.sign > 0 else "<="
        log.static(
            f"world/walls/{w.axis}{'_ge_' if w.sign > 0 else '_le_'}{w.value:g}",
            rr.Boxes3D(
                centers=[centre],
                half_sizes=[half],
                colors=[_COLOURS["wall"]],
                fill_mode="solid",
                labels=[f"{w.axis} {op} {w.value:g} m"],
            ),
        )
    margins = np.asarray(trace.get("wall_margin", np.zeros((0, 0))), dtype=float)
    if margins.ndim == 2 and margins.shape[1] == len(walls):
        for j, w in enumerate(walls):
            log.scalars(f"walls/{_path_part(w.name)}", margins[:, j])
            log.limit(f"walls/{_path_part(w.name)}/zero", 0.0)


def _camera(rr: Any, log: _Log, trace: Mapping[str, np.ndarray], margin: float | None) -> None:
    size = np.asarray(trace.get("image_size", []), dtype=float)
    if size.size == 2:
        w, h = float(size[0]), float(size[1])
        boxes, labels = [[0.0, 0.0, w, h]], ["image"]
        if margin is not None and 2 * margin < min(w, h):
            boxes.append([margin, margin, w - 2 * margin, h - 2 * margin])
            labels.append(f"keep_visible margin {margin:g} px")
        log.static(
            "camera/borders",
            rr.Boxes2D(
                array=boxes,
                array_format=rr.Box2DFormat.XYWH,
                labels=labels,
                colors=[_COLOURS["border"]],
            ),
        )
    if "feature_true" in trace:
        f = np.asarray(trace["feature_true"], dtype=float)
        rows = _finite_rows(f)
        if rows.any():
            k = int(rows.sum())
            log.columns(
                "camera/target",
                rr.Points2D.columns(
                    positions=f[rows],
                    colors=np.tile(_COLOURS["target"], (k, 1)),
                    radii=np.full(k, 4.0),
                ),
                rows,
            )
            log.static(
                "camera/target_track", rr.LineStrips2D([f[rows]], colors=[_COLOURS["target"]])
            )
    if "feature_margin" in trace:
        fm = np.asarray(trace["feature_margin"], dtype=float)
        rows = np.isfinite(fm)
        if rows.any():
            log.scalars("camera/margin_px", fm, rows)


def _qp(log: _Log, trace: Mapping[str, np.ndarray]) -> None:
    if "active" in trace:
        active = np.asarray(trace["active"], dtype=bool)
        log.scalars("qp/active_rows", active.sum(axis=1))
    slack = np.asarray(trace["slack"], dtype=float) if "slack" in trace else None
    names = trace.get("row_names")
    if names is not None and "row_start" in trace and "row_stop" in trace:
        hard = np.asarray(trace.get("row_hard", np.zeros(len(names), dtype=bool)), dtype=bool)
        for i, name in enumerate(np.asarray(names).tolist()):
            a, b = int(trace["row_start"][i]), int(trace["row_stop"][i])
            if b <= a:
                continue
            part = _path_part(str(name))
            if "active" in trace:
                log.scalars(f"qp/active/{part}", np.asarray(trace["active"])[:, a:b].sum(axis=1))
            if slack is not None and not (hard.size == len(names) and hard[i]):
                log.scalars(f"qp/slack/{part}", slack[:, a:b].max(axis=1))
    if "status" in trace:
        log.scalars("qp/status", np.asarray(trace["status"], dtype=float))
    if "phase" in trace:
        log.scalars("phase", np.asarray(trace["phase"], dtype=float))


def _timings(log: _Log, trace: Mapping[str, np.ndarray]) -> None:
    if "timings_ns" not in trace:
        return
    tm = np.asarray(trace["timings_ns"], dtype=float)
    for j, name in enumerate(TIMINGS[: tm.shape[1]]):
        log.scalars(f"timings/{name}_us", tm[:, j] / 1000.0)


def _text(rr: Any, log: _Log, summary: Mapping[str, Any]) -> None:
    body = dumps(dict(summary), indent=2, default=str)
    log.static(
        "summary", rr.TextDocument(f"```json\n{body}\n```", media_type=rr.MediaType.MARKDOWN)
    )
    if summary.get("program"):
        log.static("program", rr.TextDocument(str(summary["program"])))
    legend = ", ".join(f"{i} {n}" for i, n in enumerate(STATUS_NAMES))
    phases = ", ".join(f"{i} {n}" for i, n in enumerate(PHASES))
    log.static("legend", rr.TextDocument(f"qp/status: {legend}\n\nphase: {phases}"))
