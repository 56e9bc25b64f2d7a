"""`reach` end to end in the simulator, judged from the simulator's ground truth (the trace)."""

from __future__ import annotations

import numpy as np
import pytest

from reactive_dsl.language import parse
from reactive_dsl.robot import Robot
from reactive_dsl.runtime import Interpreter, Measurements
from reactive_dsl.runtime.run import RunConfig, run_program
from reactive_dsl.sim import Sim

TRUTH = RunConfig(perception="truth")


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.bundled()


def _targets(count: int) -> list[tuple[float, float, float]]:
    rng = np.random.default_rng(11)
    out = []
    while len(out) < count:
        p = rng.uniform([0.25, 0.0, 0.12], [0.6, 0.75, 0.55])
        # in front of the base (0, 0.4, 0), comfortably inside the arm's reach
        if 0.3 < np.linalg.norm(p - [0.0, 0.4, 0.33]) < 0.62:
            out.append(tuple(np.round(p, 3)))
    return out


def _hard_limits_hold(robot: Robot, res) -> None:
    tr, s = res.trace, res.summary
    q, dq, tau = tr["q"], tr["dq"], tr["tau"]
    assert np.all(q <= robot.q_max) and np.all(q >= robot.q_min), "joint position limit"
    assert np.all(np.abs(dq) <= robot.dq_max), "joint velocity limit"
    assert np.all(np.abs(tau) <= robot.tau_max + 1e-9), "torque limit"
    assert s.joint_limit_violations == 0 and s.torque_limit_violations == 0
    assert np.all(np.isfinite(tr["q_ref"])) and np.all(np.isfinite(tr["tau_ff"]))


@pytest.mark.parametrize("target", _targets(20))
def test_reach_targets_within_tolerance_and_limits(robot: Robot, target) -> None:
    x, y, z = target
    res = run_program(parse(f"reach [{x}, {y}, {z}] speed <= 0.5 m/s"), TRUTH, robot=robot)
    s = res.summary
    assert s.outcome == "reached", s.message
    assert s.success
    assert s.final_position_error_m <= 0.005  # the default tolerance, 5 mm, true TCP
    _hard_limits_hold(robot, res)


def test_target_beyond_a_joint_limit_stops_smoothly_and_names_the_joint(robot: Robot) -> None:
    res = run_program(parse("reach [-0.35, 0.4, 0.2]"), TRUTH, robot=robot)
    s = res.summary
    assert s.outcome == "infeasible" and not s.success
    assert "joint `joint2`" in s.message, s.message
    _hard_limits_hold(robot, res)
    tr = res.trace
    # it brakes to rest after the outcome, and the joint at its limit does not bounce off it.
    # Measured (mujoco 4.1, pin 4.1, numpy 2.4): 0.011 rad/s from 0.2 s after the outcome,
    # 0.0003 rad/s at the end. Without the hold's joint damping (Interpreter.HOLD_DAMPING) it
    # was 0.2036 rad/s: stage 1 made the braking plan out of null-space-heavy accelerations
    # around the pinned joint, which stage 2 must keep. (Since the feed-forward compensates
    # the observer's whole residual the arm brakes as the QP plans, no faster: 0.08 rad/s at
    # 0.1 s, where the servos' stiffness used to stop it sooner than planned.)
    done = np.flatnonzero(tr["phase"] == tr["phase"].max())
    settled = done[0] + 50  # 0.2 s after the outcome
    assert np.abs(tr["dq"][settled:]).max() < 0.02
    assert np.abs(tr["dq"][-1]).max() < 0.005
    # ... where the outcome was decided (measured drift 0.12 mm)
    drift = np.linalg.norm(tr["tcp_true"][done[0] :] - tr["tcp_true"][done[0]], axis=1)
    assert drift.max() < 0.002, f"drifted {drift.max() * 1000:.2f} mm from the stop point"
    j = robot.joint_names.index("joint2")
    t_hit = np.flatnonzero(tr["q"][:, j] < robot.q_min[j] + 0.005)[0]
    bounce = tr["q"][t_hit:, j].max() - robot.q_min[j]
    assert bounce < 0.01, f"joint2 left its limit by up to {bounce * 1000:.1f} mrad"


def test_wall_between_start_and_target_is_slid_along_never_crossed(robot: Robot) -> None:
    res = run_program(parse("reach [0.5, 0.0, 0.3] wall y >= 0.2"), TRUTH, robot=robot)
    s = res.summary
    assert s.wall_min_margin_m >= -0.001, f"crossed by {-s.wall_min_margin_m * 1000:.2f} mm"
    tcp = res.trace["tcp_true"]
    # it slid along the wall to the point of the wall nearest the target
    np.testing.assert_allclose(tcp[-1], [0.5, 0.2, 0.3], atol=0.01)
    assert s.outcome == "infeasible" and "wall y>=0.2 [tcp]" in s.message
    _hard_limits_hold(robot, res)


def test_elbow_wall_holds_too(robot: Robot) -> None:
    res = run_program(parse("reach [0.45, 0.1, 0.35] wall y >= 0.3 for elbow"), TRUTH, robot=robot)
    s = res.summary
    assert s.wall_min_margin_m >= -0.001
    assert res.trace["elbow_true"][:, 1].min() >= 0.3 - 0.001
    _hard_limits_hold(robot, res)


def test_a_target_moved_mid_run_is_followed_without_a_jump(robot: Robot) -> None:
    ctrl = Interpreter(parse("reach [0.45, 0.5, 0.3] tolerance 2 mm"), robot)
    sim = Sim()
    meas = sim.reset()
    m = Measurements()
    q_refs = []
    for k in range(1500):
        if k == 150:  # mid-motion
            ctrl.set_target([0.45, 0.2, 0.4])
        m.tau = meas.tau
        cmd = ctrl.step(meas.q, meas.dq, m, meas.t)
        q_refs.append(cmd.q_ref.copy())
        if cmd.status.done:
            break
        meas = sim.step(cmd.q_ref, cmd.dq_ref, cmd.tau_ff, cmd.gripper)
    assert ctrl.status.outcome == "reached", ctrl.status.message
    np.testing.assert_allclose(sim.site_position("tcp"), [0.45, 0.2, 0.4], atol=0.003)
    steps = np.abs(np.diff(np.array(q_refs), axis=0))
    # a continuous reference moves at most q̇_max Ts per cycle (plus the servo's error)
    assert np.all(steps.max(axis=0) <= robot.dq_max * sim.dt * 1.05)
    accel = np.abs(np.diff(np.array(q_refs), n=2, axis=0)) / sim.dt**2
    assert np.all(accel.max(axis=0) <= robot.ddq_max * 1.1)


def test_a_wall_that_traps_the_start_outranks_the_task_bounds_and_no_nan(robot: Robot) -> None:
    prog = parse("reach [0.4, 0.3, 0.3] wall y >= 0.5 for tcp")
    res = run_program(prog, RunConfig(perception="truth", duration=2.0), robot=robot)
    s = res.summary
    assert not s.success and s.wall_crossed  # the TCP starts 100 mm beyond the wall
    assert s.qp_infeasible_cycles > 0
    # walls outrank the task's speed and acceleration in the relaxed QP: those give way and
    # the arm is brought to the allowed side (measured: it ends at the wall, 0 mm)
    assert s.relaxed and {r.name for r in s.relaxed} <= {"task velocity", "task acceleration"}
    assert res.trace["wall_margin"][-1, 0] >= -0.001
    tr = res.trace
    for col in ("q_ref", "dq_ref", "tau_ff", "u"):
        assert np.all(np.isfinite(tr[col])), col
    _hard_limits_hold(robot, res)
