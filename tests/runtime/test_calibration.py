"""`rtask calibrate`: friction by least squares, boxes from residuals, and `run` using them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from reactive_dsl.cli import app
from reactive_dsl.compile import CompileOptions, compile_program
from reactive_dsl.errors import RobotModelError
from reactive_dsl.language import check
from reactive_dsl.robot import Robot
from reactive_dsl.runtime.calibration import (
    Calibration,
    FrictionFit,
    excitation,
    load_calibration,
    write_calibration,
)
from reactive_dsl.sim import Sim

ROOT = Path(__file__).resolve().parents[2]


def test_excitation_identifies_a_plants_friction() -> None:
    """A plant whose friction is not the model's: least squares finds the plant's (distal
    joints within 15 %, where the arm's inertia errors matter least)."""
    sim = Sim(seed=1)
    dofs = sim._dofadr
    sim.model.dof_damping[dofs] *= 1.6
    sim.model.dof_frictionloss[dofs] *= 0.6
    fit = excitation(Robot.bundled(), sim, duration_s=6.0)
    true_v, true_c = sim.model.dof_damping[dofs], sim.model.dof_frictionloss[dofs]
    np.testing.assert_allclose(fit.viscous[4:], true_v[4:], rtol=0.15)
    np.testing.assert_allclose(fit.coulomb[4:], true_c[4:], rtol=0.15)
    # and far from the model's nominal values the plant no longer has
    nominal = Robot.bundled().friction_viscous
    assert np.all(np.abs(np.array(fit.viscous[4:]) - nominal[4:]) > 0.3 * nominal[4:])


def test_calibration_file_round_trip_and_errors(tmp_path: Path) -> None:
    f = FrictionFit([0.1] * 7, [0.2] * 7, 0.01, [0.0] * 7, 10)
    cal = Calibration("arm.xml", f, {"wall_m": 0.002, "feature_px": 12.0}, {"walls": {"x": 1.0}})
    p = tmp_path / "arm.calib.toml"
    write_calibration(cal, p)
    back = load_calibration(p, 7)
    assert back.friction.viscous == [0.1] * 7
    assert back.boxes == {"wall_m": 0.002, "feature_px": 12.0}
    with pytest.raises(RobotModelError, match="7 joints, the robot 6"):
        load_calibration(p, 6)
    p.write_text("[robust]\nwall_mm = 3\n")
    with pytest.raises(RobotModelError, match="no key 'wall_mm'"):
        load_calibration(p, 7)


def test_calibrated_boxes_serve_robust_without_numbers() -> None:
    robot = Robot.bundled()
    cal = (("feature_px", 17.0), ("wall_m", 0.003), ("wall_m_s2", 0.5))
    opts = CompileOptions(calibrated=cal, jit="off")
    bare, _ = check("reach [0.4, 0.25, 0.3] wall y >= 0.2 robust\n", "a")
    given, _ = check("reach [0.4, 0.25, 0.3] wall y >= 0.2 robust 2 mm\n", "b")
    e = compile_program(bare, robot, opts).errors
    assert (e.feature_px, e.wall_m, e.wall_m_s2) == (17.0, 0.003, 0.5)
    e = compile_program(given, robot, opts).errors
    assert e.wall_m != 0.003 and e.feature_px != 17.0  # explicit numbers win
    # the measured joint residual widens the joint invariant set's margins
    from reactive_dsl.compile.families import JointInvariantBounds

    cal_j = (*cal, ("joint_rad", 0.004), ("joint_rad_s", 0.05))
    tc = compile_program(bare, robot, CompileOptions(calibrated=cal_j, jit="off"))
    (joints,) = [f for f in tc.families if isinstance(f, JointInvariantBounds)]
    assert joints.position_margin == 0.004
    assert joints.velocity_margin == pytest.approx(0.05 / robot.dq_max.min())
    plain = compile_program(bare, robot, CompileOptions(jit="off"))
    (joints,) = [f for f in plain.families if isinstance(f, JointInvariantBounds)]
    assert (joints.position_margin, joints.velocity_margin) == (1e-3, 0.01)


def test_calibrate_command_writes_a_file_run_uses(tmp_path: Path) -> None:
    out = tmp_path / "arm.calib.toml"
    res = CliRunner().invoke(app, ["calibrate", "--errors", "within", "--episodes", "1",
                                   "--seed", "3", "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    cal = load_calibration(out, 7)
    assert cal.friction is not None and len(cal.friction.viscous) == 7
    assert {"wall_m", "wall_m_s", "feature_px", "feature_px_s", "joint_rad"} <= set(cal.boxes)
    assert cal.measured["walls"]["one_step_velocity_max_m_s"] > 0
    assert cal.measured["joints"]["one_step_position_max_rad"] > 0
    run = CliRunner().invoke(app, ["run", str(ROOT / "programs" / "reach_point.task"),
                                   "--perception", "truth", "--no-video", "--calibration",
                                   str(out), "--out", str(tmp_path / "r")])  # fmt: skip
    assert run.exit_code in (0, 1), run.output
    assert "using the calibration" in run.output
    assert json.loads((tmp_path / "r" / "summary.json").read_text())["cycles"] > 0
    bad = tmp_path / "bad.calib.toml"
    bad.write_text("[friction]\nviscous = [1]\ncoulomb = [1]\n")
    res = CliRunner().invoke(app, ["run", str(ROOT / "programs" / "reach_point.task"),
                                   "--calibration", str(bad)])  # fmt: skip
    assert res.exit_code == 2 and "1 joints, the robot 7" in res.output


def test_episodes_use_the_calibrated_friction_as_run_does(tmp_path: Path) -> None:
    """`reproduce --calibration` runs on the episode runner: its controller must have the
    identified friction, not the model file's (before, only `rtask run` applied it)."""
    from reactive_dsl.runtime.episode import EpisodeConfig, EpisodeRunner

    f = FrictionFit([0.123] * 7, [0.045] * 7, 0.02, [0.0] * 7, 10)
    p = tmp_path / "bundled.calib.toml"
    write_calibration(Calibration("bundled", f, {}, {}), p)
    runner = EpisodeRunner()
    text = "reach [0.4, 0.25, 0.3]\n"
    cal = EpisodeConfig(program=text, options={"calibration": str(p)}, perception="truth")
    plain = EpisodeConfig(program=text, perception="truth")
    interp, _, _ = runner.setup(cal)
    np.testing.assert_allclose(interp.robot.friction_viscous, 0.123)
    np.testing.assert_allclose(interp.robot.friction_coulomb, 0.045)
    interp2, _, _ = runner.setup(plain)  # the file's friction, from a robot of its own
    assert not np.allclose(interp2.robot.friction_viscous, 0.123)
