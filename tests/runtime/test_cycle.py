"""The compiled cycle functions against their independent references.

Kinematics and dynamics against Pinocchio are in ``tests/robot/test_symbolic.py``; here the
whole cycle is checked in closed loop: compiled against CasADi's virtual machine, and the
fused momentum observer against :class:`MomentumObserver` fed through Pinocchio.
"""

from __future__ import annotations

import numpy as np
import pytest

from reactive_dsl.compile import CompileOptions
from reactive_dsl.control import jit
from reactive_dsl.control.observer import MomentumObserver
from reactive_dsl.language import parse
from reactive_dsl.robot import Robot
from reactive_dsl.runtime import Interpreter, Measurements
from reactive_dsl.sim import Push, Scenario, Sim

PROGRAM = "reach [0.4, 0.35, 0.3] compliant wall y >= 0.25 for tcp, elbow"
CYCLES = 500


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.bundled()


def _run(robot: Robot, jit_mode: str, observe: bool = False):
    push = Push(start_s=0.4, duration_s=0.8, body="hand", force_N=(0.0, -30.0, 10.0))
    sim = Sim(scenario=Scenario(name="t", push=[push]))
    ctrl = Interpreter(parse(PROGRAM), robot, CompileOptions(jit=jit_mode))
    obs = MomentumObserver(robot, sim.dt) if observe else None
    meas = sim.reset()
    m = Measurements()
    rows, est, ref = [], [], []
    tau = np.zeros(robot.n)
    for _ in range(CYCLES):
        m.tau = meas.tau
        if obs is not None:  # the reference observer on Pinocchio, fed the same data
            robot.update(meas.q, meas.dq)
            obs.update(meas.dq, tau if meas.tau is None else meas.tau, robot.jac[ctrl.i_tcp])
            ref.append(obs.wrench.copy())
        tare = ctrl.cycle.tare[:3].copy()  # the one this cycle's estimate is taken off
        cmd = ctrl.step(meas.q, meas.dq, m, meas.t)
        rows.append(np.r_[cmd.q_ref, cmd.dq_ref, cmd.tau_ff, ctrl.x_ref])
        est.append(np.r_[ctrl.force_estimate, ctrl.push_force, tare])
        meas = sim.step(cmd.q_ref, cmd.dq_ref, cmd.tau_ff, cmd.gripper)
    return np.array(rows), np.array(est), np.array(ref), ctrl


@pytest.mark.skipif(jit.find_compiler() is None, reason="no C compiler here")
def test_compiled_cycle_runs_like_the_virtual_machine(robot: Robot, tmp_path, monkeypatch):
    monkeypatch.setenv("RTASK_CACHE_DIR", str(tmp_path))
    vm, vm_est, _, c_vm = _run(robot, "off")
    cc, cc_est, _, c_cc = _run(robot, "on")
    assert not c_vm.cycle.compiled and c_cc.cycle.compiled and c_cc.tc.qp.compiled
    # the same closed loop, push included, to rounding (different evaluation order)
    np.testing.assert_allclose(cc, vm, rtol=0, atol=1e-7)
    np.testing.assert_allclose(cc_est, vm_est, rtol=0, atol=1e-6)
    assert np.abs(vm_est[:, 3:6]).max() > 1.0  # the push was felt


def test_fused_observer_matches_the_pinocchio_observer(robot: Robot) -> None:
    _, est, ref, _ = _run(robot, "off", observe=True)
    force, tare = est[:, :3], est[:, 6:9]
    # the estimate is the observer's, less its tare at rest (taken once, in the first 0.1 s)
    np.testing.assert_allclose(force + tare, ref[:, :3], rtol=0, atol=1e-8)
    assert np.all(tare[:5] == 0.0) and np.all(tare[-1] == tare[30:])
    assert np.abs(force[int(0.8 / 0.004)]).max() > 10.0  # during the push
    # the push beyond the deadband, in the push's direction
    during = est[int(0.8 / 0.004), 3:6]
    assert during[1] < -5.0


def test_non_finite_torque_is_a_fault_and_keeps_the_observer(robot: Robot) -> None:
    ctrl = Interpreter(parse(PROGRAM), robot, CompileOptions(jit="off"))
    sim = Sim()
    meas = sim.reset()
    m = Measurements(tau=meas.tau)
    for _ in range(3):
        m.tau = np.zeros(robot.n) if meas.tau is None else meas.tau
        cmd = ctrl.step(meas.q, meas.dq, m, meas.t)
        meas = sim.step(cmd.q_ref, cmd.dq_ref, cmd.tau_ff, cmd.gripper)
    state = ctrl.cycle.obs.copy()
    m.tau = np.full(robot.n, np.nan)
    cmd = ctrl.step(meas.q, meas.dq, m, meas.t)
    assert cmd.status.fault == "measurement_not_finite"
    assert "tau" in cmd.status.message and cmd.status.outcome == "fault"
    assert np.array_equal(ctrl.cycle.obs, state)
    assert np.all(np.isfinite(cmd.tau_ff))


def test_step_leaves_pinocchios_numbers_in_the_robot_and_the_qp(robot: Robot) -> None:
    """The compiled sense function writes what Robot.update computes, where the QP reads it."""
    ctrl = Interpreter(parse(PROGRAM), robot, CompileOptions(jit="off"))
    reference = Robot.bundled()
    rng = np.random.default_rng(9)
    for _ in range(5):
        q = rng.uniform(robot.q_min, robot.q_max)
        dq = rng.uniform(-robot.dq_max, robot.dq_max)
        ctrl.step(q, dq, Measurements(), 0.0)
        reference.update(q, dq)
        p, s = ctrl.p, ctrl.tc.slices
        for name, arr in (("M", reference.M), ("h", reference.h)):
            np.testing.assert_allclose(getattr(robot, name), arr, atol=1e-9)
            np.testing.assert_allclose(p[s[name]], arr.reshape(-1), atol=1e-9)
        for row, _ in ctrl._frames:
            for name in ("pos", "rot", "jac", "dJdq"):
                want = getattr(reference, name)[row]
                np.testing.assert_allclose(getattr(robot, name)[row], want, atol=1e-9)
                block = p[s[f"frame_{name}"]].reshape(getattr(reference, name).shape)
                np.testing.assert_allclose(block[row], want, atol=1e-9, err_msg=name)
        i = ctrl.i_tcp
        np.testing.assert_allclose(ctrl.dx, reference.jac[i] @ dq, atol=1e-9)
        np.testing.assert_allclose(ctrl.x[:3], reference.pos[i], atol=1e-12)


def test_a_plant_off_its_model_does_what_the_qp_says_and_feels_no_phantom_push(robot) -> None:
    """Masses, inertias and friction off the model and a 0.5 kg payload (the `within` errors,
    payload raised): the feed-forward of the observer's residual makes the arm realise the
    QP's accelerations (p99 error measured 1.2 rad/s²; 3.9 when only the TCP push was fed
    forward), and the tare at rest takes the payload's weight out of the force estimate
    (1.8 N before the push; 6.9 N untared, beyond the 6 N push deadband), while a real push
    is still felt whole."""
    from reactive_dsl.runtime.run import RunConfig, run_program
    from reactive_dsl.sim.errors import ErrorSpec

    spec = ErrorSpec(mass_scale=0.1, inertia_scale=0.1, friction_scale=0.3,
                     armature_scale=0.1, payload_kg=0.5)  # fmt: skip
    push = Push(start_s=1.0, duration_s=0.6, body="hand", force_N=(0.0, -30.0, 0.0))
    sim = Sim(errors=spec, seed=3, scenario=Scenario(name="t", push=[push]))
    cfg = RunConfig(perception="truth", seed=3)
    res = run_program(parse("reach [0.45, 0.3, 0.3] compliant"), cfg, robot=robot, sim=sim)
    tr = res.trace
    t = tr["t"]
    realised = (tr["dq_true"][1:] - tr["dq_true"][:-1]) / 0.004
    err = np.abs(realised - tr["u"][:-1])[25:]
    assert np.percentile(err, 99) < 2.0, np.percentile(err, 99)
    f = tr["force_est"]
    assert np.linalg.norm(f[5:25], axis=1).mean() > 3.0  # the payload, before the tare
    assert np.linalg.norm(f[(t > 0.15) & (t < 0.95)], axis=1).max() < 3.0
    during = f[(t > 1.2) & (t < 1.5)].mean(axis=0)
    assert during[1] == pytest.approx(-30.0, abs=3.0) and abs(during[2]) < 2.0
    assert res.summary.outcome == "reached"
