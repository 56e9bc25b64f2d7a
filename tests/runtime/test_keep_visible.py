"""`keep_visible` (eqs. (30)–(33)) in closed loop, judged by the target's *true* projection."""

from __future__ import annotations

import numpy as np
import pytest

from reactive_dsl.compile import CompileOptions
from reactive_dsl.language import parse
from reactive_dsl.robot import Robot
from reactive_dsl.runtime import Interpreter, Measurements
from reactive_dsl.runtime.run import RunConfig, run_program, support_of
from reactive_dsl.sim import Sim

# Starts from which the unconstrained approach (`reach orange`) loses the orange from the
# eye-in-hand image for 60-400 cycles (found by a seeded search around two tilted poses;
# each is checked again below, so a start that stops losing it fails the test).
STARTS = [
    (0.265, -1.404, 1.212, -1.874, 0.413, 0.896, -0.66),
    (0.08, -1.274, 1.216, -1.854, 0.497, 0.897, -0.538),
    (0.033, -0.441, 2.001, -2.104, 0.057, 1.156, 1.379),
    (0.128, -1.191, 1.134, -1.858, 0.493, 0.944, -0.534),
    (-0.02, -0.644, 2.092, -2.151, -0.075, 1.057, 1.437),
    (0.116, -1.316, 1.189, -1.843, 0.524, 0.954, -0.527),
    (0.007, -0.486, 1.975, -2.058, 0.06, 1.027, 1.348),
    (0.163, -1.288, 1.282, -1.911, 0.461, 0.846, -0.455),
    (-0.061, -0.496, 1.928, -1.992, 0.07, 1.085, 1.463),
    (0.164, -1.289, 1.139, -1.888, 0.522, 0.821, -0.575),
    (-0.052, -0.481, 2.064, -2.08, 0.178, 1.13, 1.485),
    (-0.138, -0.533, 1.983, -2.09, 0.063, 1.163, 1.383),
]


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.bundled()


@pytest.mark.parametrize("q0", STARTS)
def test_keep_visible_keeps_the_true_projection_inside_the_image(robot: Robot, q0) -> None:
    cfg = RunConfig(perception="truth", q0=q0, duration=5.0)
    free = run_program(parse("reach orange"), cfg, robot=robot)
    outside_free = int(np.count_nonzero(~(free.trace["feature_margin"] >= 0)))
    assert outside_free > 0, "this start no longer loses the target without the constraint"
    kept = run_program(parse("reach orange keep_visible"), cfg, robot=robot)
    s = kept.summary
    assert s.frames_target_outside == 0, f"{s.frames_target_outside} cycles outside"
    assert s.visibility_min_margin_px >= 0.0
    assert s.outcome == "reached", s.message
    assert s.joint_limit_violations == 0 and s.torque_limit_violations == 0


def test_lost_target_is_reported_not_invented(robot: Robot) -> None:
    """A target the camera cannot see at all ends in `lost_target` after the grace period."""
    cfg = RunConfig(perception="truth", placements={"orange": (-0.3, 0.9, 0.04)}, duration=4.0)
    res = run_program(parse("reach orange"), cfg, robot=robot)
    assert res.summary.outcome == "lost_target", res.summary.message
    assert not res.summary.success
    # it never moved towards a made-up position
    tcp = res.trace["tcp_true"]
    assert np.linalg.norm(tcp[-1] - tcp[0]) < 0.01


def test_an_outcome_decided_in_the_blind_descent_keeps_the_image_rows_off(robot: Robot) -> None:
    """A grasp whose descent stalls (its target measured 5 cm below the table top, away from
    the orange, which the table's row keeps the hand from) ends `infeasible` in `approach`:
    `keep_visible` stays off after the outcome, as it was in the descent, and does not come
    back on with the target perhaps knocked out of view."""
    sim = Sim()
    opts = CompileOptions(support=support_of(sim, robot))
    ctrl = Interpreter(parse("grasp orange keep_visible"), robot, opts)
    valid = ctrl.p[ctrl.tc.slices["target_valid"]]
    m = Measurements(
        target_valid=True,
        target_velocity=np.zeros(3),
        target_position=np.array([0.35, 0.45, -0.05]),
    )
    meas = sim.reset()
    rows, after = [], 0
    while after < 50 and len(rows) < int(20.0 / ctrl.Ts):
        m.tau = meas.tau
        cmd = ctrl.step(meas.q, meas.dq, m, meas.t)
        rows.append((ctrl.status.phase, float(valid[0])))
        after += ctrl.status.done
        meas = sim.step(cmd.q_ref, cmd.dq_ref, cmd.tau_ff, cmd.gripper)
    assert ctrl.status.outcome == "infeasible", ctrl.status.message
    phases = [ph for ph, _ in rows]
    assert phases[phases.index("done") - 1] == "approach"
    assert all(v == 1.0 for ph, v in rows if ph == "pregrasp")
    assert all(v == 0.0 for ph, v in rows if ph in ("approach", "done"))
