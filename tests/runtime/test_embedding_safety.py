"""The embedding API never returns an unsafe command, whatever ``step()`` is given.

Postcondition of every call (``docs/embedding.md``): ``q_ref``, ``dq_ref`` and ``tau_ff`` are
finite and within the robot's position, velocity and torque limits. Bad measurements and bad
times are faults: a braking command inside the joint invariant set (3), named in the status.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from reactive_dsl.control.invariance import invariant_set_violation_np
from reactive_dsl.language import parse
from reactive_dsl.robot import Robot
from reactive_dsl.runtime import Interpreter, Measurements
from reactive_dsl.runtime.safety import JOINT_LIMIT_TOL_RAD, MAX_CALL_GAP_TS
from reactive_dsl.sim import Sim

PROGRAM = "reach [0.45, 0.3, 0.35] wall y >= 0.2 compliant"
TS = 0.004
FIXTURE_OK = [HealthCheck.function_scoped_fixture]  # the module-scoped controller is reset()


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.bundled()


@pytest.fixture(scope="module")
def ctrl(robot: Robot) -> Interpreter:
    return Interpreter(parse(PROGRAM), robot)


def assert_safe(ctrl: Interpreter) -> None:
    """The postcondition, checked independently of the guard's own check."""
    r, c = ctrl.robot, ctrl.command
    for a in (c.q_ref, c.dq_ref, c.tau_ff):
        assert a.shape == (r.n,) and np.all(np.isfinite(a)), a
    assert np.all(c.q_ref >= r.q_min) and np.all(c.q_ref <= r.q_max), c.q_ref
    assert np.all(np.abs(c.dq_ref) <= r.dq_max), c.dq_ref
    assert np.all(np.abs(c.tau_ff) <= r.tau_max), c.tau_ff


# ---------------------------------------------------------------- property-based
_huge = st.sampled_from([0.0, 1e-3, 1.0, 10.0, 1e3, 1e6, 1e200, 1e308, np.inf, -np.inf, np.nan])


@st.composite
def joint_vectors(draw, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Mostly plausible vectors in ``[lo, hi]``, with some entries replaced by extreme values."""
    n = len(lo)
    frac = draw(st.lists(st.floats(0.0, 1.0), min_size=n, max_size=n))
    v = lo + np.asarray(frac) * (hi - lo)
    for _ in range(draw(st.integers(0, 2))):
        j = draw(st.integers(0, n - 1))
        sign = draw(st.sampled_from([-1.0, 1.0]))
        v[j] = sign * draw(_huge)
    return v


@settings(max_examples=150, deadline=None, suppress_health_check=FIXTURE_OK)
@given(data=st.data())
def test_any_measurement_gives_a_safe_command(ctrl: Interpreter, data) -> None:
    r = ctrl.robot
    ctrl.reset()
    margin = 0.4  # rad: beyond the tolerance of the limits, on both sides
    t = 0.0
    for _ in range(data.draw(st.integers(1, 4))):
        q = data.draw(joint_vectors(r.q_min - margin, r.q_max + margin))
        dq = data.draw(joint_vectors(-3 * r.dq_max, 3 * r.dq_max))
        tau = data.draw(st.one_of(st.none(), joint_vectors(-3 * r.tau_max, 3 * r.tau_max)))
        t += data.draw(st.sampled_from([0.0, TS, 2 * TS, 4 * TS, 10 * TS, -TS, np.nan]))
        cmd = ctrl.step(q, dq, Measurements(tau=tau), t)
        assert_safe(ctrl)
        bad = (
            not np.all(np.isfinite(q))
            or not np.all(np.isfinite(dq))
            or np.any(q > r.q_max + JOINT_LIMIT_TOL_RAD + 1e-9)
            or np.any(q < r.q_min - JOINT_LIMIT_TOL_RAD - 1e-9)
            or np.any(np.abs(dq) > 2 * r.dq_max + 1e-9)
            or (tau is not None and not np.all(np.abs(tau) <= 2 * r.tau_max))
            or not np.isfinite(t)
        )
        if bad:
            assert cmd.status.fault is not None and cmd.status.outcome == "fault"
            assert cmd.status.message


@settings(max_examples=60, deadline=None, suppress_health_check=FIXTURE_OK)
@given(
    shape=st.sampled_from([(), (1,), (6,), (8,), (1, 7), (7, 1), (2, 7)]),
    which=st.sampled_from(["q", "dq", "tau"]),
)
def test_wrong_shapes_are_a_fault_never_broadcast(ctrl: Interpreter, shape, which) -> None:
    r = ctrl.robot
    ctrl.reset()
    args = {"q": r.q_home.copy(), "dq": np.zeros(r.n), "tau": np.zeros(r.n)}
    args[which] = np.zeros(shape)
    cmd = ctrl.step(args["q"], args["dq"], Measurements(tau=args["tau"]), 0.0)
    assert cmd.status.fault == "measurement_shape"
    assert f"measured {which} must have shape (7,)" in cmd.status.message
    assert_safe(ctrl)


def test_other_wrong_types_are_a_fault(ctrl: Interpreter) -> None:
    r = ctrl.robot
    for q in (None, "0 0 0 0 0 0 0", 0.0, [0.0] * 6, {"a": 1}, np.zeros(7, dtype=complex)):
        ctrl.reset()
        cmd = ctrl.step(q, np.zeros(r.n), None, 0.0)
        assert cmd.status.fault == "measurement_shape", q
        assert_safe(ctrl)
    ctrl.reset()  # a list of n numbers is a vector
    cmd = ctrl.step(list(r.q_home), [0.0] * r.n, None, 0.0)
    assert cmd.status.fault is None


# ---------------------------------------------------------------- the cases
def _run_to(ctrl: Interpreter, sim: Sim, cycles: int):
    meas = sim.reset()
    m = Measurements()
    for _ in range(cycles):
        m.tau = meas.tau
        cmd = ctrl.step(meas.q, meas.dq, m, meas.t)
        assert_safe(ctrl)
        meas = sim.step(cmd.q_ref, cmd.dq_ref, cmd.tau_ff, cmd.gripper)
    return meas


def test_huge_velocity_and_torque_measurements(ctrl: Interpreter) -> None:
    r = ctrl.robot
    ctrl.reset()
    cmd = ctrl.step(r.q_home, np.full(r.n, 1e200), Measurements(), 0.0)
    assert cmd.status.fault == "measurement_implausible" and "velocity" in cmd.status.message
    assert_safe(ctrl)
    ctrl.reset()
    cmd = ctrl.step(r.q_home, np.zeros(r.n), Measurements(tau=np.full(r.n, 1e6)), 0.0)
    assert cmd.status.fault == "measurement_implausible" and "torque" in cmd.status.message
    assert_safe(ctrl)


def test_joint_past_its_limit_for_200_cycles_brakes_to_rest(ctrl: Interpreter) -> None:
    r = ctrl.robot
    ctrl.reset()
    meas = _run_to(ctrl, Sim(), 100)  # moving towards the goal
    assert np.abs(ctrl.command.dq_ref).max() > 0.05
    q = meas.q.copy()
    q[3] = r.q_max[3] + 0.3
    speeds = []
    for k in range(200):
        cmd = ctrl.step(q, meas.dq, Measurements(tau=meas.tau), meas.t + k * TS)
        assert_safe(ctrl)
        assert cmd.status.fault == "joint_limit"
        speeds.append(np.abs(cmd.dq_ref).max())
        # the braking command stays inside the joint invariant set of eq. (3)
        viol = invariant_set_violation_np(
            cmd.q_ref, cmd.dq_ref, r.q_min, r.q_max, r.dq_max, r.ddq_max
        )
        assert np.all(viol <= 1e-9)
    assert "`joint4` measured 0.300 rad beyond its upper limit" in cmd.status.message
    assert np.all(np.diff(speeds) <= 1e-12)  # never speeds up
    assert speeds[-1] == 0.0  # at rest


def test_fault_is_latched_until_reset(ctrl: Interpreter) -> None:
    r = ctrl.robot
    ctrl.reset()
    ctrl.step(r.q_home, np.zeros(r.n), None, np.nan)
    cmd = ctrl.step(r.q_home, np.zeros(r.n), None, TS)
    assert cmd.status.fault == "time_not_finite"
    ctrl.reset()
    cmd = ctrl.step(r.q_home, np.zeros(r.n), None, TS)
    assert cmd.status.fault is None and not cmd.status.done


def test_time_going_backwards_and_nan_time(ctrl: Interpreter) -> None:
    r = ctrl.robot
    ctrl.reset()
    ctrl.step(r.q_home, np.zeros(r.n), None, 1.0)
    cmd = ctrl.step(r.q_home, np.zeros(r.n), None, 1.0)  # a repeated time is a normal call
    assert cmd.status.fault is None
    cmd = ctrl.step(r.q_home, np.zeros(r.n), None, 1.0 - TS)
    assert cmd.status.fault == "time_backwards" and "backwards" in cmd.status.message
    assert_safe(ctrl)
    for bad in (np.nan, np.inf, "soon"):
        ctrl.reset()
        cmd = ctrl.step(r.q_home, np.zeros(r.n), None, bad)
        assert cmd.status.fault == "time_not_finite"
        assert_safe(ctrl)


def test_calls_up_to_three_periods_late_run_normally(robot: Robot) -> None:
    """Jitter: 5 % of the calls come 3 periods late (the servos hold the last command).

    Measured: with 10 % the same reach oscillates about the goal and ends in `timeout` (its
    commands still within the limits); with 5 % it is reached.
    """
    ctrl = Interpreter(parse(PROGRAM), robot)
    sim = Sim()
    meas = sim.reset()
    m = Measurements()
    rng = np.random.default_rng(3)
    for _ in range(1200):
        m.tau = meas.tau
        cmd = ctrl.step(meas.q, meas.dq, m, meas.t)
        assert_safe(ctrl)
        if cmd.status.done:
            break
        for _ in range(4 if rng.random() < 0.05 else 1):  # 4 steps: a call 3 Ts late
            meas = sim.step(cmd.q_ref, cmd.dq_ref, cmd.tau_ff, cmd.gripper)
    assert cmd.status.fault is None
    assert cmd.status.late_calls >= 3
    assert cmd.status.outcome == "reached", cmd.status.message


def test_a_call_more_than_four_periods_late_is_a_fault(ctrl: Interpreter) -> None:
    r = ctrl.robot
    ctrl.reset()
    ctrl.step(r.q_home, np.zeros(r.n), None, 0.0)
    cmd = ctrl.step(r.q_home, np.zeros(r.n), None, MAX_CALL_GAP_TS * TS)
    assert cmd.status.fault is None and cmd.status.late_calls == 1
    cmd = ctrl.step(r.q_home, np.zeros(r.n), None, (2 * MAX_CALL_GAP_TS + 0.5) * TS)
    assert cmd.status.fault == "late_call" and "ms since the previous call" in cmd.status.message
    assert_safe(ctrl)


def test_bad_target_estimate_is_a_fault(robot: Robot) -> None:
    ctrl = Interpreter(parse("reach orange"), robot)
    for pos in (np.array([np.nan, 0.0, 0.0]), np.array([1e9, 0.0, 0.0]), np.zeros(2)):
        ctrl.reset()
        m = Measurements(target_position=pos, target_valid=True)
        cmd = ctrl.step(robot.q_home, np.zeros(robot.n), m, 0.0)
        assert cmd.status.fault == "target_measurement", pos
        assert_safe(ctrl)


def test_a_finite_command_beyond_a_limit_is_clipped_and_counted() -> None:
    """A robot whose torque limits are below its gravity torques: tau_ff is clipped."""
    weak = Robot.bundled()
    weak.tau_max[:] = 2.0  # N m; gravity at home needs ~20 N m at the shoulder
    ctrl = Interpreter(parse(PROGRAM), weak)
    for k in range(5):
        cmd = ctrl.step(weak.q_home, np.zeros(weak.n), None, k * TS)
        assert_safe(ctrl)
    assert cmd.status.fault is None
    assert cmd.status.clipped_cycles == 5
    assert np.abs(cmd.tau_ff).max() == pytest.approx(2.0)
