"""The controller's Pinocchio model agrees with the MuJoCo plant built from the same file."""

from __future__ import annotations

import numpy as np
import pytest

import reactive_dsl  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)
from reactive_dsl.errors import RobotModelError
from reactive_dsl.robot import ARM_PATH, SCENE_PATH, Robot

mujoco = pytest.importorskip("mujoco")

N_CONFIGS = 120


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.bundled()


@pytest.fixture(scope="module")
def plant():
    m = mujoco.MjModel.from_xml_path(str(SCENE_PATH))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    return m, d


def _configs(robot: Robot, k: int = N_CONFIGS, seed: int = 3):
    rng = np.random.default_rng(seed)
    for _ in range(k):
        q = rng.uniform(robot.q_min, robot.q_max)
        dq = rng.uniform(-robot.dq_max, robot.dq_max)
        yield q, dq


def _set(plant, q: np.ndarray, dq: np.ndarray) -> None:
    m, d = plant
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)  # fingers open, orange at rest
    d.qpos[:7] = q
    d.qvel[:7] = dq
    mujoco.mj_forward(m, d)


def test_bundled_shape_and_limits(robot: Robot) -> None:
    assert robot.n == 7
    assert robot.joint_names == [f"joint{i}" for i in range(1, 8)]
    assert robot.frames == ["tcp", "elbow", "camera"]
    np.testing.assert_allclose(robot.tau_max, [87, 87, 87, 87, 12, 12, 12])
    np.testing.assert_allclose(robot.dq_max, [2.175] * 4 + [2.61] * 3)
    np.testing.assert_allclose(robot.q_max[3], -0.0698)
    assert np.all(robot.friction_coulomb > 0) and np.all(robot.friction_viscous > 0)
    assert robot.camera is not None and (robot.camera.width, robot.camera.height) == (320, 240)
    assert robot.camera.focal_px == pytest.approx(120 / np.tan(np.radians(30)))


def test_frames_jacobians_match_mujoco(robot: Robot, plant) -> None:
    m, d = plant
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    for q, dq in _configs(robot):
        robot.update(q, dq)
        _set(plant, q, dq)
        for name in robot.frames:
            k, sid = robot.frame_index(name), m.site(name).id
            assert np.abs(robot.pos[k] - d.site_xpos[sid]).max() <= 1e-6
            assert np.abs(robot.rot[k] - d.site_xmat[sid].reshape(3, 3)).max() <= 1e-6
            mujoco.mj_jacSite(m, d, jp, jr, sid)
            J = np.vstack([jp[:, :7], jr[:, :7]])
            assert np.abs(robot.jac[k] - J).max() <= 1e-6 * max(1.0, np.abs(J).max())


def test_mass_matrix_and_bias_match_mujoco(robot: Robot, plant) -> None:
    m, d = plant
    M = np.zeros((m.nv, m.nv))
    for q, dq in _configs(robot):
        robot.update(q, dq)
        _set(plant, q, dq)
        mujoco.mj_fullM(m, M, d.qM) if hasattr(d, "qM") else mujoco.mj_fullM(m, d, M)
        Mm = M[:7, :7]  # includes armature, like Pinocchio's crba
        assert np.abs(robot.M - Mm).max() <= 1e-6 * np.abs(Mm).max()
        np.testing.assert_array_equal(robot.M, robot.M.T)
        # qfrc_bias is C dq + g only; damping and frictionloss live in qfrc_passive / constraints.
        hb = d.qfrc_bias[:7]
        assert np.abs(robot.h - hb).max() <= 1e-6 * max(1.0, np.abs(hb).max())


def test_coriolis_gravity_split(robot: Robot) -> None:
    for q, dq in _configs(robot, 20):
        robot.update(q, dq)
        robot.update_dynamics_terms()
        np.testing.assert_allclose(robot.C @ dq + robot.g, robot.h, atol=1e-9)
        # the momentum observer's property: M_dot - 2C is skew-symmetric, i.e. M_dot = C + C^T
        eps = 1e-6
        robot.update(q + eps * dq, dq)
        Mp = robot.M.copy()
        robot.update(q - eps * dq, dq)
        Mdot = (Mp - robot.M) / (2 * eps)
        robot.update(q, dq)
        robot.update_dynamics_terms()
        np.testing.assert_allclose(Mdot, robot.C + robot.C.T, atol=1e-5)


def test_drift_matches_finite_differences(robot: Robot) -> None:
    eps = 1e-6
    for q, dq in _configs(robot, 30, seed=5):
        robot.update(q, dq)
        drift = robot.dJdq.copy()
        robot.update(q + eps * dq, dq)
        jp = robot.jac.copy()
        robot.update(q - eps * dq, dq)
        jm = robot.jac.copy()
        fd = np.einsum("fij,j->fi", (jp - jm) / (2 * eps), dq)
        np.testing.assert_allclose(drift, fd, atol=1e-5 * max(1.0, np.abs(fd).max()))


def test_friction_model_is_the_plant_friction(robot: Robot, plant) -> None:
    m, _ = plant
    np.testing.assert_allclose(robot.friction_viscous, m.dof_damping[:7])
    np.testing.assert_allclose(robot.friction_coulomb, m.dof_frictionloss[:7])
    tau = robot.friction_torque(np.array([1.0, -1.0, 0.0, 0.5, -0.5, 2.0, 0.0]))
    assert tau[0] == pytest.approx(robot.friction_viscous[0] + robot.friction_coulomb[0], 1e-6)
    expected_1 = -(robot.friction_viscous[1] + robot.friction_coulomb[1])
    assert tau[1] == pytest.approx(expected_1, 1e-6) and tau[2] == 0.0


def test_arm_only_file_gives_the_same_model(robot: Robot) -> None:
    arm = Robot.from_file(ARM_PATH)
    q = np.linspace(-0.5, 0.5, 7)
    q[3] = -1.5
    dq = np.linspace(0.3, -0.3, 7)
    arm.update(q, dq)
    robot.update(q, dq)
    np.testing.assert_allclose(arm.pos, robot.pos, atol=1e-12)
    # no keyframe in the arm-only file: fingers locked closed (qpos0) instead of open
    np.testing.assert_allclose(arm.M, robot.M, atol=1e-3)


def test_role_aliases_and_camera_from_mujoco_camera() -> None:
    r = Robot.from_file(SCENE_PATH, tcp="tcp", elbow="link4", camera="camera")
    assert r.frame_index("link4") == r.frame_index("elbow")
    r.update(r.q_home, np.zeros(7))
    ref = Robot.bundled()
    ref.update(ref.q_home, np.zeros(7))
    k = r.frame_index("elbow")
    np.testing.assert_allclose(r.pos[k], ref.pos[ref.frame_index("elbow")], atol=1e-9)


def test_missing_frame_is_named(tmp_path) -> None:
    with pytest.raises(RobotModelError, match="'gripper_tip' for the tcp frame"):
        Robot.from_file(SCENE_PATH, tcp="gripper_tip")
    with pytest.raises(RobotModelError, match="'eye' for the camera frame"):
        Robot.from_file(SCENE_PATH, camera="eye")
    with pytest.raises(RobotModelError, match="no frame 'wrist'"):
        Robot.bundled().frame_index("wrist")


def test_no_camera_is_allowed() -> None:
    r = Robot.from_file(SCENE_PATH, camera=None)
    assert r.camera is None and r.frames == ["tcp", "elbow"]


def test_bad_files(tmp_path) -> None:
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body>")
    with pytest.raises(RobotModelError, match="not a valid MJCF"):
        Robot.from_file(bad)
    with pytest.raises(RobotModelError, match="not found"):
        Robot.from_file(tmp_path / "nope.xml")
    urdf = tmp_path / "bad.urdf"
    urdf.write_text("<robot name='x'><link name='a'/>")
    with pytest.raises(RobotModelError, match="not a valid URDF"):
        Robot.from_file(urdf)


URDF = """<robot name="two">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><origin xyz="0 0 0.2"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><mass value="1"/><origin xyz="0.2 0 0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="ee"/><link name="finger"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="40" velocity="1.5"/>
    <dynamics damping="0.3" friction="0.2"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.4"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="20" velocity="2"/>
  </joint>
  <joint name="tip" type="fixed"><parent link="l2"/><child link="ee"/>
    <origin xyz="0.4 0 0"/></joint>
  <joint name="f" type="prismatic"><parent link="l2"/><child link="finger"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="10" velocity="0.1"/></joint>
</robot>"""


def test_urdf_robot(tmp_path) -> None:
    p = tmp_path / "two.urdf"
    p.write_text(URDF)
    r = Robot.from_file(p, tcp="ee", elbow="l2")
    assert r.n == 2 and r.joint_names == ["j1", "j2"] and r.camera is None
    np.testing.assert_allclose(r.tau_max, [40, 20])
    np.testing.assert_allclose(r.dq_max, [1.5, 2])
    np.testing.assert_allclose(r.friction_viscous, [0.3, 0])
    np.testing.assert_allclose(r.friction_coulomb, [0.2, 0])
    r.update(np.zeros(2), np.zeros(2))
    # a URDF stands in the bundled world, its base where the bundled arm's is: (0, 0.4, 0)
    np.testing.assert_allclose(r.pos[r.frame_index("tcp")], [0.4, 0.4, 0.4], atol=1e-12)
    with pytest.raises(RobotModelError, match="'hand' for the tcp"):
        Robot.from_file(p, tcp="hand", elbow="l2")
