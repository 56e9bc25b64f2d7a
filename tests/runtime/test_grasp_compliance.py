"""`grasp` end to end and `compliant` under a push, judged from the simulator's ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from reactive_dsl.language import parse
from reactive_dsl.robot import Robot
from reactive_dsl.runtime import Interpreter, Measurements
from reactive_dsl.runtime.run import RunConfig, run_program
from reactive_dsl.sim import Push, Scenario, Sim


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.bundled()


@pytest.mark.parametrize(
    "where",
    [None, (0.45, 0.25, 0.04), (0.35, 0.35, 0.04), (0.5, 0.4, 0.04), (0.3, 0.25, 0.04),
     (0.42, 0.5, 0.04), (0.55, 0.3, 0.04)],
)  # fmt: skip
def test_grasp_lifts_the_orange(robot: Robot, where) -> None:
    placements = {} if where is None else {"orange": where}
    cfg = RunConfig(perception="truth", placements=placements)
    res = run_program(parse("grasp orange"), cfg, robot=robot)
    s = res.summary
    # `grasped` is only reported when the sim sees the orange lifted with both fingers on it
    assert s.outcome == "grasped", s.message
    obj = res.trace["object_true"]
    assert obj[-1][2] - obj[0][2] > 0.04
    assert s.joint_limit_violations == 0 and s.torque_limit_violations == 0


def test_the_headline_program_runs_as_written_with_the_camera(robot: Robot) -> None:
    prog = parse("grasp object keep_visible wall y>=0.2 compliant")
    res = run_program(prog, RunConfig(perception="camera"), robot=robot)
    s = res.summary
    assert s.outcome == "grasped", s.message
    assert s.success and s.wall_min_margin_m >= 0.0
    assert s.frames_target_outside == 0


def _push_run(robot: Robot, program: str, force: tuple[float, float, float]):
    scenario = Scenario(
        name="test", push=[Push(start_s=2.0, duration_s=1.0, body="hand", force_N=force)]
    )
    sim = Sim(scenario=scenario)
    ctrl = Interpreter(parse(program), robot)
    meas = sim.reset()
    m = Measurements()
    tcp, est, applied = [], [], []
    for _ in range(int(4.5 / sim.dt)):
        m.tau = meas.tau
        cmd = ctrl.step(meas.q, meas.dq, m, meas.t)
        tcp.append(sim.site_position("tcp"))
        est.append(ctrl.force_estimate.copy())
        applied.append(sim.push_force())
        meas = sim.step(cmd.q_ref, cmd.dq_ref, cmd.tau_ff, cmd.gripper)
    return np.array(tcp), np.array(est), np.array(applied), ctrl


def test_compliant_yields_to_a_push_keeps_the_wall_and_returns(robot: Robot) -> None:
    goal = np.array([0.4, 0.35, 0.3])
    prog = "reach [0.4, 0.35, 0.3] compliant wall y >= 0.25 for tcp"
    tcp, est, _, _ = _push_run(robot, prog, (0.0, -25.0, 0.0))
    k0, k1 = int(2.0 / 0.004), int(3.0 / 0.004)
    np.testing.assert_allclose(tcp[k0 - 1], goal, atol=0.003)  # at the goal before the push
    yielded = goal[1] - tcp[k0:k1, 1].min()
    assert yielded > 0.05, f"yielded only {yielded * 1000:.0f} mm"  # towards the wall...
    assert tcp[:, 1].min() >= 0.25 - 0.001  # ...which holds
    np.testing.assert_allclose(tcp[-1], goal, atol=0.005)  # and back once the push ends
    # the observer's estimate during the steady part of the push (no force sensor)
    steady = est[k0 + 100 : k1 - 25].mean(axis=0)
    assert abs(steady[1] - (-25.0)) <= 0.15 * 25.0, f"estimated {steady.round(1)} N"


def test_without_compliant_the_arm_holds_against_the_push(robot: Robot) -> None:
    goal = np.array([0.4, 0.35, 0.3])
    tcp, *_ = _push_run(robot, "reach [0.4, 0.35, 0.3]", (0.0, -25.0, 0.0))
    k0, k1 = int(2.0 / 0.004), int(3.0 / 0.004)
    assert goal[1] - tcp[k0:k1, 1].min() < 0.02  # resists: the push is fed forward
    np.testing.assert_allclose(tcp[-1], goal, atol=0.005)
