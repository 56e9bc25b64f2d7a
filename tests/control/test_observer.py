"""Momentum observer: TCP force from motor torques against the force MuJoCo applies."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from reactive_dsl.control.observer import MomentumObserver
from reactive_dsl.robot import SCENE_PATH, Robot

TS = 0.004


@pytest.fixture(scope="module")
def setup():
    robot = Robot.bundled()
    m = mujoco.MjModel.from_xml_path(str(SCENE_PATH))
    return robot, m


def _run(robot, m, force, seconds, motion):
    """Servo-held (or sinusoidal) arm; returns the estimated and applied force per cycle."""
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    kp, kd = -m.actuator_biasprm[:7, 1], -m.actuator_biasprm[:7, 2]
    hand = m.body("hand").id
    obs = MomentumObserver(robot, TS)
    q0 = d.qpos[:7].copy()
    tau = np.zeros(7)
    est, applied = [], []
    i_tcp = robot.frame_index("tcp")
    for k in range(int(seconds / TS)):
        q, dq = d.qpos[:7].copy(), d.qvel[:7].copy()
        robot.update(q, dq)
        obs.update(dq, tau, robot.jac[i_tcp])
        est.append(obs.wrench[:3].copy())
        t = k * TS
        f = force(t)
        applied.append(f)
        w = 2 * np.pi * 0.5
        q_ref = q0 + motion * np.sin(w * (t + TS))
        dq_ref = motion * w * np.cos(w * (t + TS))
        robot.update(q, dq)
        tau_ff = robot.h + robot.friction_torque(dq)
        tau[:] = 0.0
        for _ in range(4):
            d.xfrc_applied[hand, :3] = f
            d.ctrl[:7] = tau_ff + kp * q_ref + kd * dq_ref
            mujoco.mj_step(m, d)
            tau += d.actuator_force[:7] / 4  # the period's mean motor torque
    return np.array(est), np.array(applied)


def test_steady_push_is_estimated_within_15_percent(setup) -> None:
    robot, m = setup
    push = np.array([0.0, -40.0, 0.0])
    est, _ = _run(robot, m, lambda t: push if t >= 0.5 else np.zeros(3), 1.5, 0.0)
    steady = est[int(1.0 / TS) :].mean(axis=0)  # 0.5 s after the push began
    err = np.linalg.norm(steady - push) / np.linalg.norm(push)
    assert err <= 0.15, f"estimate {steady.round(2)} N vs applied {push} N ({err:.1%})"
    assert np.linalg.norm(est[: int(0.45 / TS)], axis=1).max() < 3.0  # nothing before


def test_push_while_moving_and_quiet_without_one(setup) -> None:
    robot, m = setup
    push = np.array([25.0, 0.0, -15.0])
    est, _ = _run(robot, m, lambda t: push if 1.0 <= t < 2.0 else np.zeros(3), 3.0, 0.3)
    during = est[int(1.5 / TS) : int(2.0 / TS)].mean(axis=0)
    err = np.linalg.norm(during - push) / np.linalg.norm(push)
    assert err <= 0.15, f"moving: estimate {during.round(2)} N vs {push} N ({err:.1%})"
    quiet = np.r_[est[int(0.2 / TS) : int(1.0 / TS)], est[int(2.5 / TS) :]]
    peak = np.linalg.norm(quiet, axis=1).max()
    assert peak < 6.0, f"free motion reads up to {peak:.2f} N (the compliance deadband is 6 N)"
