"""Compiled program: families with spans, and the symbolic rows checked against a second source."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from reactive_dsl.compile import CompileOptions, compile_program
from reactive_dsl.compile.context import CompileContext
from reactive_dsl.compile.families import KeepVisibleConstraint, WallConstraint
from reactive_dsl.errors import CompileError
from reactive_dsl.language import parse
from reactive_dsl.robot import Robot

CASE_STUDY = "reach orange keep_visible wall y >= 0.2 m for tcp, elbow compliant robust"


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.bundled()


def _fill(ctx: CompileContext, robot: Robot, q: np.ndarray, dq: np.ndarray, p: np.ndarray):
    robot.update(q, dq)
    s = ctx.layout.slices
    p[s["q"]] = q
    p[s["dq"]] = dq
    p[s["M"]] = robot.M.ravel()
    p[s["h"]] = robot.h
    p[s["frame_pos"]] = robot.pos.ravel()
    p[s["frame_rot"]] = robot.rot.ravel()
    p[s["frame_jac"]] = robot.jac.ravel()
    p[s["frame_dJdq"]] = robot.dJdq.ravel()


def test_case_study_families_carry_their_spans(robot: Robot) -> None:
    prog = parse(CASE_STUDY)
    tc = compile_program(prog, robot)
    by_source = {f.name: f.source for f in tc.families}
    assert by_source["keep_visible"] == "keep_visible"
    assert by_source["wall y>=0.2 [tcp]"] == "wall y >= 0.2 m for tcp, elbow"
    assert by_source["wall y>=0.2 [elbow]"] == "wall y >= 0.2 m for tcp, elbow"
    assert tc.robust and tc.errors.wall_m == pytest.approx(1e-3)
    assert tc.errors.feature_px == pytest.approx(8.0)
    assert tc.compliance == (1.0, 20.0)
    # rows: 7 torque + 6 task velocity + 6 task acceleration + 2 walls + 2 image features
    assert tc.qp.m == 23 and tc.qp.n == 7
    names = [b.name for b in tc.qp.blocks]
    assert names == [
        "torque limits", "task velocity", "task acceleration",
        "wall y>=0.2 [tcp]", "wall y>=0.2 [elbow]", "keep_visible",
    ]  # fmt: skip
    hard = {b.name: b.hard for b in tc.qp.blocks}
    assert hard["torque limits"] and not hard["keep_visible"] and not hard["wall y>=0.2 [tcp]"]


def test_no_robust_option_overrides_the_program(robot: Robot) -> None:
    tc = compile_program(parse(CASE_STUDY), robot, CompileOptions(robust=False))
    assert not tc.robust and tc.errors.wall_m == 0.0 and tc.errors.feature_px == 0.0


def test_unknown_backend_and_missing_frame_are_clear_errors(robot: Robot) -> None:
    with pytest.raises(Exception, match="unknown QP backend 'nope'"):
        compile_program(parse("reach [0.4, 0.3, 0.3]"), robot, CompileOptions(backend="nope"))
    with pytest.raises(CompileError, match="no frame `wrist`"):
        compile_program(parse("reach [0.4, 0.3, 0.3] wall z >= 0.1 for wrist"), robot)


def _feature_function(robot: Robot):
    ctx = CompileContext(robot=robot, Ts=0.004)
    kv = KeepVisibleConstraint("keep_visible", None, "", False, "(30)-(33)")
    xi, dxi, drift, P = kv.feature_expr(ctx)
    p = ctx.layout.finish()
    return ctx, ca.Function("feat", [p, ctx.u], [xi, dxi, drift + P @ ctx.u])


def _pixel(robot: Robot, q: np.ndarray, target: np.ndarray) -> np.ndarray:
    robot.update(q, np.zeros(robot.n))
    i = robot.frame_index("camera")
    c = robot.rot[i].T @ (target - robot.pos[i])
    cam = robot.camera
    return np.array([cam.focal_px * c[0] / c[2] + cam.cu, cam.focal_px * c[1] / c[2] + cam.cv])


def test_image_feature_rows_match_finite_differences(robot: Robot) -> None:
    """ξ, ξ̇ = P q̇ and ξ̈ = Ṗq̇ + P u (eqs. (30)–(31)) against the pinhole projection."""
    ctx, fn = _feature_function(robot)
    s = ctx.layout.slices
    rng = np.random.default_rng(1)
    h = 1e-5
    for _ in range(20):
        q = robot.q_home + rng.normal(scale=0.15, size=robot.n)
        dq = rng.normal(scale=0.4, size=robot.n)
        u = rng.normal(scale=2.0, size=robot.n)
        robot.update(q, np.zeros(robot.n))
        i = robot.frame_index("camera")
        target = robot.pos[i] + robot.rot[i] @ np.array([0.03, -0.02, 0.35])
        p = np.zeros(ctx.layout.size)
        _fill(ctx, robot, q, dq, p)
        p[s["target_pos"]] = target
        p[s["target_vel"]] = 0.0
        xi, dxi, ddxi = (np.array(v).ravel() for v in fn(p, u))

        def at(t: float, q=q, dq=dq, u=u, target=target) -> np.ndarray:
            qt = pin.integrate(robot.model, q, dq * t + 0.5 * u * t * t)
            return _pixel(robot, qt, target)

        np.testing.assert_allclose(xi, at(0.0), atol=1e-9)
        fd1 = (at(h) - at(-h)) / (2 * h)
        fd2 = (at(h) - 2 * at(0.0) + at(-h)) / h**2
        np.testing.assert_allclose(dxi, fd1, rtol=1e-5, atol=1e-4)
        np.testing.assert_allclose(ddxi, fd2, rtol=1e-3, atol=0.5)


def test_wall_row_is_the_signed_distance_of_the_frame(robot: Robot) -> None:
    ctx = CompileContext(robot=robot, Ts=0.004)
    wall = WallConstraint("w", None, "", False, "", axis="y", sign=-1.0, value=0.5, body="elbow")
    pe, dpe, drift, row = wall.margin_expr(ctx)
    fn = ca.Function("w", [ctx.layout.finish()], [pe, dpe, drift, row])
    rng = np.random.default_rng(2)
    q = robot.q_home + rng.normal(scale=0.2, size=robot.n)
    dq = rng.normal(scale=0.5, size=robot.n)
    p = np.zeros(ctx.layout.size)
    _fill(ctx, robot, q, dq, p)
    pe, dpe, drift, row = (np.array(v).ravel() for v in fn(p))
    i = robot.frame_index("elbow")
    assert pe.item() == pytest.approx(-(robot.pos[i][1] - 0.5))
    assert dpe.item() == pytest.approx(-(robot.jac[i][1] @ dq))
    assert drift.item() == pytest.approx(-robot.dJdq[i][1])
    np.testing.assert_allclose(row.ravel(), -robot.jac[i][1])


def test_tracking_cost_minimiser_tracks_the_planned_next_state(robot: Robot) -> None:
    """Without binding rows the QP's u makes the predicted (5) velocity equal the planned one."""
    prog = parse("reach [0.4, 0.3, 0.3] speed <= 1 m/s accel <= 10 m/s^2")
    tc = compile_program(prog, robot, CompileOptions(second_stage=False))
    s = tc.slices
    q, dq = robot.q_home.copy(), np.full(robot.n, 0.05)
    robot.update(q, dq)
    i = robot.frame_index("tcp")
    p = tc.qp.p
    p[:] = 0.0
    for name, val in {
        "q": q, "dq": dq, "M": robot.M.ravel(), "h": robot.h,
        "frame_pos": robot.pos.ravel(), "frame_rot": robot.rot.ravel(),
        "frame_jac": robot.jac.ravel(), "frame_dJdq": robot.dJdq.ravel(),
    }.items():  # fmt: skip
        p[s[name]] = val
    J, drift = robot.jac[i], robot.dJdq[i]
    dx = J @ dq
    target_acc = np.array([0.5, -0.3, 0.2, 0.0, 0.1, 0.0])
    Ts = tc.options.Ts
    x = np.r_[robot.pos[i], 0, 0, 0]
    p[s["task_x"]] = x
    p[s["task_dx_ref"]] = dx + Ts * target_acc
    p[s["task_x_ref"]] = x + Ts * dx + 0.5 * Ts**2 * target_acc
    res = tc.qp.solve()
    assert res.status == "optimal"
    np.testing.assert_allclose(J @ res.u + drift, target_acc, atol=1e-3)


@pytest.mark.parametrize(
    "path", sorted((Path(__file__).resolve().parents[2] / "programs").glob("*.task")),
    ids=lambda p: p.name,
)  # fmt: skip
def test_every_example_program_compiles_for_the_bundled_arm(robot: Robot, path: Path) -> None:
    tc = compile_program(parse(path.read_text(encoding="utf-8")), robot)
    assert tc.qp.m > 0


def test_robust_torque_rows_leave_the_reserve_to_the_servos(robot: Robot) -> None:
    """Under `robust` the torque rows (8f, 29) stop at (1 - reserve) τ_max, less the friction
    interval; without it at τ_max. Checked on the rows' bounds the QP is handed."""
    from reactive_dsl.compile.families.joints import TorqueLimits

    ctx = CompileContext(robot=robot, Ts=0.004)
    (block,) = TorqueLimits("t", None, "", True, "").blocks(ctx)
    s = ctx.layout.slices
    fn = ca.Function("t", [ctx.layout.finish()], [block.lb, block.ub])
    p = np.zeros(ctx.layout.size)
    q, dq = robot.q_home.copy(), np.full(robot.n, 0.3)
    _fill(ctx, robot, q, dq, p)
    p[s["tau_f"]] = 0.5
    nominal = [np.array(v).ravel() for v in fn(p)]
    np.testing.assert_allclose(nominal[1], robot.tau_max - 0.5 - robot.h)
    np.testing.assert_allclose(nominal[0], -robot.tau_max - 0.5 - robot.h)
    p[s["torque_reserve"]] = 0.1
    p[s["friction_spread"]] = 0.3
    lo, hi = (np.array(v).ravel() for v in fn(p))
    spread = 0.3 * (robot.friction_coulomb + robot.friction_viscous * 0.3)
    np.testing.assert_allclose(hi, 0.9 * robot.tau_max - 0.5 - spread - robot.h)
    np.testing.assert_allclose(lo, -0.9 * robot.tau_max - 0.5 + spread - robot.h)
    # the compiled case study writes the reserve only when robust
    prog = parse(CASE_STUDY)
    assert compile_program(prog, robot, CompileOptions(jit="off")).errors.torque_reserve == 0.1
    off = CompileOptions(jit="off", robust=False)
    assert compile_program(prog, robot, off).errors.torque_reserve == 0.0
