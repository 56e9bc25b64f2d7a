"""`--robot FILE` on run, lint and explain, with the second arm in examples/robots/."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from reactive_dsl.cli import app
from reactive_dsl.errors import RobotModelError
from reactive_dsl.robot.choice import choose_robot

ROOT = Path(__file__).resolve().parents[2]
IIWA = ROOT / "examples" / "robots" / "iiwa14_scene.xml"
MODELS = ROOT / "tests" / "robot" / "models"
runner = CliRunner()

URDF = """<robot name="three_link">
  <link name="base"/><link name="l1"><inertial><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l3"><inertial><mass value="0.5"/>
    <inertia ixx="0.005" iyy="0.005" izz="0.005" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="ee"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="50" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.4"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="50" velocity="2"/>
  </joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.25 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="30" velocity="2"/>
  </joint>
  <joint name="tip" type="fixed"><parent link="l3"/><child link="ee"/>
    <origin xyz="0.25 0 0"/></joint>
</robot>
"""


def test_frames_come_from_the_sidecar_and_options() -> None:
    choice = choose_robot(IIWA)
    assert choice.frames == {"tcp": "tcp", "elbow": "elbow", "camera": "eye"}
    assert choice.scene == IIWA and choice.robot.n == 7 and choice.robot.camera is not None
    assert choose_robot(IIWA, elbow="link3").frames["elbow"] == "link3"


def test_bad_sidecar_and_missing_frames_are_clear(tmp_path: Path) -> None:
    arm = tmp_path / "arm.xml"
    arm.write_text(IIWA.read_text())
    (tmp_path / "arm.robot.toml").write_text('[frames]\ntcp = "tcp"\nwrist = "x"\n')
    with pytest.raises(RobotModelError, match=r"arm\.robot\.toml: field `frames.wrist`"):
        choose_robot(arm)
    (tmp_path / "arm.robot.toml").write_text('[frames]\ntcp = "tool0"\n')
    with pytest.raises(RobotModelError, match="tool0"):
        choose_robot(arm)
    with pytest.raises(RobotModelError, match="no such robot file"):
        choose_robot(tmp_path / "none.xml")


def test_run_lint_and_explain_take_the_second_arm(tmp_path: Path) -> None:
    prog = "reach orange keep_visible wall y >= 0.2 compliant robust\n"
    res = runner.invoke(app, ["run", "-", "--robot", str(IIWA), "--perception", "truth",
                              "--out", str(tmp_path), "--no-video"], input=prog)  # fmt: skip
    assert res.exit_code == 0, res.output
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["outcome"] == "reached" and s["wall_min_margin_m"] >= 0.0
    assert s["frames_target_outside"] == 0
    res = runner.invoke(app, ["lint", "-", "--robot", str(IIWA)], input="reach [0.3, 0.4, 1.6]\n")
    assert res.exit_code == 1 and "the arm reaches 1.07 m" in res.output
    res = runner.invoke(app, ["explain", "-", "--robot", str(IIWA), "-f", "json"], input=prog)
    assert res.exit_code == 0, res.output
    assert '"wall y>=0.2 [elbow]"' in res.output


def test_a_urdf_is_linted_and_simulated_in_the_bundled_world(tmp_path: Path) -> None:
    urdf = MODELS / "six.urdf"  # its six.robot.toml gives only `home`
    opts = ["--robot", str(urdf), "--tcp", "tool0"]
    # base at (0, 0.4, 0) in the bundled world; 5-6 cm from where the tcp starts
    goal = "reach [-0.286, 0.474, 0.735]\n"
    res = runner.invoke(app, ["lint", "-", *opts], input=goal)
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["run", "-", *opts, "--perception", "truth", "--no-video",
                              "--out", str(tmp_path / "out")], input=goal)  # fmt: skip
    assert res.exit_code == 0, res.output
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["final_position_error_m"] < 0.01 and s["torque_limit_violations"] == 0
    assert s["joint_limit_violations"] == 0
    assert s["robot"]["frames"]["tcp"] == {"name": "tool0", "kind": "body", "origin": "--tcp"}
    assert s["robot"]["defaults"] == ["frames.elbow", "ddq_max"]
    assert "defaults used: ddq_max" in res.output and "mesh file(s) not found" in res.output


def test_an_arm_with_fewer_joints_than_the_task_is_refused_by_lint_and_run(tmp_path: Path):
    urdf = tmp_path / "three_link.urdf"
    urdf.write_text(URDF)
    opts = ["--robot", str(urdf), "--tcp", "ee", "--elbow", "l2"]
    for cmd in (["lint", "-"], ["run", "-", "--perception", "truth", "--no-video"]):
        res = runner.invoke(app, [*cmd, *opts], input="reach [0.4, 0.5, 0.3]\n")
        assert res.exit_code == 2, res.output
        assert "the arm has 3 joints" in res.output and "at least 6" in res.output
    res = runner.invoke(app, ["lint", "-", "--tcp", "ee"], input="reach orange\n")
    assert res.exit_code == 2  # frame names without a robot file


def test_the_embedding_example_runs() -> None:
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "embed_loop.py")],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stdout + out.stderr
    assert "outcome: reached" in out.stdout
