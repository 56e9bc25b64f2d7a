"""The symbolic (CasADi) kinematics and dynamics agree with Pinocchio's own algorithms."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from reactive_dsl.errors import RobotModelError
from reactive_dsl.robot import Robot
from reactive_dsl.robot.symbolic import SymbolicRobot, log3

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _symbolic(model: pin.Model, frame_ids: list[int]) -> ca.Function:
    n = model.nv
    q, dq = ca.SX.sym("q", n), ca.SX.sym("dq", n)
    sr = SymbolicRobot(model, q, dq)
    outs = []
    for fid in frame_ids:
        fe = sr.frame(fid)
        outs += [fe.pos, fe.rot, fe.jac, fe.drift]
    outs += [sr.mass_matrix(), sr.nonlinear_effects(), sr.gravity(), sr.coriolis_transpose_dq()]
    return ca.Function("sym", [q, dq], outs)


def _pinocchio(model: pin.Model, data: pin.Data, q, dq, frame_ids: list[int]) -> list:
    pin.forwardKinematics(model, data, q, dq, np.zeros(model.nv))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    out = []
    for fid in frame_ids:
        oMf = data.oMf[fid]
        out += [
            oMf.translation.copy(),
            oMf.rotation.copy(),
            pin.getFrameJacobian(model, data, fid, LWA).copy(),
            pin.getFrameClassicalAcceleration(model, data, fid, LWA).vector.copy(),
        ]
    M = pin.crba(model, data, q).copy()
    M = np.triu(M) + np.triu(M, 1).T
    h = pin.nonLinearEffects(model, data, q, dq).copy()
    g = pin.computeGeneralizedGravity(model, data, q).copy()
    C = pin.computeCoriolisMatrix(model, data, q, dq).copy()
    return [*out, M, h, g, C.T @ dq]


def _compare(model: pin.Model, frame_ids: list[int], states) -> None:
    fn = _symbolic(model, frame_ids)
    data = model.createData()
    names = [f"{k}[{fid}]" for fid in frame_ids for k in ("pos", "rot", "jac", "drift")]
    names += ["M", "h", "g", "CT dq"]
    for q, dq in states:
        got = [np.array(x) for x in fn(q, dq)]
        want = _pinocchio(model, data, q, dq, frame_ids)
        for name, a, b in zip(names, got, want, strict=True):
            a = a.reshape(b.shape)
            scale = 1.0 + np.abs(b).max()
            assert np.abs(a - b).max() <= 1e-10 * scale, f"{name} at q={q.round(3)}"


def test_bundled_arm_matches_pinocchio_on_random_states() -> None:
    robot = Robot.bundled()
    rng = np.random.default_rng(7)
    states = [
        (rng.uniform(robot.q_min, robot.q_max), rng.uniform(-robot.dq_max, robot.dq_max))
        for _ in range(40)
    ]
    _compare(robot.model, [robot._fids[k] for k in range(len(robot.frames))], states)


def _tree_model() -> tuple[pin.Model, list[int]]:
    """A branched tree of unaligned revolute, prismatic and axis joints, with armature."""
    rng = np.random.default_rng(11)
    model = pin.Model()

    def place() -> pin.SE3:
        return pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3) * 0.3)

    def joint(parent: int, jm, name: str) -> int:
        j = model.addJoint(parent, jm, place(), name)
        model.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
        return j

    axis = rng.normal(size=3)
    j1 = joint(0, pin.JointModelRevoluteUnaligned(axis / np.linalg.norm(axis)), "j1")
    j2 = joint(j1, pin.JointModelPY(), "j2")
    axis = rng.normal(size=3)
    j3 = joint(j2, pin.JointModelPrismaticUnaligned(axis / np.linalg.norm(axis)), "j3")
    j4 = joint(j1, pin.JointModelRX(), "j4")  # a second branch from j1
    j5 = joint(j4, pin.JointModelRY(), "j5")
    model.armature = rng.uniform(0.0, 0.2, model.nv)
    fids = []
    for j in (j3, j5, j1):
        fids.append(model.addFrame(pin.Frame(f"f{j}", j, 0, place(), pin.FrameType.OP_FRAME)))
    return model, fids


def test_branched_tree_with_prismatic_and_unaligned_joints() -> None:
    model, fids = _tree_model()
    rng = np.random.default_rng(5)
    states = [(rng.uniform(-2, 2, model.nq), rng.uniform(-3, 3, model.nv)) for _ in range(30)]
    _compare(model, fids, states)


def test_unsupported_joint_is_named() -> None:
    model = pin.Model()
    j = model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    model.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
    with pytest.raises(RobotModelError, match="ball"):
        SymbolicRobot(model, ca.SX.sym("q", model.nv), ca.SX.sym("dq", model.nv))


@pytest.mark.parametrize("regime", ["generic", "small", "near_pi", "pi"])
def test_log3_inverts_exp3(regime: str) -> None:
    R = ca.SX.sym("R", 3, 3)
    fn = ca.Function("log3", [R], [log3(R)])
    rng = np.random.default_rng({"generic": 0, "small": 1, "near_pi": 2, "pi": 3}[regime])
    for _ in range(500):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = {
            "generic": rng.uniform(0.0, np.pi - 1e-2),
            "small": rng.uniform(0.0, 1e-4),
            "near_pi": np.pi - rng.uniform(0.0, 2e-3),
            "pi": np.pi,
        }[regime]
        Rm = pin.exp3(axis * angle)
        r = np.array(fn(Rm)).ravel()
        assert np.linalg.norm(r) <= np.pi + 1e-9
        assert np.abs(pin.exp3(r) - Rm).max() < 1e-7, (axis, angle, r)
        if regime in ("generic", "small"):
            assert np.abs(r - pin.log3(Rm)).max() < 1e-9
