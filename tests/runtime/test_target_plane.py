"""The plane over the target: on while the hand approaches its target from above.

``compile/families/support.py`` keeps the hand's lowest point above the table, and (a second
row) above the target's top while a task approaches its scene-object target from above: the
interpreter turns that row on from the first cycle in which the hand is above it, and off for
a grasp's blind descent.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from reactive_dsl.compile import CompileOptions
from reactive_dsl.compile.families.support import TARGET_CLEARANCE_M
from reactive_dsl.language import parse
from reactive_dsl.robot import Robot
from reactive_dsl.runtime import Interpreter, Measurements, run
from reactive_dsl.runtime.interpreter import TARGET_PLANE_RISE_M_S
from reactive_dsl.runtime.run import RunConfig, run_program, support_of
from reactive_dsl.sim import Sim

ORANGE_TOP = 0.04  # the orange's radius: its top above its centre


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.bundled()


def _run(robot: Robot, program: str, seconds: float, target=None):
    """Step ``program`` against the bundled scene with the orange's true position (or the
    fixed ``target``) as the measurement; per cycle the phase, the plane and the hand's
    lowest point."""
    sim = Sim()
    sup = support_of(sim, robot)
    ctrl = Interpreter(parse(program), robot, CompileOptions(support=sup))
    over = ctrl.p[ctrl.tc.slices["over_target"]]
    pts = np.array(sup.points)
    meas = sim.reset()
    m = Measurements(target_valid=True, target_velocity=np.zeros(3))
    rows = []
    for _ in range(int(seconds / sim.dt)):
        m.tau = meas.tau
        m.target_position = sim.body_position("orange") if target is None else target
        cmd = ctrl.step(meas.q, meas.dq, m, meas.t)
        i = ctrl.i_tcp
        low = robot.pos[i][2] + float(np.min(pts @ robot.rot[i][2]))
        plane = float(over[1]) if over[0] > 0.5 else None  # None: the row is off
        rows.append((ctrl.status.phase, plane, low))
        if ctrl.status.done:
            break
        meas = sim.step(cmd.q_ref, cmd.dq_ref, cmd.tau_ff, cmd.gripper)
    return ctrl, rows


def test_the_plane_is_over_the_target_while_approaching_and_off_for_the_descent(robot) -> None:
    ctrl, rows = _run(robot, "grasp orange", 8.0)
    assert ctrl.tc.over_target.target_top == pytest.approx(ORANGE_TOP)
    assert ctrl.tc.over_target.name == "above orange [hand]"
    over = 0.04 + ORANGE_TOP + TARGET_CLEARANCE_M  # the orange's centre is 4 cm up
    hover = [zp for ph, zp, _ in rows if ph == "pregrasp"]
    assert hover[-1] == pytest.approx(over, abs=1e-3)
    assert all(zp is not None for zp in hover[5:])  # on from the start (the hand is high)
    descent = [zp for ph, zp, _ in rows if ph in ("approach", "close", "lift")]
    assert descent and all(zp is None for zp in descent)
    # the hand was above the plane whenever it was on (up to the robust margin's mm)
    assert min(low - zp for _, zp, low in rows if zp is not None) > -1e-3
    assert ctrl.status.outcome == "grasped", ctrl.status.message


def test_a_target_above_the_hand_raises_the_plane_only_once_the_hand_is_above_it(robot):
    # a target 60 cm up: the hand starts below its top, the row stays off until the hand has
    # risen above the level, and then the plane never jumps faster than it may rise
    ctrl, rows = _run(robot, "reach orange", 5.0, target=np.array([0.4, 0.35, 0.6]))
    on = [k for k, (_, zp, _) in enumerate(rows) if zp is not None]
    assert on, "the hand never got above the target"
    k = on[0]
    assert rows[0][2] < 0.6 and k > 0  # it did start below the target
    assert rows[k][2] >= rows[k][1]  # above the plane when it was turned on
    assert all(zp is not None for _, zp, _ in rows[k:])
    steps = np.diff([zp for _, zp, _ in rows[k:]])
    assert steps.max() <= TARGET_PLANE_RISE_M_S * ctrl.Ts + 1e-12


def test_a_point_target_has_no_plane_over_it(robot) -> None:
    sup = support_of(Sim(), robot)
    ctrl = Interpreter(parse("reach [0.4, 0.3, 0.2]"), robot, CompileOptions(support=sup))
    assert ctrl.tc.over_target is None and ctrl.tc.support is not None


def test_the_designated_object_has_its_plane(robot) -> None:
    sup = support_of(Sim(), robot)
    ctrl = Interpreter(parse("reach object"), robot, CompileOptions(support=sup))
    assert ctrl.tc.over_target.target_top == pytest.approx(ORANGE_TOP)


def _shove_down(tmp_path, newton: float) -> str:
    f = tmp_path / "down.toml"
    f.write_text(
        'name = "down"\n[[push]]\nstart_s = 1.2\nduration_s = 1.2\nbody = "hand"\n'
        f"force_N = [0.0, 0.0, {-newton}]\nramp_s = 0.1\n"
    )
    return str(f)


def test_a_push_down_onto_the_target_is_braked_above_it(tmp_path, monkeypatch) -> None:
    """Over the orange near the goal, a 40 N push straight down: with the table's plane
    alone the open fingers land on the orange (and knock it); raised over it, the hand stays
    above it."""
    prog = parse("reach orange keep_visible wall y >= 0.2 compliant robust")
    sc = _shove_down(tmp_path, 40.0)
    cfg = RunConfig(scenario=sc, perception="truth")
    with monkeypatch.context() as mp:
        table_only = run.support_of

        def no_objects(*args, **kwargs):
            return dataclasses.replace(table_only(*args, **kwargs), objects=())

        mp.setattr(run, "support_of", no_objects)
        off = run_program(prog, cfg)
    assert off.interpreter.tc.over_target is None
    assert off.summary.object_contact_cycles > 0
    on = run_program(prog, cfg)
    s = on.summary
    assert s.object_contact_cycles == 0 and s.scene_contact_cycles == 0
    assert s.frames_target_outside == 0
