"""Every count of summary.json that judges a run can be non-zero: a case built to trigger each."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from reactive_dsl.language import check
from reactive_dsl.runtime.run import RunConfig, run_program

ROOT = Path(__file__).resolve().parents[2]
CASE = (ROOT / "programs" / "case_study.task").read_text()


def _program():
    prog, diags = check(CASE, "case_study.task")
    assert prog is not None, diags
    return prog


def _shove(
    tmp_path: Path, newton: float, down: float = 0.0, start: float = 0.3, length: float = 0.6
) -> str:
    f = tmp_path / "shove.toml"
    f.write_text(
        f'name = "shove"\n[[push]]\nstart_s = {start}\nduration_s = {length}\nbody = "hand"\n'
        f"force_N = [0.0, {-newton}, {-down}]\nramp_s = 0.1\n"
    )
    return str(f)


@pytest.fixture(scope="module")
def shoved(tmp_path_factory):
    """A 4000 N shove towards the wall: far beyond what the servos and the wall can hold."""
    sc = _shove(tmp_path_factory.mktemp("shove"), 4000.0)
    return run_program(_program(), RunConfig(scenario=sc, perception="truth", duration=1.2))


def test_demanded_torque_beyond_the_limit_is_counted(shoved) -> None:
    s = shoved.summary
    # the measured torque is clipped: it never exceeds tau_max, the demand does
    assert (abs(shoved.trace["tau"]) <= shoved.interpreter.robot.tau_max + 1e-6).all()
    assert s.torque_limit_violations > 0
    assert s.torque_saturated_cycles > 0
    assert not s.success


@pytest.fixture(scope="module")
def pushed_through(tmp_path_factory):
    """A 150 N shove towards the wall: the wall rows give way (a 4000 N one ends the run as a
    fault, implausible measurements, before they do)."""
    sc = _shove(tmp_path_factory.mktemp("push"), 150.0)
    return run_program(_program(), RunConfig(scenario=sc, perception="truth", duration=1.2))


def test_wall_crossed_and_relaxed_fail_the_run(pushed_through) -> None:
    s = pushed_through.summary
    assert s.wall_min_margin_m < -0.001 and s.wall_crossed
    assert s.wall_relaxed_cycles > 0
    walls = [r for r in s.relaxed if r.name.startswith("wall")]
    assert walls and walls[0].source.startswith("wall y >= 0.2") and walls[0].line is not None
    assert not s.success


def test_image_loss_is_reported(shoved) -> None:
    s = shoved.summary
    assert s.frames_target_outside > 0 and s.target_left_image
    json.dumps(s.model_dump(), allow_nan=False)  # strict JSON even with the target behind


def test_image_loss_is_reported_apart_from_a_reached_task() -> None:
    # without robust bounds, a pixel bias within the design envelope lets the target leave the
    # image under the case study's push; the grace period bridges it and the task is reached
    cfg = RunConfig(scenario="push", robust=False, perception="truth", errors="within", seed=0)
    s = run_program(_program(), cfg).summary
    assert s.outcome == "reached"
    assert s.frames_target_outside > 0 and s.target_left_image


def test_touching_the_table_is_counted(tmp_path: Path) -> None:
    """Without the table row a compliant arm shoved down yields onto the table: those cycles
    are counted (the table's reaction is no term of the controller's)."""
    sc = _shove(tmp_path, 0.0, down=60.0, start=1.0, length=1.0)  # from 10 cm above it
    cfg = RunConfig(scenario=sc, perception="truth", duration=2.5, support=False)
    s = run_program(_program(), cfg).summary
    assert s.scene_contact_cycles > 0


def test_the_table_row_keeps_the_shoved_hand_off_the_table(tmp_path: Path) -> None:
    """The same shove with the scene's table as a row (the default): the hand is braked above
    it (compile/families/support.py)."""
    sc = _shove(tmp_path, 0.0, down=60.0, start=1.0, length=1.0)
    res = run_program(_program(), RunConfig(scenario=sc, perception="truth", duration=2.5))
    assert res.interpreter.tc.support is not None
    assert res.summary.scene_contact_cycles == 0


def test_touching_an_object_is_counted() -> None:
    """A point target inside the orange: the hand runs into it (a reach should not)."""
    prog, diags = check("reach [0.4, 0.3, 0.03]", "into_orange.task")
    assert prog is not None, diags
    s = run_program(prog, RunConfig(scenario="nominal", perception="truth", duration=3.0)).summary
    assert s.object_contact_cycles > 0 and s.scene_contact_cycles == 0


def test_an_exact_world_counts_nothing() -> None:
    s = run_program(_program(), RunConfig(scenario="nominal", perception="truth")).summary
    assert s.success
    assert s.torque_limit_violations == s.torque_saturated_cycles == s.scene_contact_cycles == 0
    assert s.object_contact_cycles == 0
    assert not s.wall_crossed and s.wall_relaxed_cycles == 0 and not s.target_left_image
    assert s.errors == {}
