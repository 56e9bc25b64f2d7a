"""The simulated arm: axis servos, torque saturation, compliance to pushes, measured state."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from reactive_dsl.errors import RobotModelError
from reactive_dsl.robot import Robot
from reactive_dsl.sim import Push, Scenario, Sim, load_scenario

#: Documented servo tracking error (docs/robot.md): with set-points sampled at 250 Hz and a
#: Pinocchio inverse-dynamics feed-forward including friction, |q - q_d| stays below this.
TRACKING_TOL_RAD = 1e-3


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.bundled()


@pytest.fixture
def sim() -> Sim:
    return Sim()


def _hold(sim: Sim, robot: Robot, q: np.ndarray, seconds: float, gripper: float = 0.0) -> None:
    z = np.zeros(sim.n)
    for _ in range(round(seconds / sim.dt)):
        robot.update(q, z)
        sim.step(q, z, robot.h, gripper)


def test_attributes(sim: Sim, robot: Robot) -> None:
    assert (sim.dt, sim.physics_dt, sim.substeps, sim.n) == (0.004, 0.001, 4, 7)
    assert sim.joint_names == robot.joint_names
    np.testing.assert_allclose(sim.tau_max, robot.tau_max)
    assert sim.designated_object == "orange"
    assert sim.max_push_N == 0.0
    assert Sim(scenario=load_scenario("push")).max_push_N == pytest.approx(40.0)
    assert sim.object_radius("orange") == pytest.approx(0.04)
    assert sim.sensors_complete


def test_reset_and_time(sim: Sim, robot: Robot) -> None:
    m = sim.reset()
    assert m.t == 0.0 and sim.t == 0.0
    np.testing.assert_allclose(m.q, robot.q_home, atol=1e-12)
    np.testing.assert_allclose(m.dq, 0.0)
    # The servos start by holding the pose against gravity: tau = g(q_home).
    robot.update(robot.q_home, np.zeros(7))
    np.testing.assert_allclose(m.tau, robot.h, atol=1e-6)
    assert m.gripper == pytest.approx(0.11, abs=1e-6)  # open: 2 x 55 mm
    for k in range(1, 6):
        m = sim.step(m.q, np.zeros(7), m.tau, 0.0)
        assert m.t == pytest.approx(k * 0.004, abs=1e-12)
        assert sim.data.time == pytest.approx(m.t, abs=1e-9)
    q0 = robot.q_home + 0.1
    m = sim.reset(q0)
    assert m.t == 0.0
    np.testing.assert_allclose(m.q, q0, atol=1e-12)
    with pytest.raises(ValueError, match="7 finite joint positions"):
        sim.reset(np.zeros(3))


def test_servo_tracks_a_smooth_trajectory(sim: Sim, robot: Robot) -> None:
    """Feed-forward M q̈ + h + friction at mid-period; q_ref = q_d(t_k+1), dq_ref the chord."""
    qh = robot.q_home
    amp = np.array([0.3, 0.2, 0.3, 0.25, 0.4, 0.3, 0.5])
    w = 2 * np.pi * np.array([0.5, 0.4, 0.6, 0.5, 0.7, 0.6, 0.8])

    def desired(t: float):
        return qh + amp * (1 - np.cos(w * t)), amp * w * np.sin(w * t), amp * w**2 * np.cos(w * t)

    def run(feedforward: bool) -> np.ndarray:
        m = sim.reset()
        err = np.zeros(sim.n)
        for k in range(1000):  # 4 s
            t = k * sim.dt
            q0, q1 = desired(t)[0], desired(t + sim.dt)[0]
            qm, dqm, ddqm = desired(t + sim.dt / 2)
            robot.update(qm, dqm)
            tau = robot.M @ ddqm + robot.h + robot.friction_torque(dqm)
            if not feedforward:
                robot.update(qm, np.zeros(7))
                tau = robot.h.copy()  # gravity only
            m = sim.step(q1, (q1 - q0) / sim.dt, tau, 0.0)  # the servo walks from q0 to q1
            assert np.all(np.abs(m.tau) <= sim.tau_max + 1e-9)
            err = np.maximum(err, np.abs(m.q - q1))
        return err

    err = run(feedforward=True)
    assert err.max() < TRACKING_TOL_RAD, err
    # Without the dynamics the same servo lags visibly: the check above can fail.
    assert run(feedforward=False).max() > 5 * err.max()


def test_torque_saturates_at_the_limits(sim: Sim) -> None:
    m = sim.reset()
    q0 = m.q.copy()
    mid = 0.5 * (sim.model.jnt_range[:7, 0] + sim.model.jnt_range[:7, 1])
    q_ref = q0 + 0.5 * np.sign(mid - q0 + 1e-9)  # 0.5 rad off: Kp * 0.5 > tau_max everywhere
    assert np.all(sim.kp * 0.5 > sim.tau_max)
    m = sim.step(q_ref, np.zeros(7), np.zeros(7), 0.0)
    np.testing.assert_allclose(np.abs(m.tau), sim.tau_max, rtol=1e-12)
    assert sim.arm_torque_violation()
    for _ in range(100):
        m = sim.step(q_ref, np.zeros(7), np.zeros(7), 0.0)
        assert np.all(np.abs(m.tau) <= sim.tau_max * (1 + 1e-12))
    # A huge feed-forward is clipped too.
    m = sim.step(m.q, np.zeros(7), np.full(7, 1e4), 0.0)
    np.testing.assert_allclose(m.tau, sim.tau_max, rtol=1e-12)


def test_push_moves_the_held_arm_and_it_comes_back(robot: Robot) -> None:
    """40 N on the hand for 1 s, servo holding a fixed reference: compliance is possible."""
    push = Push(start_s=0.5, duration_s=1.0, body="hand", force_N=(0.0, -40.0, 0.0), ramp_s=0.1)
    sim = Sim(scenario=Scenario(name="shove", push=(push,)))
    q = sim.reset().q.copy()
    tcp0 = sim.site_position("tcp")
    dy = []
    for _ in range(round(3.5 / sim.dt)):
        robot.update(q, np.zeros(7))
        sim.step(q, np.zeros(7), robot.h, 0.0)
        dy.append(sim.site_position("tcp")[1] - tcp0[1])
    dy = np.array(dy)
    assert dy.min() < -0.01, f"the push moved the TCP only {dy.min() * 1000:.1f} mm"
    assert np.argmin(dy) * sim.dt < 1.6  # while the force acts
    assert abs(dy[-1]) < 1e-3  # and the servo brings it back

    nominal = Sim()
    q = nominal.reset().q.copy()
    _hold(nominal, robot, q, 1.5)
    assert np.linalg.norm(nominal.site_position("tcp") - tcp0) < 1e-4


def test_measured_state_comes_from_the_sensors(sim: Sim) -> None:
    m = sim.reset()
    sd = sim.data.sensordata
    for _ in range(20):
        m = sim.step(m.q + 0.01, np.full(7, 0.1), m.tau, 0.3)
    for i in range(7):
        assert m.q[i] == sd[sim.model.sensor(f"q_joint{i + 1}").adr[0]]
        assert m.dq[i] == sd[sim.model.sensor(f"dq_joint{i + 1}").adr[0]]
        assert m.tau[i] == sd[sim.model.sensor(f"tau_joint{i + 1}").adr[0]]
    fingers = (
        sd[sim.model.sensor("q_finger_left").adr[0]] + sd[sim.model.sensor("q_finger_right").adr[0]]
    )
    assert m.gripper == fingers
    # The sensors read the current state (not the one before the last substep).
    np.testing.assert_array_equal(m.q, sim.data.qpos[:7])
    np.testing.assert_array_equal(m.dq, sim.data.qvel[:7])


def test_tau_is_the_motor_torque_not_the_constraint_force(sim: Sim, robot: Robot) -> None:
    """Joint 4 pressed into its limit: the limit's reaction is not in the measured torque."""
    q0 = robot.q_home.copy()
    q0[3] = robot.q_max[3] - 0.01
    sim.reset(q0)
    q_ref = q0.copy()
    q_ref[3] = robot.q_max[3] + 0.02  # 20 mrad beyond the upper limit of joint 4
    robot.update(q_ref, np.zeros(7))
    tau_ff = robot.h.copy()
    for _ in range(round(1.5 / sim.dt)):
        m = sim.step(q_ref, np.zeros(7), tau_ff, 0.0)
    servo = tau_ff + sim.kp * (q_ref - m.q) - sim.kd * m.dq
    np.testing.assert_allclose(m.tau, np.clip(servo, -sim.tau_max, sim.tau_max), atol=1e-3)
    dof4 = sim.model.joint("joint4").dofadr[0]
    limit_force = sim.data.qfrc_constraint[dof4]
    assert m.q[3] == pytest.approx(robot.q_max[3], abs=2e-3)  # resting on the limit
    assert abs(limit_force) > 5.0  # which pushes back with N m that tau does not contain


def test_noise_is_seeded(robot: Robot) -> None:
    def trace(seed: int) -> np.ndarray:
        s = Sim(seed=seed, q_noise_std=1e-3, dq_noise_std=1e-2)
        m = s.reset()
        out = []
        for _ in range(200):
            m = s.step(robot.q_home, np.zeros(7), m.tau, 0.0)
            out.append(np.r_[m.q - s.data.qpos[:7], (m.dq - s.data.qvel[:7]) / 10])
        return np.array(out)

    a, b, c = trace(1), trace(1), trace(2)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    assert np.std(a) == pytest.approx(1e-3, rel=0.1)
    assert abs(np.mean(a)) < 2e-4


def test_grasp_holds_the_orange(sim: Sim, robot: Robot) -> None:
    """Scripted joint moves above the orange, down, close, lift: object_held says so."""
    m = sim.reset()
    k = robot.frame_index("tcp")
    robot.update(m.q, m.dq)
    R_down = robot.rot[k].copy()

    def ik(q: np.ndarray, p: np.ndarray) -> np.ndarray:
        q = q.copy()
        for _ in range(200):
            robot.update(q, np.zeros(7))
            e = np.r_[p - robot.pos[k], pin.log3(R_down @ robot.rot[k].T)]
            J = robot.jac[k]
            q += J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), e)
            q = np.clip(q, robot.q_min, robot.q_max)
        return q

    def move(qa: np.ndarray, qb: np.ndarray, T: float, grip: float) -> None:
        n = round(T / sim.dt)
        for i in range(n):
            u = (i + 1) / n
            s, ds = 10 * u**3 - 15 * u**4 + 6 * u**5, (30 * u**2 - 60 * u**3 + 30 * u**4) / T
            q, dq = qa + (qb - qa) * s, (qb - qa) * ds
            robot.update(q, dq)
            sim.step(q, dq, robot.h + robot.friction_torque(dq), grip)

    o = sim.body_position("orange")
    up = np.array([0.0, 0.0, 1.0])
    q_pre = ik(m.q, o + 0.12 * up)
    q_at = ik(q_pre, o)
    q_up = ik(q_at, o + 0.15 * up)
    move(m.q.copy(), q_pre, 1.5, 0.0)
    move(q_pre, q_at, 1.0, 0.0)
    _hold(sim, robot, q_at, 0.6, gripper=1.0)
    assert not sim.object_held("orange")  # closed on it, but not lifted yet
    assert sim.measure().gripper == pytest.approx(0.08, abs=0.01)  # the orange's diameter
    move(q_at, q_up, 1.0, 1.0)
    _hold(sim, robot, q_up, 0.5, gripper=1.0)
    assert sim.body_position("orange")[2] > 0.15
    assert sim.object_held("orange")
    # Let go: it falls.
    _hold(sim, robot, q_up, 0.8, gripper=0.0)
    assert not sim.object_held("orange")


def test_bad_commands_and_names(sim: Sim) -> None:
    m = sim.reset()
    with pytest.raises(ValueError, match="non-finite"):
        sim.step(m.q, np.full(7, np.nan), m.tau, 0.0)
    with pytest.raises(KeyError, match=r"no site 'nose'.*tcp"):
        sim.site_position("nose")
    with pytest.raises(KeyError, match="no body 'apple'"):
        sim.body_position("apple")
    with pytest.raises(RobotModelError, match="cannot load the scene"):
        Sim(scene="/nonexistent/scene.xml")


def test_ground_truth_accessors_return_copies(sim: Sim) -> None:
    sim.reset()
    p = sim.site_position("tcp")
    pos, rot = sim.camera_pose()
    p[:] = 0.0
    pos[:] = 0.0
    rot[:] = 0.0
    assert np.linalg.norm(sim.site_position("tcp")) > 0.1
    _, rot2 = sim.camera_pose()
    np.testing.assert_allclose(rot2 @ rot2.T, np.eye(3), atol=1e-9)
    # OpenCV convention: z (optical axis) looks down at the table from the start pose.
    assert rot2[2, 2] < -0.9
