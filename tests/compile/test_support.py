"""The table row: the scene's surface is found, and the lowest hand point's kinematics are right.

The row's height, rate and acceleration are checked against finite differences of the
Pinocchio kinematics, and the lowest point itself against MuJoCo's geometry of the same pose.
"""

from __future__ import annotations

import casadi as ca
import mujoco
import numpy as np
import pytest

from reactive_dsl.compile.context import CompileContext
from reactive_dsl.compile.families.support import SupportConstraint
from reactive_dsl.robot import Robot
from reactive_dsl.robot.bundled import SCENE_PATH
from reactive_dsl.sim import Sim
from reactive_dsl.sim.support import geom_corners, support_surface


@pytest.fixture(scope="module")
def found():
    return Sim().support_surface("tcp")


def test_the_bundled_table_is_found_with_the_hand(found) -> None:
    assert found is not None
    assert found.top_z == pytest.approx(0.0)  # the table top, not the floor at -0.75 m
    pts = np.array(found.points)
    # fingertips reach 15 mm past the TCP along its z; the hand box spans ±85 mm
    assert pts[:, 2].max() == pytest.approx(0.015, abs=1e-4)
    assert pts[:, 1].max() == pytest.approx(0.085, abs=1e-4)


def _scene(table: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(
        f"""<mujoco><worldbody>
        <geom name="floor" type="plane" size="2 2 0.1" pos="0 0 -0.5"/>
        {table}
        <body name="arm" pos="0 0 0.4"><joint type="hinge" axis="0 1 0"/>
          <geom type="box" size="0.02 0.03 0.04"/>
          <site name="tcp" pos="0 0 -0.05" zaxis="0 0 -1"/>
        </body></worldbody></mujoco>"""
    )


@pytest.mark.parametrize(
    ("table", "top"),
    [
        ('<geom type="box" size="0.5 0.5 0.05" pos="0 0 0.05"/>', 0.1),
        ('<geom type="box" size="0.5 0.5 0.05" pos="0 0 0.05" contype="0" conaffinity="0"/>', -0.5),
        ('<geom type="box" size="0.1 0.1 0.3" pos="0 0 0.6"/>', -0.5),  # above: not under it
    ],
)
def test_the_highest_collidable_surface_under_the_hand_is_taken(table: str, top: float) -> None:
    m = _scene(table)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    fixed = m.geom_bodyid == 0
    s = support_surface(mujoco, m, d, "tcp", fixed)
    assert s is not None and s.top_z == pytest.approx(top)
    # the arm's box in the TCP frame (z down): from 10 mm to 90 mm above the TCP
    pts = np.array(s.points)
    assert pts[:, 2].max() == pytest.approx(-0.01) and pts[:, 2].min() == pytest.approx(-0.09)
    assert len(pts) == 8


def test_the_objects_tops_are_read_above_their_origins(found) -> None:
    # the bundled orange's radius, also as the scene's designated `object`
    assert found.objects == (("orange", pytest.approx(0.04)), ("object", pytest.approx(0.04)))
    m = mujoco.MjModel.from_xml_string(
        """<mujoco><worldbody>
        <geom type="box" size="0.5 0.5 0.05" pos="0 0 -0.05"/>
        <body name="can" pos="0.2 0 0"><freejoint/>
          <geom type="cylinder" size="0.03 0.06" pos="0 0 0.06"/></body>
        <body name="tray" pos="-0.2 0 0.01"><freejoint/>
          <geom type="box" size="0.1 0.1 0.01"/>
          <body name="cup" pos="0 0 0.01"><geom type="box" size="0.02 0.02 0.04" pos="0 0 0.04"/>
          </body></body>
        <body name="ghost" pos="0 0.2 0.1"><freejoint/>
          <geom type="sphere" size="0.05" contype="0" conaffinity="0"/></body>
        <body name="arm" pos="0 0 0.4"><joint type="hinge" axis="0 1 0"/>
          <geom type="box" size="0.02 0.03 0.04"/><site name="tcp" pos="0 0 -0.05"/>
        </body></worldbody></mujoco>"""
    )
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    loose = np.isin(m.geom_bodyid, [m.body(n).id for n in ("can", "tray", "cup", "ghost")])
    s = support_surface(mujoco, m, d, "tcp", m.geom_bodyid == 0, loose)
    tops = dict(s.objects)
    # a can whose origin is its base; a tray carrying a cup (its top counts for the tray); a
    # geom nothing collides with is no object
    assert tops == {
        "can": pytest.approx(0.12),
        "tray": pytest.approx(0.09),
        "cup": pytest.approx(0.08),
    }


def test_no_surface_below_the_hand_gives_none() -> None:
    m = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body pos="0 0 0.4"><joint type="hinge"/>'
        '<geom type="sphere" size="0.02"/><site name="tcp"/></body></worldbody></mujoco>'
    )
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert support_surface(mujoco, m, d, "tcp", m.geom_bodyid == 0) is None


def _numeric(robot: Robot, points) -> ca.Function:
    ctx = CompileContext(robot=robot, Ts=0.004)
    fam = SupportConstraint(
        "support", None, "", False, "", axis="z", value=0.0, body="tcp", points=points
    )
    p, dp, drift, row = fam.margin_expr(ctx)
    return ctx, ca.Function("f", [ctx.layout.finish()], [p, dp, drift, row])


def _params(robot: Robot, ctx: CompileContext, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    robot.update(q, dq)
    s = ctx.layout.slices
    p = np.zeros(ctx.layout.size)
    p[s["dq"]] = dq
    p[s["frame_pos"]] = robot.pos.ravel()
    p[s["frame_rot"]] = robot.rot.reshape(-1, 3).ravel()
    p[s["frame_jac"]] = robot.jac.reshape(-1, robot.n).ravel()
    p[s["frame_dJdq"]] = robot.dJdq.ravel()
    return p


def _lowest_z(robot: Robot, pts: np.ndarray, q: np.ndarray, which: int) -> float:
    robot.update(q, np.zeros(robot.n))
    i = robot.frame_index("tcp")
    return float(robot.pos[i, 2] + (robot.rot[i] @ pts[which])[2])


def test_the_lowest_point_moves_as_finite_differences_say(found) -> None:
    robot = Robot.bundled()
    pts = np.array(found.points)
    ctx, f = _numeric(robot, found.points)
    rng = np.random.default_rng(3)
    i = robot.frame_index("tcp")
    for _ in range(5):
        q = robot.q_home + rng.uniform(-0.6, 0.6, robot.n)
        dq = rng.uniform(-0.8, 0.8, robot.n)
        u = rng.uniform(-3.0, 3.0, robot.n)
        z, dz, drift, row = (np.asarray(v).ravel() for v in f(_params(robot, ctx, q, dq)))
        robot.update(q, dq)
        which = int(np.argmin((pts @ robot.rot[i].T)[:, 2]))
        assert z[0] == pytest.approx(_lowest_z(robot, pts, q, which), abs=1e-9)
        h = 1e-5
        fd = _lowest_z(robot, pts, q + h * dq, which) - _lowest_z(robot, pts, q - h * dq, which)
        assert dz[0] == pytest.approx(fd / (2 * h), abs=1e-6)
        # second derivative along q(t) = q + dq t + u t²/2: drift + row @ u
        h = 1e-4
        zp = _lowest_z(robot, pts, q + h * dq + 0.5 * h * h * u, which)
        zm = _lowest_z(robot, pts, q - h * dq + 0.5 * h * h * u, which)
        fd2 = (zp - 2 * z[0] + zm) / (h * h)
        assert drift[0] + row @ u == pytest.approx(fd2, abs=1e-4)


def test_the_lowest_point_is_mujocos_lowest_hand_corner(found) -> None:
    """Pinocchio's TCP plus the lowest offset is the lowest corner of MuJoCo's hand geoms."""
    robot = Robot.bundled()
    ctx, f = _numeric(robot, found.points)
    m = mujoco.MjModel.from_xml_path(str(SCENE_PATH))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    hand = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "hand")
    geoms = [
        g for g in range(m.ngeom)
        if (m.geom_bodyid[g] == hand or m.body_parentid[m.geom_bodyid[g]] == hand)
        and (m.geom_contype[g] or m.geom_conaffinity[g])
    ]  # fmt: skip
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = robot.q_home + rng.uniform(-0.8, 0.8, robot.n)
        d.qpos[:7] = q
        mujoco.mj_forward(m, d)
        truth = min(geom_corners(m, d, g)[:, 2].min() for g in geoms)
        z = float(f(_params(robot, ctx, q, np.zeros(robot.n)))[0])
        assert z == pytest.approx(truth, abs=1e-6)


def test_reading_the_table_leaves_a_running_simulation_alone() -> None:
    sim = Sim(seed=4, q_noise_std=1e-4)  # its noise stream must go on, too
    meas = sim.reset()
    for _ in range(20):
        meas = sim.step(meas.q + 0.01, meas.dq, np.zeros(sim.n), 0.0)
    qpos, t = sim.data.qpos.copy(), sim.t
    after = Sim(seed=4, q_noise_std=1e-4)
    m2 = after.reset()
    for _ in range(20):
        m2 = after.step(m2.q + 0.01, m2.dq, np.zeros(after.n), 0.0)
    assert sim.support_surface("tcp") is not None
    nxt, ref = (
        sim.step(meas.q, meas.dq, np.zeros(sim.n), 0.0),
        after.step(m2.q, m2.dq, np.zeros(sim.n), 0.0),
    )
    assert sim.t == after.t == t + sim.dt
    assert np.array_equal(nxt.q, ref.q) and np.array_equal(sim.data.qpos, after.data.qpos)
    assert not np.array_equal(qpos, sim.data.qpos)  # it moved on from where it was
