"""Published arm forms run as they are: each test model in tests/robot/models/ is written the
way public MuJoCo arm models are (see each file's header) and is read, converted in memory,
linted and run without editing it."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest
from typer.testing import CliRunner

import reactive_dsl  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)
from reactive_dsl.cli import app
from reactive_dsl.compile.families.joints import JointInvariantBounds
from reactive_dsl.errors import RobotModelError
from reactive_dsl.robot import SCENE_PATH, Robot
from reactive_dsl.robot.choice import choose_robot
from reactive_dsl.robot.facts import facts_for
from reactive_dsl.robot.plant import describe
from reactive_dsl.sim import Sim

mujoco = pytest.importorskip("mujoco")
MODELS = Path(__file__).resolve().parent / "models"
runner = CliRunner()

#: model -> (actuator form of every joint, source of joint 1's torque limit, tcp frame chosen)
FORMS = {
    "servo7_frcrange.xml": ("position", "actuatorfrcrange of joint 'joint1'", "attachment_site"),
    "position6_kv0.xml": ("position", "forcerange of actuator 'a1'", "wrist_3_link"),
    "motor7.xml": ("motor", "ctrlrange x gear of motor 'm1'", "tool0"),
    "continuous7.xml": ("position", "forcerange of actuator 'p1'", "attachment_site"),
    "scene_table_first.xml": ("position", ".robot.toml [limits] tau_max", "pinch_site"),
    "six.urdf": ("none", "actuatorfrcrange of joint 'joint1'", "tool0"),
}


@pytest.mark.parametrize("name", sorted(FORMS))
def test_each_published_form_is_read_as_written(name: str) -> None:
    form, tau_source, tcp = FORMS[name]
    arm = choose_robot(MODELS / name).arm
    assert {d.form for d in arm.drives} == {form}
    assert arm.sources["tau_max"][0] == tau_source
    assert arm.frames["tcp"].name == tcp
    assert np.all(arm.tau_max > 0) and np.all(np.isfinite(arm.tau_max))


@pytest.mark.parametrize("name", sorted([*FORMS, "velocity7.xml"]))
def test_the_controllers_frames_are_the_plants(name: str) -> None:
    """Pinocchio's model (built from the plant's arm subtree) and MuJoCo's plant agree on every
    role frame and the mass matrix, at random configurations (velocity7 has a flange body and a
    hand body in a row, which Pinocchio's MJCF parser alone misplaces)."""
    robot = choose_robot(MODELS / name).robot
    sim = Sim(arm=robot.arm)
    rng = np.random.default_rng(1)
    lo = np.where(np.isfinite(robot.q_min), robot.q_min, -np.pi)
    hi = np.where(np.isfinite(robot.q_max), robot.q_max, np.pi)
    for _ in range(5):
        meas = sim.reset(rng.uniform(lo, hi))
        robot.update(meas.q, np.zeros(robot.n))
        for role, file_name in robot.frame_names.items():
            np.testing.assert_allclose(
                robot.pos[robot.frame_index(role)], sim.frame_position(file_name), atol=1e-9
            )
        M = np.zeros((sim.model.nv, sim.model.nv))
        mujoco.mj_fullM(sim.model, sim.data, M)
        dofs = [sim.model.jnt_dofadr[j] for j in robot.arm.joint_ids]
        np.testing.assert_allclose(robot.M, M[np.ix_(dofs, dofs)], atol=1e-6)


def test_missing_meshes_and_textures_are_no_error() -> None:
    arm = describe(MODELS / "servo7_frcrange.xml")  # names link1.obj and skin.png, not here
    assert any("1 mesh file(s) not found" in n for n in arm.notes)
    assert any("1 texture file(s) not found" in n for n in arm.notes)
    with pytest.raises(ValueError, match=r"link1\.obj|skin\.png"):
        mujoco.MjModel.from_xml_path(str(MODELS / "servo7_frcrange.xml"))


def test_the_joint_count_a_task_needs_is_the_compilers() -> None:
    from reactive_dsl.compile.families.task import TASK_DIM
    from reactive_dsl.robot.plant import TASK_DOF

    assert TASK_DOF == TASK_DIM


def test_velocity_and_intvelocity_actuators() -> None:
    arm = describe(MODELS / "velocity7.xml")
    assert [d.form for d in arm.drives] == ["velocity"] * 6 + ["intvelocity"]
    m = arm.model
    assert m.na == 0  # the integrator's activation is gone: ctrl is the servo command
    # velocity servo: Kd = kv; a critically damped Kp on the joint's inertia is added
    assert arm.drives[0].kd == 60.0 and arm.drives[0].kp > 0
    assert arm.drives[6].kp == 300.0


def test_the_file_is_converted_in_memory_only() -> None:
    path = MODELS / "position6_kv0.xml"
    before = path.read_bytes()
    arm = describe(path)
    assert path.read_bytes() == before
    m = arm.model
    for i, j in enumerate(arm.joint_ids):
        a = next(a for a in range(m.nu) if m.actuator_trnid[a, 0] == j)
        assert m.actuator_gainprm[a, 0] == 1.0 and m.actuator_gear[a, 0] == 1.0
        assert not m.actuator_ctrllimited[a] and m.actuator_forcelimited[a]
        np.testing.assert_allclose(m.actuator_forcerange[a], [-arm.tau_max[i], arm.tau_max[i]])
        kp = 3500.0 if i < 3 else 3000.0
        np.testing.assert_allclose(m.actuator_biasprm[a, :3], [0.0, -kp, 0.0])  # kv = 0 kept


def test_the_bundled_arm_is_left_as_written() -> None:
    arm = describe(SCENE_PATH)
    assert {d.form for d in arm.drives} == {"servo"} and arm.defaults == [] and arm.notes == []
    ref = mujoco.MjModel.from_xml_path(str(SCENE_PATH))
    m = arm.model
    for field in ("actuator_gainprm", "actuator_biasprm", "actuator_forcerange",
                  "actuator_ctrlrange", "actuator_gear", "actuator_ctrllimited"):  # fmt: skip
        np.testing.assert_array_equal(getattr(m, field), getattr(ref, field))


@pytest.mark.parametrize("name", ["motor7.xml", "velocity7.xml", "six.urdf"])
def test_converted_servos_hold_the_start_pose_with_the_feed_forward(name: str) -> None:
    robot = choose_robot(MODELS / name).robot
    sim = Sim(arm=robot.arm)
    meas = sim.reset()
    np.testing.assert_allclose(meas.q, robot.arm.q_home, atol=1e-12)
    zero = np.zeros(robot.n)
    for _ in range(125):  # 0.5 s
        robot.update(meas.q, meas.dq)
        meas = sim.step(robot.arm.q_home, zero, robot.h + robot.friction_torque(zero), 0.0)
    # servo + gravity feed-forward: the pose holds (measured: < 1e-4 rad)
    assert np.max(np.abs(meas.q - robot.arm.q_home)) < 2e-3
    assert not sim.arm_torque_violation()


def test_a_torque_limit_missing_everywhere_names_the_key(tmp_path: Path) -> None:
    arm = tmp_path / "arm.xml"
    shutil.copy(MODELS / "scene_table_first.xml", arm)  # without its .robot.toml
    with pytest.raises(RobotModelError, match=r"add `tau_max = \[\.\.\.\]`.*\[limits\] in arm"):
        choose_robot(arm)
    for cmd in ("lint", "run"):
        res = runner.invoke(app, [cmd, "-", "--robot", str(arm)], input="reach [0.5, 0.4, 0.5]\n")
        assert res.exit_code == 2 and "tau_max" in res.output, res.output
    (tmp_path / "arm.robot.toml").write_text("[limits]\ntau_max = [100, 100]\n")
    with pytest.raises(RobotModelError, match="has 2 values, the arm has 7 joints"):
        choose_robot(arm)
    (tmp_path / "arm.robot.toml").write_text("[limits]\ntau_max = 50\nddq_max = 8\n")
    arm_model = choose_robot(arm).arm
    assert list(arm_model.tau_max) == [50.0] * 7 and list(arm_model.ddq_max) == [8.0] * 7
    assert "ddq_max" not in arm_model.defaults and "dq_max" in arm_model.defaults


def test_a_floating_base_is_refused_by_lint_robot_and_run() -> None:
    path = str(MODELS / "free_base.xml")
    for cmd in (["lint", "-"], ["run", "-", "--perception", "truth"], ["robot"]):
        res = runner.invoke(app, [*cmd, "--robot" if cmd[0] != "robot" else path,
                                  *([path] if cmd[0] != "robot" else [])],
                            input="reach [0.5, 0.4, 0.5]\n")  # fmt: skip
        assert res.exit_code == 2, res.output
        assert "free joint ('float')" in res.output and "floating base" in res.output


def test_a_missing_frame_is_named_by_lint_and_run() -> None:
    path = str(MODELS / "servo7_frcrange.xml")
    for cmd in (["lint", "-"], ["run", "-", "--perception", "truth"]):
        res = runner.invoke(
            app, [*cmd, "--robot", path, "--tcp", "flange"], input="reach [0.5, 0.4, 0.5]\n"
        )
        assert res.exit_code == 2 and "no site or body named 'flange'" in res.output, res.output


def test_continuous_joints_have_no_position_condition() -> None:
    robot = choose_robot(MODELS / "continuous7.xml").robot
    assert robot.arm.continuous == [True, False, True, False, True, False, True]
    assert np.isinf(robot.q_min[0]) and np.isinf(robot.q_max[0])
    facts = facts_for(robot, robot.arm.path)  # lint's facts (this was an OverflowError)
    assert 0.5 < facts.reach_m < 2.0
    q, dq = ca.SX.sym("q", robot.n), ca.SX.sym("dq", robot.n)
    fam = JointInvariantBounds("joints", None, "", True, "(3)")
    lo, hi = fam.box(SimpleNamespace(robot=robot, q=q, dq=dq, Ts=0.004))
    f = ca.Function("box", [q, dq], [lo, hi])
    # every joint 4 rad beyond any limit, at rest: continuous joints may accelerate either way,
    # the limited ones must brake back (their lower bound is positive there)
    lo_v, hi_v = (np.asarray(v).ravel() for v in f(np.full(robot.n, 4.0), np.zeros(robot.n)))
    cont = np.array(robot.arm.continuous)
    np.testing.assert_allclose(lo_v[cont], -robot.ddq_max[cont])
    np.testing.assert_allclose(hi_v[cont], robot.ddq_max[cont])
    assert np.all(hi_v[~cont] <= 0.0)


REACH = ["servo7_frcrange.xml", "position6_kv0.xml", "motor7.xml", "velocity7.xml",
         "continuous7.xml", "scene_table_first.xml"]  # fmt: skip


@pytest.mark.parametrize("name", REACH)
def test_reach_a_reachable_point_lint_agrees_with_run(name: str, tmp_path: Path) -> None:
    robot = choose_robot(MODELS / name).robot
    robot.update(robot.q_home, np.zeros(robot.n))
    goal = robot.pos[robot.frame_index("tcp")] + np.array([0.05, -0.06, -0.05])
    prog = f"reach [{goal[0]:.4f}, {goal[1]:.4f}, {goal[2]:.4f}]\n"
    opts = ["--robot", str(MODELS / name)]
    res = runner.invoke(app, ["lint", "-", *opts], input=prog)
    assert res.exit_code == 0, res.output
    out = tmp_path / "out"
    res = runner.invoke(app, ["run", "-", *opts, "--perception", "truth", "--no-video",
                              "--duration", "6", "--out", str(out)], input=prog)  # fmt: skip
    assert res.exit_code == 0, res.output
    s = json.loads((out / "summary.json").read_text(), parse_constant=_no_constants)
    assert s["outcome"] == "reached" and s["final_position_error_m"] < 0.01
    assert s["joint_limit_violations"] == 0 and s["torque_limit_violations"] == 0
    entry = s["robot"]
    assert entry["file"] == name and entry["joints"] == robot.joint_names
    assert entry["frames"]["tcp"]["name"] == robot.frame_names["tcp"]
    for d in entry["defaults"]:  # each default used is said once in the run header
        if not d.startswith("frames."):
            assert res.output.count("defaults used:") == 1 and d in res.output


def _no_constants(name: str) -> float:
    raise ValueError(f"non-strict JSON constant {name}")


def test_rtask_robot_shows_sources_drives_and_frames() -> None:
    path = str(MODELS / "scene_table_first.xml")
    res = runner.invoke(app, ["robot", path, "--format", "json"])
    assert res.exit_code == 0, res.output
    info = json.loads(res.output, parse_constant=_no_constants)
    assert info["camera"] == "wrist_cam" and info["frames"]["camera"]["kind"] == "camera"
    assert info["frames"]["tcp"] == {"name": "pinch_site", "kind": "site",
                                     "from": "default (flange site)"}  # fmt: skip
    j = info["joints"][0]
    assert j["sources"]["tau_max"] == ".robot.toml [limits] tau_max" and j["tau_max"] == 150.0
    assert j["sources"]["dq_max"] == ".robot.toml [limits] dq_max"
    assert j["drive"]["form"] == "position" and j["drive"]["kp"] == 3000.0
    assert info["mass_kg"] > 10 and "ddq_max" in info["defaults"]
    res = runner.invoke(app, ["robot", str(MODELS / "continuous7.xml")])
    assert res.exit_code == 0 and "continuous" in res.output and "attachment_site" in res.output
    cont = json.loads(runner.invoke(app, ["robot", str(MODELS / "continuous7.xml"), "-f",
                                          "json"]).output)  # fmt: skip
    assert cont["joints"][0]["q_min"] is None and math.isclose(cont["joints"][1]["q_max"], 2.09)


def test_home_from_the_sidecar_and_when_it_is_not_used(tmp_path: Path) -> None:
    arm = choose_robot(MODELS / "motor7.xml").arm  # no keyframe: its .robot.toml home
    assert arm.home_source == ".robot.toml home" and arm.key_id == -1
    np.testing.assert_allclose(arm.q_home, [0, 0.6, 0, -1.4, 0, 1.0, 0])
    p = tmp_path / "servo.xml"
    shutil.copy(MODELS / "servo7_frcrange.xml", p)
    (tmp_path / "servo.robot.toml").write_text("home = [0, 0, 0, -1, 0, 0, 0]\n")
    arm = choose_robot(p).arm
    assert arm.home_source == "keyframe 'home'"
    assert any("`home` of .robot.toml is not used" in n for n in arm.notes)
    assert choose_robot(MODELS / "six.urdf").arm.home_source == ".robot.toml home"
    # the embedding API reads no sidecar: a URDF without keyframe starts at zero, said so
    r = Robot.from_file(MODELS / "six.urdf")
    assert r.arm.home_source.startswith("default") and "home" in r.arm.defaults


def test_the_video_of_an_arm_without_camera_is_the_external_view(tmp_path: Path) -> None:
    res = runner.invoke(app, ["run", "-", "--robot", str(MODELS / "motor7.xml"), "--perception",
                              "truth", "--duration", "0.5", "--out", str(tmp_path)],
                        input="reach [0.5, 0.55, 0.55]\n")  # fmt: skip
    assert res.exit_code in (0, 1), res.output  # 0.5 s is too short to arrive: no matter
    assert "wrote" in res.output and "run.mp4" in res.output, res.output
    assert "not rendered" not in res.output
