"""The embedding API: ``Interpreter(program, robot).step(q, dq, measurements, t) -> Command``.

One call is one cycle of Algorithm 1: kinematics and dynamics (Pinocchio), Ruckig re-planned
from the *measured* task state, the QP (8) with the second stage (12), integration of the double
integrator (1) into the references sent to the axis controllers. The simulator is only one
client of this class; a real arm calls ``step`` from its own 250 Hz loop.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from reactive_dsl.compile import CompileOptions, TaskController, compile_program
from reactive_dsl.compile.compiler import ANGULAR_ACCEL_RAD_S2, ANGULAR_SPEED_RAD_S
from reactive_dsl.control.otg import TaskOTG
from reactive_dsl.display import constraint_name, length
from reactive_dsl.errors import TaskRuntimeError
from reactive_dsl.language.defaults import APPROACH_HEIGHT_M
from reactive_dsl.robot.plant import TCP
from reactive_dsl.runtime.cycle import TASK_DIM, CycleFunctions
from reactive_dsl.runtime.safety import LATE_CALL_TS, SafetyGuard, as_vector, time_fault

LIFT_HEIGHT_M = 0.06  # `grasp` lifts the object by this much
GRIPPER_CLOSE_S = 0.6  # time given to the gripper to close before lifting
SETTLE_SPEED_M_S = 0.01  # the TCP counts as arrived below this speed (and within tolerance)
STALL_S = 1.5  # no progress for this long, away from the goal: the task is infeasible
#: `grasp` phases after the pre-grasp pose: the object is too close to the camera to be kept in
#: view or re-measured; the last estimate is used and `keep_visible` rows are off.
BLIND_PHASES = ("approach", "close", "lift")
#: How fast the plane over the target (compile/families/support.py) may rise, m/s: it follows
#: the target's estimated height; a tracked object lifted faster is followed at this rate.
TARGET_PLANE_RISE_M_S = 0.05
# Ruckig plans with 90 % of the task acceleration bound (8h), so the QP keeps some authority to
# correct the small tracking errors it re-plans from, and with a jerk bound of 100 x the
# acceleration bound (full acceleration within 10 ms). A jerk bound of 10 x made the
# time-optimal plan re-planned from the measured state overshoot and circle the goal: a
# velocity 1 % off the plan puts the state beyond the jerk-limited braking curve each cycle.
OTG_ACCEL_SHARE = 0.9
OTG_JERK_PER_ACCEL = 100.0
#: Weight λ of the joint-velocity damping the hold after the outcome adds to cost (10)
#: (``TaskTracking``'s ``hold_damping``). Holding the stop point alone near a stretched,
#: limit-bound pose kept the arm moving: with a joint pinned at its limit, stage 1 made the
#: braking plan's small TCP accelerations out of accelerations of up to 15 rad/s² in the other
#: joints, and stage 2 cannot remove them (it keeps ``J u = J u⁰``): 0.20 rad/s residual 0.1 s
#: after the outcome. Damped, the poorly conditioned directions brake instead: 0.002 rad/s
#: with λ = 0.001, 0.01 or 1 alike (TCP drift from the stop point ≤ 0.2 mm).
#: It acts only while the TCP is within the program's tolerance of the stop point and no push
#: is felt: damping a compliant arm's return from a push stalled it 83 mm short (the
#: admittance's anti-windup follows the damped velocity).
HOLD_DAMPING = 0.01

_perf = time.perf_counter_ns


@dataclass
class Measurements:
    """What the robot and its sensors report besides joint positions and velocities.

    Attributes:
        tau: motor torques actually applied (n,), N m; drives the force observer.
        target_position: the target's estimated world position (3,), m (perception).
        target_velocity: its estimated velocity (3,), m/s.
        target_valid: an estimate exists.
        target_lost: the target has not been seen for longer than the grace period.
        gripper: gripper opening, m, if known.
        target_source: what the estimates come from: ``"camera"`` (a detector on images) or
            ``"truth"`` (the true projection, as in simulation tests); it words the outcome
            when the target is lost (in truth mode no camera can fail to detect it).
    """

    tau: np.ndarray | None = None
    target_position: np.ndarray | None = None
    target_velocity: np.ndarray | None = None
    target_valid: bool = False
    target_lost: bool = False
    gripper: float | None = None
    target_source: str = "camera"


@dataclass
class Status:
    """Where the task is: ``phase`` while running; ``outcome`` (DESIGN.md) once ``done``.

    Attributes:
        fault: Why the command is a braking command (a code of
            :data:`~reactive_dsl.runtime.safety.FAULTS`; ``outcome`` is then ``"fault"`` and
            ``message`` says what was wrong), or None. Latched until ``reset()``.
        late_calls: Calls more than 1.5 periods after the previous one (tolerated up to 4.5).
        clipped_cycles: Cycles whose finite command was clipped into the robot's limits.
    """

    phase: str = "start"
    done: bool = False
    outcome: str | None = None
    message: str = ""
    fault: str | None = None
    late_calls: int = 0
    clipped_cycles: int = 0


@dataclass
class Command:
    """References for the axis controllers; overwritten in place by the next ``step``.

    Attributes:
        q_ref: joint positions for the next cycle (n,), rad (eq. (1)).
        dq_ref: joint velocities for the next cycle (n,), rad/s.
        tau_ff: feed-forward torque ``B u + h + tau_f - r`` (friction less the observer's
            residual, see :mod:`~reactive_dsl.runtime.cycle`) (n,), N m.
        gripper: 0 open, 1 closed.
    """

    q_ref: np.ndarray
    dq_ref: np.ndarray
    tau_ff: np.ndarray
    gripper: float = 0.0
    status: Status = field(default_factory=Status)


class Interpreter:
    """Runs one compiled program against a robot, one cycle per :meth:`step`.

    Args:
        program: a typed :class:`~reactive_dsl.language.Program`.
        robot: a :class:`~reactive_dsl.robot.Robot` (the controller's model).
        options: compile options (backend, robust override, Ts).
        controller: an already compiled controller for this program and robot (skips
            compilation; lets several runs share one QP build).
    """

    def __init__(
        self,
        program,
        robot,
        options: CompileOptions | None = None,
        controller: TaskController | None = None,
    ) -> None:
        self.robot = robot
        self.tc = controller or compile_program(program, robot, options)
        self.program = program
        tc = self.tc
        self.Ts = tc.options.Ts
        n = robot.n
        self.n = n
        ins = program.instruction
        self.action = ins.action
        target = ins.target
        self._point_target = np.asarray(target.xyz, dtype=float) if hasattr(target, "xyz") else None
        self.target_name = getattr(target, "name", None)
        self.i_tcp = robot.frame_index(TCP)  # the role; robot.frame_names has the file's name
        used = {TCP}
        for fam in self.tc.families:
            used.update(fam.frames())
        self._frames = robot.frame_selection(sorted(used))
        self.otg = TaskOTG(
            TASK_DIM,
            self.Ts,
            np.r_[np.full(3, tc.speed), np.full(3, ANGULAR_SPEED_RAD_S)],
            OTG_ACCEL_SHARE * np.r_[np.full(3, tc.accel), np.full(3, ANGULAR_ACCEL_RAD_S2)],
            OTG_JERK_PER_ACCEL * np.r_[np.full(3, tc.accel), np.full(3, ANGULAR_ACCEL_RAD_S2)],
        )
        self._v_lin = tc.speed
        self._v_max = [tc.speed] * 3 + [ANGULAR_SPEED_RAD_S] * 3  # Ruckig's, set per cycle
        self.p = tc.qp.p
        self._s = tc.slices
        self._write_constants()
        self.command = Command(np.zeros(n), np.zeros(n), np.zeros(n))
        self.status = self.command.status
        cmd_arrays = (self.command.q_ref, self.command.dq_ref, self.command.tau_ff)
        #: Measurement checks, the command's postcondition and the braking command.
        self.guard = SafetyGuard(robot, self.Ts, cmd_arrays)
        self._t_prev: float | None = None
        self._commanded = False  # a command has been written since the last reset
        #: Kinematics, dynamics, observer, admittance and eq. (1) as compiled functions.
        self.cycle = cy = CycleFunctions(
            robot,
            self._frames,
            self.i_tcp,
            self.Ts,
            self.p,
            tc.slices,
            (self.otg.x_next, self.otg.dx_next),
            tc.qp.result.u,
            cmd_arrays,
            tc.compliance,
            tc.options.jit,
        )
        # the cycle's arrays under their names in the paper (views, updated in place)
        self.x, self.dx, self.ddx = cy.x, cy.dx, cy.ddx
        self.x_ref, self.dx_ref = cy.x_ref, cy.dx_ref
        self.R_goal = cy.R_goal
        cy.warm_up()  # the first call of each function costs ~10x a later one
        tc.qp.warm_up()
        #: The QP's joint accelerations of the last step (n,), rad/s².
        self.u = tc.qp.result.u
        #: Estimated external force at the TCP (3,), N (the momentum observer, no sensor).
        self.force_estimate: np.ndarray = cy.wrench[:3]
        #: The estimated TCP force beyond the deadband (3,), N: what the arm treats as a push.
        self.push_force = cy.push
        self.goal = np.zeros(TASK_DIM)
        #: Last step's wall times (ns): kinematics (the sense function), otg (Ruckig),
        #: qp_data, stage1, stage2, total; total minus the others is the rest (goal logic,
        #: admittance, output stage, glue).
        self.timings = np.zeros(6)
        self.last_result = None
        self.goal_position = np.zeros(3)
        self._stop_at = np.zeros(3)
        self._stop_set = False
        self._started = False
        self._t0 = 0.0
        self._phase_t = 0.0
        self._best_err = np.inf
        self._best_t = 0.0
        # the target's world position; the QP's own parameter when rows read it
        self._has_target_rows = "target_pos" in tc.slices
        self._object_pos = np.zeros(3)
        if self._has_target_rows:
            self._object_pos = self.p[tc.slices["target_pos"]]
            self._target_vel = self.p[tc.slices["target_vel"]]
            self._target_valid = self.p[tc.slices["target_valid"]]
        self._have_object = False
        self._gripper = 0.0
        self._ended_blind = False  # the outcome was decided in a blind phase
        # the plane over a scene-object target while the hand approaches it from above
        # (compile/families/support.py): [on, height], written by _place_over_target
        over = tc.over_target
        self._over = self.p[tc.slices["over_target"]] if over is not None else None
        if over is not None:
            self._hand_pts = np.array(over.points or ((0.0, 0.0, 0.0),), dtype=float)
        self._goal_low = 0.0  # z of the lowest hand point at the goal, less the TCP's
        # what reset() restores: the target as written and the parameters as built
        self._point_target0 = None if self._point_target is None else self._point_target.copy()
        self._p0 = self.p.copy()
        self._hold = self.p[tc.slices["hold_damping"]] if "hold_damping" in tc.slices else None

    # ------------------------------------------------------------------ set-up
    def _write_constants(self) -> None:
        e = self.tc.errors
        s, p = self._s, self.p
        if "robust_wall" in s:
            p[s["robust_wall"]] = (e.wall_m, e.wall_m_s, e.wall_m, e.wall_m_s, e.wall_m_s2)
        if "robust_feature" in s:
            f = e.feature_px, e.feature_px_s
            p[s["robust_feature"]] = (*f, *f, e.feature_px_s2)
        if "friction_spread" in s:
            p[s["friction_spread"]] = e.friction_spread
        if "torque_reserve" in s:
            p[s["torque_reserve"]] = e.torque_reserve

    def reset(self) -> None:
        """Forget the run so far (start pose, phase, filters, target estimate, the QP's
        parameters and last result); the compiled QP and functions are kept, so the next
        :meth:`step` behaves as the first step of a new Interpreter would."""
        self._started = False
        self._stop_set = False
        self.status.phase, self.status.done, self.status.outcome = "start", False, None
        self.status.message = ""
        self.status.fault = None
        self.status.late_calls = self.status.clipped_cycles = 0
        self._t_prev = None
        self._commanded = False
        self.ddx[:] = 0.0
        self._have_object = False
        self._gripper = 0.0
        self._ended_blind = False
        if self._point_target is not None:
            self._point_target[:] = self._point_target0
        self.p[:] = self._p0
        for a in (self.goal, self.goal_position, self._stop_at, self.timings):
            a[:] = 0.0
        self.last_result = None
        self.tc.qp.reset()
        self.otg.reset()
        if self._hold is not None:
            self._hold[0] = 0.0
        self.cycle.reset()

    def _set_goal_orientation(self, R: np.ndarray) -> None:
        """Orientation the task converges to, from the TCP's start orientation ``R``.

        A point target keeps the start orientation. A scene object is approached from above,
        as a grasp needs: the TCP's approach axis (z) points straight down and its x axis is
        the start x axis made horizontal (no yaw change), so the eye-in-hand camera looks down
        at the object at the goal.
        """
        if self._point_target is not None:
            self.R_goal[:] = R
            return
        # z = (0, 0, -1); x = the start x axis without its z part; y = z × x (plain floats:
        # np.cross costs ~20 µs a call, and this runs inside the first cycle)
        x0, x1 = float(R[0, 0]), float(R[1, 0])
        if math.hypot(x0, x1) < 1e-6:  # start x axis vertical: use y × z of the start y axis
            x0, x1 = -float(R[1, 1]), float(R[0, 1])
        norm = math.hypot(x0, x1)
        x0, x1 = x0 / norm, x1 / norm
        self.R_goal[:] = ((x0, x1, 0.0), (x1, -x0, 0.0), (0.0, 0.0, -1.0))
        if self._over is not None:
            self._goal_low = float(np.min(self._hand_pts @ self.R_goal[2]))

    def set_target(self, position: np.ndarray) -> None:
        """Move a point target (``reach [x, y, z]``) while running; the next cycle re-plans.

        For a scene-object target the position comes from ``Measurements`` instead.

        Raises:
            TaskRuntimeError: The program's target is a scene object, or ``position`` is not
                three finite numbers.
        """
        if self._point_target is None:
            raise TaskRuntimeError("the target is a scene object: its position is perceived")
        pos = np.asarray(position, dtype=float)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise TaskRuntimeError(f"a target position is 3 finite numbers, got {position!r}")
        self._point_target[:] = pos
        self._best_err, self._best_t = np.inf, self._best_t

    # ------------------------------------------------------------------ goal logic
    def _update_target(self, m: Measurements | None) -> bool:
        """Refresh the target's world position; False if it is not known."""
        if self._point_target is not None:
            self._object_pos[:] = self._point_target
            self._have_object = True
            return True
        if m is not None and m.target_valid and m.target_position is not None:
            # once grasped the object moves with the hand: keep the last pre-grasp estimate
            if self.status.phase not in BLIND_PHASES:
                self._object_pos[:] = m.target_position
            self._have_object = True
        return self._have_object

    def _goal_for_phase(self) -> None:
        g = self.goal_position
        g[:] = self._object_pos
        phase = self.status.phase
        if self._point_target is not None and self.action != "grasp":
            return
        if phase in ("reach", "pregrasp", "track"):
            g[2] += APPROACH_HEIGHT_M
        elif phase == "lift":
            g[2] += LIFT_HEIGHT_M

    def _finish(self, outcome: str, message: str) -> None:
        st = self.status
        st.done, st.outcome, st.message = True, outcome, message
        self._ended_blind = st.phase in BLIND_PHASES
        st.phase = "done"

    def _advance(self, t: float, err: float, speed: float, m: Measurements | None) -> None:
        st = self.status
        tc = self.tc
        elapsed = t - self._t0
        lost = m is not None and m.target_lost and self._point_target is None
        if lost and st.phase not in BLIND_PHASES:
            self._finish("lost_target", self._lost_message(m, seen=True))
            return
        arrived = err <= tc.tolerance and speed <= SETTLE_SPEED_M_S
        if st.phase == "track":
            if elapsed >= tc.timeout:
                self._finish("timeout", f"tracked `{self.target_name}` for {tc.timeout:g} s")
            return
        if elapsed >= tc.timeout:
            self._finish("timeout", f"not done after {tc.timeout:g} s ({self._limiting()})")
            return
        if arrived:
            if st.phase == "reach":
                self._finish("reached", f"within {length(err)} of the goal")
                return
            if st.phase == "pregrasp":
                self._set_phase("approach", t)
            elif st.phase == "approach":
                self._gripper = 1.0
                self._set_phase("close", t)
        if st.phase == "close" and t - self._phase_t >= GRIPPER_CLOSE_S:
            self._set_phase("lift", t)
            return  # `arrived` was measured against the closing pose, not the lifted one
        if st.phase == "lift" and arrived:
            self._finish("grasped", "gripper closed and object lifted")
            return
        # stall: no progress towards the goal for STALL_S
        if err < self._best_err - 1e-3:
            self._best_err, self._best_t = err, t
        elif self._pushed():
            self._best_t = t  # a push holding the arm back is not a stall
        elif t - self._best_t > STALL_S and st.phase != "close" and not arrived:
            self._finish("infeasible", f"stopped {length(err, 0)} short: {self._limiting()}")

    def _lost_message(self, m: Measurements, seen: bool) -> str:
        name = f"`{self.target_name}`"
        if m.target_source == "truth":
            # the true projection left the image (or never entered it): a motion's result
            where = "left the image" if seen else "was never inside the image"
            return f"{name} {where} (truth perception: its true projection, for the grace period)"
        return f"{name} was lost by the camera" if seen else f"{name} was never seen by the camera"

    def _pushed(self) -> bool:
        f = self.push_force
        return f[0] != 0.0 or f[1] != 0.0 or f[2] != 0.0

    def _set_phase(self, phase: str, t: float) -> None:
        self.status.phase = phase
        self._phase_t = t
        self._best_err, self._best_t = np.inf, t

    def _limiting(self) -> str:
        """Which limit holds the arm back, in the user's words."""
        r = self.robot
        q = self.cycle.q
        names = []
        tol = 0.02
        for i in range(self.n):
            if q[i] >= r.q_max[i] - tol:
                names.append(f"joint `{r.joint_names[i]}` at its upper limit")
            elif q[i] <= r.q_min[i] + tol:
                names.append(f"joint `{r.joint_names[i]}` at its lower limit")
        res = self.last_result
        if res is not None:
            for rb in res.relaxed:
                frames = rb.tag.frames() if hasattr(rb.tag, "frames") else ()
                names.append(f"`{constraint_name(rb.name, frames)}` relaxed")
        for w in self.tc.walls:
            pos = r.pos[r.frame_index(w.body)]
            margin = w.sign * (pos["xyz".index(w.axis)] - w.value)
            if margin < 0.01:
                names.append(f"`{w.name}` ({length(margin)})")
        return ", ".join(names) if names else "no limit active; the goal may be out of reach"

    # ------------------------------------------------------------------ the cycle
    def step(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        measurements: Measurements | None = None,
        t: float = 0.0,
    ) -> Command:
        """One control cycle (Algorithm 1). Returns the command (overwritten next call).

        Never raises on bad input and never returns an unsafe command (``docs/embedding.md``):
        ``q_ref``, ``dq_ref`` and ``tau_ff`` are finite and within the robot's limits every
        cycle. Measurements of the wrong shape, non-finite or implausible ones (a joint more
        than 0.05 rad past a limit, a velocity beyond 2 x its limit, a torque beyond 2 x its
        limit), a non-finite or decreasing ``t``, or a call more than 4.5 periods after the
        previous one are a *fault*: the command is a braking command inside the joint
        invariant set (3), ``status.outcome`` is ``"fault"``, ``status.fault`` names it, and
        every later call brakes until :meth:`reset`. A call up to 3 periods late runs normally
        (counted in ``status.late_calls``); a repeated ``t`` is a normal call.

        Args:
            q: measured joint positions (n,), rad.
            dq: measured joint velocities (n,), rad/s.
            measurements: motor torques and the target estimate, when available.
            t: time of the measurement, s.
        """
        t_start = _perf()
        cy = self.cycle
        st = self.status
        n = self.n
        qv, dqv = as_vector(q, n), as_vector(dq, n)
        tau = measurements.tau if measurements is not None else None
        tauv = None if tau is None else as_vector(tau, n)
        if qv is None or dqv is None or (tau is not None and tauv is None):
            nm, a = ("q", q) if qv is None else ("dq", dq) if dqv is None else ("tau", tau)
            shape = getattr(a, "shape", None)
            got = f"shape {tuple(shape)}" if shape is not None else f"a {type(a).__name__}"
            return self._fault(
                "measurement_shape", f"measured {nm} must have shape ({n},), got {got}", qv, dqv
            )
        if st.fault is not None:  # latched: keep braking
            return self._fault(st.fault, st.message, qv, dqv)
        tf = time_fault(t, self._t_prev, self.Ts)
        if tf is not None:
            return self._fault(*tf, qv, dqv)
        t = float(t)
        if self._t_prev is not None and t - self._t_prev > LATE_CALL_TS * self.Ts:
            st.late_calls += 1
        if measurements is not None and measurements.target_valid:
            why = self.guard.target_fault(
                measurements.target_position, measurements.target_velocity
            )
            if why is not None:
                return self._fault("target_measurement", why, qv, dqv)
        cy.q[:] = qv
        cy.dq[:] = dqv
        if tauv is not None:
            cy.tau[:] = tauv
        if not cy.sense(tauv is not None):
            code, message = self.guard.diagnose(qv, dqv, tauv)
            return self._fault(code, message, qv, dqv)
        self._t_prev = t
        r = self.robot
        i = self.i_tcp
        pos = r.pos[i]
        if not self._started:
            self._started = True
            self._t0 = self._best_t = self._phase_t = t
            self._best_err = np.inf
            self._set_goal_orientation(r.rot[i])
            cy.sense(tauv is not None)  # the task's rotation is relative to the goal orientation
            st.phase = {"reach": "reach", "grasp": "pregrasp", "track": "track"}[self.action]
        cy.commit()
        t_kin = _perf()
        have_target = self._update_target(measurements)
        goal = self.goal
        if st.done:
            pass  # goal_position keeps the last phase's goal (for the final error)
        elif not have_target:
            # nothing to go to yet: hold still inside the invariant set
            goal[:3] = pos
        else:
            self._goal_for_phase()
            goal[:3] = self.goal_position
        if not st.done and have_target:
            err = math.dist(pos, self.goal_position)
            v = self.dx
            self._advance(t, err, math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]), measurements)
            if not st.done:
                self._goal_for_phase()
                goal[:3] = self.goal_position
        elif not st.done and measurements is not None and measurements.target_lost:
            # never seen within the grace period: say so rather than invent a position
            self._finish("lost_target", self._lost_message(measurements, seen=False))
        if st.done:
            # stop where the outcome was decided: the planner brakes to standstill there
            if not self._stop_set:
                # hold the pose the outcome found (position and orientation): an orientation
                # goal the arm could not reach kept the QP pushing into the null space
                self._stop_set = True
                self._stop_at[:] = pos
                self.R_goal[:] = r.rot[i]
                self.x[3:] = 0.0  # the rotation relative to the new goal orientation
            goal[:3] = self._stop_at
            if self._hold is not None:
                still = math.dist(pos, self._stop_at) <= self.tc.tolerance and not self._pushed()
                self._hold[0] = HOLD_DAMPING if still else 0.0
        # Ruckig from the measured state and the acceleration last commanded
        self._scale_speed()
        t_plan = _perf()
        self.otg.update(self.x, self.dx, self.ddx, goal)
        t_otg = _perf()
        cy.reference()  # x_ref, dx_ref (with the admittance's shift when compliant)
        if self._has_target_rows:
            vel = measurements.target_velocity if measurements is not None else None
            tv = self._target_vel
            if vel is not None and self._point_target is None:
                tv[:] = vel
            else:
                tv[:] = 0.0
            # keep_visible holds until the pre-grasp pose: from there the camera is too close
            # to the object to keep it inside the image, and the last approach is blind; an
            # outcome decided there (held, or stalled on the way down) stays blind
            blind = st.phase in BLIND_PHASES or self._gripper > 0.0 or self._ended_blind
            self._target_valid[0] = 1.0 if have_target and not blind else 0.0
        if self._over is not None:
            self._place_over_target()
        res = self.tc.qp.solve()
        self.last_result = res
        # eq. (1): references one cycle ahead, the feed-forward torque, the task acceleration
        # commanded (for the next re-plan), the predicted task velocity (5), the anti-windup
        cy.output()
        cmd = self.command
        cmd.gripper = self._gripper
        post = cy.out_check
        if not math.isfinite(post[0]):
            return self._fault(
                "command_not_finite",
                f"the controller computed a non-finite command in phase `{st.phase}`",
                qv,
                dqv,
            )
        if post[1] > 0.0:  # finite, a rounding error or a torque past a limit: clip it
            self.guard.clip()
            st.clipped_cycles += 1
        self._commanded = True
        t_end = _perf()
        tm = self.timings
        tm[0] = t_kin - t_start
        tm[1] = t_otg - t_plan
        tm[2] = res.t_data_ns
        tm[3] = res.t_stage1_ns
        tm[4] = res.t_stage2_ns
        tm[5] = t_end - t_start
        return cmd

    def _place_over_target(self) -> None:
        """The plane over the target this cycle (the ``over_target`` row's ``[on, height]``).

        On in the phases whose goal is above the target (not the blind descent of a grasp),
        from the first cycle in which the hand's lowest point is above it: the target's top
        plus the clearance, but below the hand's lowest point at the goal (a goal the row
        forbade could not be reached). It rises at most :data:`TARGET_PLANE_RISE_M_S` (a noisy
        estimate must not jump it into the hand) and falls at once; after the outcome it
        stays as it was.
        """
        row = self.tc.over_target
        over = self._over
        phase = self.status.phase
        if phase == "done":
            return
        if phase in BLIND_PHASES or not self._have_object:
            over[0] = 0.0
            return
        clear = row.target_clearance
        level = min(
            self._object_pos[2] + row.target_top + clear,
            self.goal_position[2] + self._goal_low - clear,
        )
        if over[0] < 0.5:
            rot = self.robot.rot[self.i_tcp]
            low = self.robot.pos[self.i_tcp][2] + float(np.min(self._hand_pts @ rot[2]))
            if low < level:
                return
            over[0] = 1.0
        else:
            level = min(level, over[1] + TARGET_PLANE_RISE_M_S * self.Ts)
        over[1] = level

    def _fault(self, code: str, message: str, q, dq) -> Command:
        """Latch fault ``code`` and return the braking command (``runtime/safety.py``)."""
        t0 = _perf()
        st = self.status
        if st.fault is None:
            st.fault = code
            self._finish("fault", message)
        g = self.guard
        if g.usable_state(q, dq):  # q, dq: validated (n,) arrays or None
            g.brake(q, dq)
        elif self._commanded:
            g.brake(None, None)  # from the last command
        else:  # no command yet and no usable state: from home, at rest
            g.brake(g.q_home, np.zeros(self.n))
        self._commanded = True
        self.command.gripper = self._gripper
        self.timings[:] = 0.0
        self.timings[5] = _perf() - t0
        return self.command

    def _scale_speed(self) -> None:
        """Ruckig's per-axis speed bounds and synchronisation for this cycle.

        Normally: phase-synchronised axes with speed bounds along the remaining displacement,
        so the TCP moves on a straight line and its *speed* (not each axis) respects
        ``speed <=``. While a push is felt (:attr:`push_force` non-zero): each axis planned
        alone with the full bound per axis, as the QP's rows (8g) bound it; a synchronised
        plan would slow, or even send away, the axes the push does not act on to match the
        pushed one (measured against a wall).
        """
        v_lin = self._v_lin
        pushed = self._pushed()
        self.otg.set_synchronized(not pushed)
        g, x = self.goal, self.x
        d0, d1, d2 = g[0] - x[0], g[1] - x[1], g[2] - x[2]
        norm = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        v = self._v_max
        if not pushed and norm > 1e-4:
            k, floor = v_lin / norm, 0.05 * v_lin
            v[0], v[1], v[2] = (
                max(abs(d0) * k, floor),
                max(abs(d1) * k, floor),
                max(abs(d2) * k, floor),
            )
        else:
            v[0] = v[1] = v[2] = v_lin
        self.otg.set_velocity_limits_unchecked(v)
