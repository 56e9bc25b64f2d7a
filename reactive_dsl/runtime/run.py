"""Run a program in the bundled MuJoCo world (or a user's scene) through the embedding API.

The loop is exactly what a user's own loop does with a real arm: measure, perceive, call
:meth:`Interpreter.step`, send the command. Everything it records for the report that is not
the controller's belief (true TCP/elbow positions, the target's true projection, pushes) is
read from the simulator.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from reactive_dsl import __version__
from reactive_dsl.compile import CompileOptions
from reactive_dsl.jsonio import write_json
from reactive_dsl.runtime.interpreter import Interpreter, Measurements
from reactive_dsl.runtime.summary import RelaxedRows, RobotEntry, RobotFrame, Stats, Summary
from reactive_dsl.runtime.trace import PHASES, Trace

SETTLE_AFTER_DONE_S = 0.5  # keep simulating briefly after the outcome, to see the arm stop
STATUS_CODE = {"optimal": 0, "relaxed": 1, "fallback": 2}
VIOLATION_TOL = 1e-6
TORQUE_TOL = 1e-6  # N m over tau_max before a demanded torque counts as a violation
WALL_CROSS_TOL_M = 1e-3  # a wall crossed by more than this fails the run
ACTIVE_TOL = 1e-6  # a row is active when A u is this close (relative) to a bound


@dataclass
class RunConfig:
    """Options of one simulated run (the CLI's ``rtask run`` flags)."""

    scenario: str = "nominal"
    robust: bool | None = None
    backend: str = "daqp"
    seed: int = 0
    duration: float | None = None
    perception: str = "camera"  # "camera" or "truth"
    second_stage: bool = True
    camera_latency_s: float = 0.05
    truth_noise_px: float = 1.0
    q0: tuple[float, ...] | None = None  # arm start (default: the scene's `home` keyframe)
    scene: str | None = None  # MJCF scene to simulate (default: the bundled one)
    eye_camera: str = "camera"  # the scene's eye-in-hand camera
    placements: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    #: The world's errors: a preset (``none``, ``within``, ``beyond``) or a TOML file; None
    #: takes the scenario's ``[errors]`` table (none in the built-ins).
    errors: str | None = None
    #: Every error magnitude times this (1 = as given).
    error_scale: float = 1.0
    #: A ``.calib.toml`` of ``rtask calibrate``: its friction model replaces the robot's (in
    #: :func:`run_program`) and its boxes serve a ``robust`` written without numbers.
    calibration: str | None = None
    #: What ``robot.plant.describe`` made of a user's robot file (its plant is simulated);
    #: None for the bundled scene (or ``scene``).
    arm: Any = None
    #: Keep the hand's lowest point above the scene's table (a row the scene adds, see
    #: :mod:`reactive_dsl.compile.families.support`); False leaves the table to the physics.
    support: bool = True


@dataclass
class RunResult:
    summary: Summary
    trace: Trace
    interpreter: Interpreter
    meta: dict[str, Any] = field(default_factory=dict)


def _stats_us(ns: np.ndarray) -> Stats:
    us = np.asarray(ns, dtype=float) / 1000.0
    if us.size == 0:
        return Stats(mean=0.0, p50=0.0, p99=0.0, max=0.0)
    return Stats(
        mean=float(us.mean()),
        p50=float(np.percentile(us, 50)),
        p99=float(np.percentile(us, 99)),
        max=float(us.max()),
    )


def run_program(
    program: Any,
    config: RunConfig | None = None,
    *,
    robot: Any = None,
    sim: Any = None,
    progress: Callable[[float, float], None] | None = None,
    on_cycle: Callable[[int, Trace, Any], None] | None = None,
) -> RunResult:
    """Run ``program`` in the simulator until its outcome (or the duration) and summarise.

    Args:
        program: a typed program.
        config: run options.
        robot: the controller's model (default: the bundled arm).
        sim: a :class:`~reactive_dsl.sim.Sim` (default: the bundled scene with the scenario).
        progress: called with the simulated time and the run's length now and then.
        on_cycle: called with ``(k, trace, sim)`` after cycle ``k`` is recorded, outside the
            controller's step (e.g. a live viewer); it must not write into ``sim``.
    """
    from reactive_dsl.robot import Robot
    from reactive_dsl.sim import load_scenario

    cfg = config or RunConfig()
    robot = robot or Robot.bundled()
    if cfg.calibration is not None:
        from reactive_dsl.runtime.calibration import apply_calibrated_friction

        apply_calibrated_friction(robot, cfg.calibration)
    if sim is None:
        sim = make_sim(cfg, load_scenario(cfg.scenario))
    interp = Interpreter(program, robot, compile_options(cfg, sim, robot))
    return simulate(interp, sim, cfg, progress=progress, on_cycle=on_cycle)


def compile_options(cfg: RunConfig, sim: Any = None, robot: Any = None) -> CompileOptions:
    """The compile options a run's config implies (with a calibration's robust boxes, and
    with ``sim`` and ``robot`` the scene's table under the hand unless ``cfg.support`` is
    off)."""
    calibrated = None
    if cfg.calibration is not None:
        from reactive_dsl.runtime.calibration import load_calibration

        boxes = load_calibration(Path(cfg.calibration), 0, check_friction=False).boxes
        calibrated = tuple(sorted(boxes.items())) or None
    support = None
    if cfg.support and sim is not None and robot is not None:
        support = support_of(sim, robot, cfg.q0)
    return CompileOptions(
        backend=cfg.backend, robust=cfg.robust, second_stage=cfg.second_stage,
        calibrated=calibrated, support=support,
    )  # fmt: skip


def support_of(sim: Any, robot: Any, q0: Any = None) -> Any:
    """The table under ``robot``'s hand in ``sim``'s scene at the start pose, as the compiler's
    :class:`~reactive_dsl.compile.families.support.SupportSurface` (None: no table)."""
    from reactive_dsl.compile.families.support import SupportSurface
    from reactive_dsl.robot.plant import TCP

    found = sim.support_surface(robot.frame_source(TCP), q0)
    if found is None:
        return None
    return SupportSurface(found.top_z, found.points, objects=found.objects)


def scene_support(choice: Any) -> Any:
    """:func:`support_of` for a robot choice (``robot.choice``) in its own scene: what a run of
    it compiles with (``rtask explain`` shows the same rows)."""
    from reactive_dsl.sim import load_scenario

    cfg = RunConfig(perception="truth")
    if not choice.bundled:
        cfg.scene, cfg.arm = str(choice.scene), choice.arm
    return support_of(make_sim(cfg, load_scenario("nominal")), choice.robot)


def make_sim(cfg: RunConfig, scenario: Any) -> Any:
    """The simulator a run's config asks for (the bundled scene unless ``cfg.scene``)."""
    from reactive_dsl.sim import Sim

    extra: dict[str, Any] = {} if cfg.scene is None else {"scene": cfg.scene}
    if cfg.arm is not None:  # a user's robot file: its described plant
        extra = {"arm": cfg.arm}
    return Sim(
        **extra,
        errors=error_spec(cfg, scenario),
        eye_camera=cfg.eye_camera,
        scenario=scenario,
        seed=cfg.seed,
        camera=cfg.perception == "camera",
        camera_latency_s=cfg.camera_latency_s,
        placements=cfg.placements,
    )


def error_spec(cfg: RunConfig, scenario: Any) -> Any:
    """The world's errors a run's config asks for: ``cfg.errors`` (a preset or a file), else
    the scenario's ``[errors]``, times ``cfg.error_scale``; None for an exact world."""
    from reactive_dsl.sim.errors import load_errors

    spec = load_errors(cfg.errors) if cfg.errors is not None else scenario.errors
    if spec is not None and cfg.error_scale != 1.0:
        spec = spec.scaled(cfg.error_scale)
    return spec


def simulate(
    interp: Interpreter,
    sim: Any,
    cfg: RunConfig,
    *,
    progress: Callable[[float, float], None] | None = None,
    on_cycle: Callable[[int, Trace, Any], None] | None = None,
) -> RunResult:
    """The run loop: reset ``interp`` and ``sim``, step both until the outcome, summarise.

    :func:`run_program` builds both for one run; the episode runner
    (:mod:`reactive_dsl.runtime.episode`) keeps them and calls this once per episode.

    Args:
        interp: the controller (its compiled QP is kept; its run state is reset).
        sim: the simulator, with the scenario and seed the run uses (reset to the start).
        cfg: run options (``q0``, ``duration``, perception, and what the summary records).
        progress: called with the simulated time and the run's length now and then.
        on_cycle: called with ``(k, trace, sim)`` after cycle ``k`` is recorded, outside the
            controller's step (e.g. a live viewer); it must not write into ``sim``.
    """
    from reactive_dsl.robot.plant import ELBOW, TCP
    from reactive_dsl.runtime.perception_loop import PerceptionLoop

    program = interp.program
    robot = interp.robot
    interp.reset()
    tc = interp.tc
    target_name = interp.target_name
    if target_name == "object":
        target_name = sim.designated_object
    perception = None
    if target_name is not None:
        perception = PerceptionLoop(cfg.perception, sim, robot, target_name, cfg)
    duration = cfg.duration if cfg.duration is not None else tc.timeout + 2.0
    capacity = int(np.ceil(duration / sim.dt)) + 2
    # The simulator's truth is read by the file's frame names (robot.frame_names): a site, a
    # body or a camera, whatever the role was mapped to.
    walls = [(robot.frame_source(w.body), "xyz".index(w.axis), w.sign, w.value) for w in tc.walls]
    tcp_name, elbow_name = robot.frame_source(TCP), robot.frame_source(ELBOW)
    n_rows = tc.qp.m
    trace = Trace(capacity, robot.n, n_rows, len(walls))
    cam_spec = robot.camera
    kv = tc.keep_visible
    kv_slice = tc.slices.get("target_valid") if kv is not None else None
    meas = sim.reset(cfg.q0)
    m = Measurements()
    done_at = None
    wall_time = time.perf_counter()
    cols = trace.cols
    interrupted = False
    try:
        while trace.k < capacity - 1:
            t = meas.t
            if perception is not None:
                perception.update(t, m)
            m.tau = meas.tau
            m.gripper = meas.gripper
            cmd = interp.step(meas.q, meas.dq, m, t)
            k = trace.k
            res = interp.last_result
            cols["t"][k] = t
            cols["q"][k] = meas.q
            cols["dq"][k] = meas.dq
            cols["tau"][k] = meas.tau
            cols["q_ref"][k] = cmd.q_ref
            cols["dq_ref"][k] = cmd.dq_ref
            cols["tau_ff"][k] = cmd.tau_ff
            cols["u"][k] = interp.u
            cols["x"][k] = interp.x
            cols["x_ref"][k] = interp.x_ref
            cols["dx_ref"][k] = interp.dx_ref
            cols["goal"][k] = interp.goal_position
            if m.target_valid and m.target_position is not None:
                cols["target_est"][k] = m.target_position
            cols["timings_ns"][k] = interp.timings
            if res is not None:  # None: the first call was a fault (a braking command)
                cols["status"][k] = STATUS_CODE[res.status]
                cols["slack"][k] = res.slack
                tc.qp.active_rows(cols["active"][k], ACTIVE_TOL)
            cols["phase"][k] = PHASES.index(cmd.status.phase)
            cols["gripper"][k] = cmd.gripper
            if interp.force_estimate is not None:
                cols["force_est"][k] = interp.force_estimate
            # ground truth from the simulator
            cols["tcp_true"][k] = sim.frame_position(tcp_name)
            cols["elbow_true"][k] = sim.frame_position(elbow_name)
            if target_name is not None:
                obj = sim.body_position(target_name)
                cols["object_true"][k] = obj
            for j, (body, axis, sign, value) in enumerate(walls):
                cols["wall_margin"][k, j] = sign * (sim.frame_position(body)[axis] - value)
            if cam_spec is not None and target_name is not None:
                cam_pos, cam_rot = sim.camera_pose()
                c = cam_rot.T @ (obj - cam_pos)
                if c[2] > 1e-6:
                    fu = cam_spec.focal_px * c[0] / c[2] + cam_spec.cu
                    fv = cam_spec.focal_px * c[1] / c[2] + cam_spec.cv
                    cols["feature_true"][k] = (fu, fv)
                    cols["feature_margin"][k] = min(
                        fu, cam_spec.width - 1 - fu, fv, cam_spec.height - 1 - fv
                    )
                else:
                    cols["feature_margin"][k] = -np.inf
            if kv_slice is not None:
                cols["visibility_on"][k] = interp.p[kv_slice][0] > 0.5
            cols["push"][k] = sim.push_force()
            if hasattr(sim, "joint_state"):
                sim.joint_state(cols["q_true"][k], cols["dq_true"][k])
            trace.k += 1
            if on_cycle is not None:
                on_cycle(k, trace, sim)
            if cmd.status.done and done_at is None:
                done_at = t
            if done_at is not None and t - done_at >= SETTLE_AFTER_DONE_S:
                break
            if progress is not None and k % 50 == 0:
                progress(t, duration)
            meas = sim.step(cmd.q_ref, cmd.dq_ref, cmd.tau_ff, cmd.gripper)
            cols["torque_excess"][k] = getattr(sim, "torque_excess", -np.inf)
            cols["torque_saturated"][k] = getattr(sim, "torque_saturated", False)
            cols["scene_contact"][k] = getattr(sim, "scene_contact", False)
            cols["object_contact"][k] = getattr(sim, "object_contact", False)
    except KeyboardInterrupt:  # SIGINT: stop, and summarise what ran
        interrupted = True
    wall_time = time.perf_counter() - wall_time
    status = interp.status
    if interrupted and not status.done:
        outcome, message = "interrupted", f"interrupted after {trace.k * sim.dt:.2f} s"
    elif not status.done:
        outcome, message = "timeout", f"no outcome within the {duration:g} s run"
    else:
        outcome, message = status.outcome, status.message
    if outcome == "grasped" and target_name is not None and not sim.object_held(target_name):
        outcome, message = "fault", f"the gripper closed but `{target_name}` is not held"
    summary = summarise(trace, interp, sim, outcome, message, cfg, program, target_name is not None)
    summary.interrupted = interrupted
    summary.fault = status.fault
    meta = {"wall_time_s": wall_time, "scene": cfg.scene}
    return RunResult(summary=summary, trace=trace, interpreter=interp, meta=meta)


def summarise(
    trace: Trace,
    interp: Interpreter,
    sim: Any,
    outcome: str,
    message: str,
    cfg: RunConfig,
    program: Any,
    has_object: bool,
) -> Summary:
    """Summary keys of DESIGN.md, computed from the trace's ground-truth columns."""
    robot = interp.robot
    tc = interp.tc
    q = trace["q"]
    joint_viol = int(
        np.count_nonzero(
            np.any(
                (q > robot.q_max + VIOLATION_TOL)
                | (q < robot.q_min - VIOLATION_TOL)
                | (np.abs(trace["dq"]) > robot.dq_max + 1e-3),
                axis=1,
            )
        )
    )
    # the servo law's demand (feed-forward plus PD terms, before the actuator's clip): the
    # measured torque is already clipped and can never exceed the limit
    torque_viol = int(np.count_nonzero(trace["torque_excess"] > TORQUE_TOL))
    torque_sat = int(np.count_nonzero(trace["torque_saturated"]))
    contact = int(np.count_nonzero(trace["scene_contact"]))
    touched = int(np.count_nonzero(trace["object_contact"]))
    wm = trace["wall_margin"]
    wall_min = float(wm.min()) if wm.size else None
    # visibility is judged while `keep_visible` is in force (for `grasp`: until the pre-grasp
    # pose; the last approach is blind by design)
    fm = trace["feature_margin"][trace["visibility_on"]]
    if tc.keep_visible is not None and has_object and fm.size:
        finite = fm[np.isfinite(fm)]  # -inf: behind the camera, no projection (strict JSON)
        vis_min = float(finite.min()) if finite.size else None
        outside = int(np.count_nonzero(~(fm >= 0.0)))
    else:
        vis_min, outside = None, 0
    timings = trace["timings_ns"]
    qp_ns = timings[:, 2] + timings[:, 3] + timings[:, 4]
    status = trace["status"]
    goal = trace["goal"]
    tcp = trace["tcp_true"]
    final_err = float(np.linalg.norm(tcp[-1] - goal[-1])) if len(tcp) else float("nan")
    relaxed = []
    slack = trace["slack"]
    for lay in tc.qp.blocks:
        if lay.hard:
            continue
        s = slack[:, lay.start : lay.stop]
        if s.size == 0:
            continue
        per_cycle = s.max(axis=1)
        cycles = int(np.count_nonzero(per_cycle > 1e-9))
        if cycles:
            fam = lay.tag
            span = getattr(fam, "span", None)
            relaxed.append(
                RelaxedRows(
                    name=lay.name,
                    source=getattr(fam, "source", ""),
                    line=getattr(span, "line", None),
                    column=getattr(span, "column", None),
                    cycles=cycles,
                    max_slack=float(per_cycle.max()),
                    frames=list(fam.frames()) if hasattr(fam, "frames") else [],
                )
            )
    wall_names = {w.name for w in tc.walls}
    walls_relaxed = sum(r.cycles for r in relaxed if r.name in wall_names)
    wall_crossed = wall_min is not None and wall_min < -WALL_CROSS_TOL_M
    hard_ok = joint_viol == 0 and torque_viol == 0 and not wall_crossed and walls_relaxed == 0
    success = outcome in ("reached", "grasped") or (
        outcome == "timeout" and program.instruction.action == "track"
    )
    return Summary(
        success=bool(success and hard_ok),
        outcome=outcome,
        robust=tc.robust,
        cycles=trace.k,
        sim_time_s=float(trace.k * sim.dt),
        final_position_error_m=final_err,
        cycle_us=_stats_us(timings[:, 5]),
        qp_us=_stats_us(qp_ns),
        qp_infeasible_cycles=int(np.count_nonzero(status > 0)),
        wall_min_margin_m=wall_min,
        visibility_min_margin_px=vis_min,
        frames_target_outside=outside,
        joint_limit_violations=joint_viol,
        torque_limit_violations=torque_viol,
        torque_saturated_cycles=torque_sat,
        scene_contact_cycles=contact,
        object_contact_cycles=touched,
        max_push_N=float(sim.max_push_N),
        message=message,
        rtask_version=__version__,
        program=program.source.strip(),
        scenario=cfg.scenario,
        backend=cfg.backend,
        perception=cfg.perception,
        seed=cfg.seed,
        relaxed=relaxed,
        fallback_cycles=int(np.count_nonzero(status == 2)),
        target_left_image=outside > 0,
        wall_crossed=bool(wall_crossed),
        wall_relaxed_cycles=int(walls_relaxed),
        errors=errors_in_force(sim, cfg),
        robot=robot_entry(robot),
    )


def robot_entry(robot: Any) -> RobotEntry | None:
    """``summary.json``'s ``robot``: file, joints, frames and the defaults that were used."""
    arm = getattr(robot, "arm", None)
    if arm is None:
        return None
    return RobotEntry(
        name=arm.name,
        file=arm.path.name,
        joints=list(arm.joint_names),
        frames={
            r: RobotFrame(name=f.name, kind=f.kind, origin=f.origin) for r, f in arm.frames.items()
        },
        defaults=list(arm.defaults),
        notes=list(arm.notes),
    )


def write_summary(summary: Summary, out: Path) -> None:
    """``out/summary.json`` in strict JSON (non-finite numbers as null), replaced whole."""
    write_json(out / "summary.json", summary.model_dump())


def errors_in_force(sim: Any, cfg: RunConfig) -> dict[str, Any]:
    """The world's error magnitudes and constant draws for ``summary.json`` ({} = none)."""
    model = getattr(sim, "errors", None)
    if model is None:
        return {}
    return {
        "source": cfg.errors if cfg.errors is not None else f"scenario {cfg.scenario}",
        "scale": cfg.error_scale,
        **model.in_force(),
        **getattr(sim, "plant_factors", {}),
    }


def write_outputs(result: RunResult, out: Path) -> None:
    """``summary.json`` (``complete`` as the summary says: false until the caller has written
    everything) and ``trace.npz`` into ``out`` (created)."""
    out.mkdir(parents=True, exist_ok=True)
    write_summary(result.summary, out)
    result.trace.save(out / "trace.npz", trace_meta(result))


def trace_meta(result: RunResult) -> dict[str, np.ndarray]:
    """What ``trace.npz`` holds beside the per-cycle columns, so a recording can be redrawn
    (figures, Rerun, the viewer) without the robot or the controller's constants."""
    tc = result.interpreter.tc
    robot = result.interpreter.robot
    cam = getattr(robot, "camera", None)
    return {
        "row_names": np.array([lay.name for lay in tc.qp.blocks]),
        "row_start": np.array([lay.start for lay in tc.qp.blocks]),
        "row_stop": np.array([lay.stop for lay in tc.qp.blocks]),
        "row_hard": np.array([bool(lay.hard) for lay in tc.qp.blocks]),
        "joint_names": np.array(list(robot.joint_names)),
        "wall_names": np.array([w.name for w in tc.walls]),
        "q_min": np.asarray(robot.q_min, dtype=float),
        "q_max": np.asarray(robot.q_max, dtype=float),
        "dq_max": np.asarray(robot.dq_max, dtype=float),
        "tau_max": np.asarray(robot.tau_max, dtype=float),
        "image_size": np.array([cam.width, cam.height] if cam is not None else [], dtype=int),
        "scene": np.array(str(result.meta.get("scene") or "")),
    }
