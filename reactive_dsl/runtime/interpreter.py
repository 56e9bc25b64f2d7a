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

import casadi as ca
import numpy as np
import pinocchio as pin

from reactive_dsl.compile import CompileOptions, TaskController, compile_program
from reactive_dsl.compile.compiler import ANGULAR_ACCEL_RAD_S2, ANGULAR_SPEED_RAD_S
from reactive_dsl.control.observer import MomentumObserver
from reactive_dsl.control.otg import TaskOTG
from reactive_dsl.errors import TaskRuntimeError
from reactive_dsl.language.defaults import APPROACH_HEIGHT_M
from reactive_dsl.runtime.compliance import FORCE_DEADBAND_N, Compliance, push_force

LIFT_HEIGHT_M = 0.06  # `grasp` lifts the object by this much
GRIPPER_CLOSE_S = 0.6  # time given to the gripper to close before lifting
SETTLE_SPEED_M_S = 0.01  # the TCP counts as arrived below this speed (and within tolerance)
STALL_S = 1.5  # no progress for this long, away from the goal: the task is infeasible
TASK_DIM = 6
#: `grasp` phases after the pre-grasp pose: the object is too close to the camera to be kept in
#: view or re-measured; the last estimate is used and `keep_visible` rows are off.
BLIND_PHASES = ("approach", "close", "lift")
# Ruckig plans with 90 % of the task acceleration bound (8h), so the QP keeps some authority to
# correct the small tracking errors it re-plans from, and with a jerk bound of 100 x the
# acceleration bound (full acceleration within 10 ms). A jerk bound of 10 x made the
# time-optimal plan re-planned from the measured state overshoot and circle the goal: a
# velocity 1 % off the plan puts the state beyond the jerk-limited braking curve each cycle.
OTG_ACCEL_SHARE = 0.9
OTG_JERK_PER_ACCEL = 100.0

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
    """

    tau: np.ndarray | None = None
    target_position: np.ndarray | None = None
    target_velocity: np.ndarray | None = None
    target_valid: bool = False
    target_lost: bool = False
    gripper: float | None = None


@dataclass
class Status:
    """Where the task is: ``phase`` while running; ``outcome`` (DESIGN.md) once ``done``."""

    phase: str = "start"
    done: bool = False
    outcome: str | None = None
    message: str = ""


@dataclass
class Command:
    """References for the axis controllers; overwritten in place by the next ``step``.

    Attributes:
        q_ref: joint positions for the next cycle (n,), rad (eq. (1)).
        dq_ref: joint velocities for the next cycle (n,), rad/s.
        tau_ff: feed-forward torque ``B u + h + tau_f`` (n,), N m.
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
        self.i_tcp = robot.frame_index("tcp")
        used = {"tcp"}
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
        self._v_max = np.r_[np.full(3, tc.speed), np.full(3, ANGULAR_SPEED_RAD_S)]
        self.p = tc.qp.p
        s = tc.slices
        self._s = s
        self._write_constants()
        # preallocated per-cycle state
        self.x = np.zeros(TASK_DIM)
        self.dx = np.zeros(TASK_DIM)
        self.ddx = np.zeros(TASK_DIM)
        self.goal = np.zeros(TASK_DIM)
        self.x_ref = np.zeros(TASK_DIM)
        self.dx_ref = np.zeros(TASK_DIM)
        self.u = np.zeros(n)
        self.R_goal = np.eye(3)
        self._Rtmp = np.eye(3)
        self.command = Command(np.zeros(n), np.zeros(n), np.zeros(n))
        self.status = self.command.status
        #: Last step's wall times (ns): kinematics (Pinocchio), otg (Ruckig), qp_data, stage1,
        #: stage2, total; total minus the others is the rest (observer, admittance, glue).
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
        self._object_pos = np.zeros(3)
        self._have_object = False
        self._gripper = 0.0
        self._compliance = None
        self._dx_next = np.zeros(TASK_DIM)
        self._e3 = np.zeros(3)
        self._fric = np.zeros(n)
        self._tau_comp = np.zeros(n)
        #: The estimated TCP force beyond the deadband (3,), N: what the arm treats as a push.
        self.push_force = np.zeros(3)
        self._push_wrench = np.zeros(6)
        #: Sensorless estimate of the external joint torques and TCP wrench (De Luca & Mattone).
        self.observer = MomentumObserver(robot, self.Ts)
        #: Estimated external force at the TCP (3,), N (zeros until motor torques arrive).
        self.force_estimate: np.ndarray = self.observer.wrench[:3]
        if tc.compliance is not None:
            self._compliance = Compliance(tc.compliance, self.Ts)
        self._build_output_stage()
        self._bind_parameter_views()

    # ------------------------------------------------------------------ set-up
    def _build_output_stage(self) -> None:
        """Eq. (1), ``τ_ff`` and the commanded task acceleration as one CasADi Function.

        Bound once to the arrays it reads and writes (zero-copy buffer, like the QP): the QP's
        ``u``, the robot's ``M``, ``h``, TCP Jacobian and drift (row-major ``(6, n)`` reads as
        ``Jᵀ``), the friction-and-push torque, and the command's arrays.
        """
        from reactive_dsl.control.qp import BoundFunction

        n, Ts, r = self.n, self.Ts, self.robot
        q, dq, u, h, tauf = (ca.SX.sym(nm, n) for nm in ("q", "dq", "u", "h", "tauf"))
        M = ca.SX.sym("M", n, n)
        JT = ca.SX.sym("JT", n, TASK_DIM)
        drift, dx = ca.SX.sym("drift", TASK_DIM), ca.SX.sym("dx", TASK_DIM)
        ddx = JT.T @ u + drift
        fn = ca.Function(
            "output_stage",
            [q, dq, u, M, h, tauf, JT, drift, dx],
            [q + Ts * dq + 0.5 * Ts * Ts * u, dq + Ts * u, M @ u + h + tauf, ddx, dx + Ts * ddx],
        )
        self._q_in = np.zeros(n)
        self._dq_in = np.zeros(n)
        b = self._out_stage = BoundFunction(fn)
        i = self.i_tcp
        res_u = self.tc.qp.result.u
        args = [self._q_in, self._dq_in, res_u, r.M.reshape(-1), r.h, self._tau_comp,
                r.jac[i].reshape(-1), r.dJdq[i], self.dx]  # fmt: skip
        for k, arr in enumerate(args):
            b.arg(k, arr)
        cmd = self.command
        for k, arr in enumerate([cmd.q_ref, cmd.dq_ref, cmd.tau_ff, self.ddx, self._dx_next]):
            b.res(k, arr)

    def _bind_parameter_views(self) -> None:
        """Views of the QP's parameter vector per name, and the fixed (view, source) pairs."""
        r, p = self.robot, self.p
        pv = self._pv = {name: p[sl] for name, sl in self._s.items()}
        pairs = [
            (pv["M"], r.M.reshape(-1)), (pv["h"], r.h), (pv["tau_f"], self._tau_comp),
            (pv["frame_pos"], r.pos.reshape(-1)), (pv["frame_rot"], r.rot.reshape(-1)),
            (pv["frame_jac"], r.jac.reshape(-1)), (pv["frame_dJdq"], r.dJdq.reshape(-1)),
            (pv["task_x"], self.x), (pv["task_x_ref"], self.x_ref),
            (pv["task_dx_ref"], self.dx_ref),
        ]  # fmt: skip
        self._has_target_rows = "target_pos" in pv
        if self._has_target_rows:
            pairs.append((pv["target_pos"], self._object_pos))
        self._param_copies = pairs

    def _write_constants(self) -> None:
        e = self.tc.errors
        s, p = self._s, self.p
        if "robust_wall" in s:
            p[s["robust_wall"]] = (e.wall_m, e.wall_m_s, e.wall_m, e.wall_m_s)
        if "robust_feature" in s:
            p[s["robust_feature"]] = (e.feature_px, e.feature_px_s, e.feature_px, e.feature_px_s)
        if "friction_spread" in s:
            p[s["friction_spread"]] = e.friction_spread

    def reset(self) -> None:
        """Forget the run so far (start pose, phase, filters); the QP is kept."""
        self._started = False
        self._stop_set = False
        self.status.phase, self.status.done, self.status.outcome = "start", False, None
        self.status.message = ""
        self.ddx[:] = 0.0
        self._have_object = False
        self._gripper = 0.0
        self.observer.reset()
        if self._compliance is not None:
            self._compliance.reset()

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
        z = np.array([0.0, 0.0, -1.0])
        x = R[:, 0] - (R[:, 0] @ z) * z
        if np.linalg.norm(x) < 1e-6:  # start x axis vertical: use the start y axis instead
            x = np.cross(R[:, 1], z)
        x /= np.linalg.norm(x)
        self.R_goal[:, 0] = x
        self.R_goal[:, 1] = np.cross(z, x)
        self.R_goal[:, 2] = z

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
        st.phase = "done"

    def _advance(self, t: float, err: float, speed: float, m: Measurements | None) -> None:
        st = self.status
        tc = self.tc
        elapsed = t - self._t0
        lost = m is not None and m.target_lost and self._point_target is None
        if lost and st.phase not in BLIND_PHASES:
            self._finish("lost_target", f"`{self.target_name}` was lost by the camera")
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
                self._finish("reached", f"within {err * 1000:.1f} mm of the goal")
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
            self._finish("infeasible", f"stopped {err * 1000:.0f} mm short: {self._limiting()}")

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
        q = self._q_last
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
                names.append(f"`{rb.name}` relaxed")
        for w in self.tc.walls:
            pos = r.pos[r.frame_index(w.body)]
            margin = w.sign * (pos["xyz".index(w.axis)] - w.value)
            if margin < 0.01:
                names.append(f"`{w.name}` ({margin * 1000:.0f} mm)")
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

        Args:
            q: measured joint positions (n,), rad.
            dq: measured joint velocities (n,), rad/s.
            measurements: motor torques and the target estimate, when available.
            t: time of the measurement, s.
        """
        t_start = _perf()
        if not math.isfinite(q.sum() + dq.sum()):  # NaN or inf anywhere
            raise TaskRuntimeError("non-finite joint measurement")
        r = self.robot
        self._q_last = q
        r.update(q, dq, self._frames)
        t_kin = _perf()
        i = self.i_tcp
        pos = r.pos[i]
        R = r.rot[i]
        if not self._started:
            self._started = True
            self._t0 = self._best_t = self._phase_t = t
            self._best_err = np.inf
            self._set_goal_orientation(R)
            self.status.phase = {"reach": "reach", "grasp": "pregrasp", "track": "track"}[
                self.action
            ]
        have_target = self._update_target(measurements)
        st = self.status
        cmd = self.command
        if st.done:
            pass  # goal_position keeps the last phase's goal (for the final error)
        elif not have_target:
            # nothing to go to yet: hold still inside the invariant set
            self.goal[:3] = pos
        else:
            self._goal_for_phase()
            self.goal[:3] = self.goal_position
        self.goal[3:] = 0.0
        # task state x = [p; r], R = exp(r) R_goal (see compile.families.task)
        np.matmul(R, self.R_goal.T, out=self._Rtmp)
        self.x[:3] = pos
        self.x[3:] = pin.log3(self._Rtmp)
        J = r.jac[i]
        np.matmul(J, dq, out=self.dx)
        e = self._e3
        np.subtract(pos, self.goal[:3], out=e)
        err = math.sqrt(e @ e)
        if not st.done and have_target:
            v = self.dx[:3]
            self._advance(t, err, math.sqrt(v @ v), measurements)
            if not st.done:
                self._goal_for_phase()
                self.goal[:3] = self.goal_position
        elif not st.done and measurements is not None and measurements.target_lost:
            # never seen within the grace period: say so rather than invent a position
            self._finish("lost_target", f"`{self.target_name}` was never seen by the camera")
        if st.done:
            # stop where the outcome was decided: the planner brakes to standstill there
            if not self._stop_set:
                # hold the pose the outcome found (position and orientation): an orientation
                # goal the arm could not reach kept the QP pushing into the null space
                self._stop_set = True
                self._stop_at[:] = pos
                self.R_goal[:] = R
                np.matmul(R, self.R_goal.T, out=self._Rtmp)
                self.x[3:] = pin.log3(self._Rtmp)
            self.goal[:3] = self._stop_at
        # Ruckig from the measured state and the acceleration last commanded
        self._scale_speed()
        t_plan = _perf()
        self.otg.update(self.x, self.dx, self.ddx, self.goal)
        t_otg = _perf()
        self.x_ref[:] = self.otg.x_next
        self.dx_ref[:] = self.otg.dx_next
        tau_meas = measurements.tau if measurements is not None else None
        fric = r.friction_torque_into(dq, self._fric)
        if tau_meas is not None:
            self.observer.update(dq, tau_meas, J, fric)
            push_force(self.force_estimate, self.push_force)
        if self._compliance is not None:
            self._compliance.apply(self.push_force, self.x_ref, self.dx_ref)
        p, s = self.p, self._s
        pv = self._pv
        pv["q"][:] = q
        pv["dq"][:] = dq
        # Friction model minus the torque of the push at the TCP (Jᵀ [f; m], the observer's
        # wrench once its force is beyond the deadband): the feed-forward
        # compensates a push so the arm does what the QP commands and yields only through the
        # admittance filter (``compliant``); the torque rows (8f) see the torque the motors
        # really need. Only a TCP force beyond the deadband is compensated, never the whole
        # observer residual: that also holds joint-limit and contact reactions, and cancelling
        # those drives the arm into them.
        tc_ = self._tau_comp
        w = self._push_wrench
        f_est = self.force_estimate
        norm = float(np.sqrt(f_est @ f_est))
        # all of the wrench once the force is a push, ramped in over the last 20 % below the
        # deadband (a ramp above it left part of a push uncompensated: a 10 N push then
        # pushed the arm 20 mm through a wall the QP believed it was braking for)
        scale = min(max((norm / FORCE_DEADBAND_N - 0.8) / 0.2, 0.0), 1.0)
        np.multiply(self.observer.wrench, scale, out=w)
        np.matmul(J.T, w, out=tc_)
        np.subtract(fric, tc_, out=tc_)
        # the per-cycle arrays the QP reads, copied into its parameter vector (views made once)
        for dst, src in self._param_copies:
            dst[:] = src
        if self._has_target_rows:
            vel = measurements.target_velocity if measurements is not None else None
            pv["target_vel"][:] = vel if vel is not None and self._point_target is None else 0.0
            # keep_visible holds until the pre-grasp pose: from there the camera is too close
            # to the object to keep it inside the image, and the last approach is blind
            blind = self.status.phase in BLIND_PHASES or self._gripper > 0.0  # (held: done)
            seen = have_target and not blind
            p[s["target_valid"]] = 1.0 if seen else 0.0
        res = self.tc.qp.solve()
        self.last_result = res
        self.u[:] = res.u
        # eq. (1): references one cycle ahead, the feed-forward torque, the task acceleration
        # commanded (for the next re-plan) and the predicted task velocity (5): one compiled
        # function over preallocated arrays (see _build_output_stage)
        self._q_in[:] = q
        self._dq_in[:] = dq
        self._out_stage.trigger()
        cmd.gripper = self._gripper
        if self._compliance is not None:
            self._compliance.anti_windup(self._dx_next)
        t_end = _perf()
        tm = self.timings
        tm[0] = t_kin - t_start
        tm[1] = t_otg - t_plan
        tm[2] = res.t_data_ns
        tm[3] = res.t_stage1_ns
        tm[4] = res.t_stage2_ns
        tm[5] = t_end - t_start
        return cmd

    def _scale_speed(self) -> None:
        """Ruckig's per-axis speed bounds and synchronisation for this cycle.

        Normally: phase-synchronised axes with speed bounds along the remaining displacement,
        so the TCP moves on a straight line and its *speed* (not each axis) respects
        ``speed <=``. While a push is felt (:attr:`push_force` non-zero): each axis planned
        alone with the full bound per axis, as the QP's rows (8g) bound it; a synchronised
        plan would slow, or even send away, the axes the push does not act on to match the
        pushed one (measured against a wall).
        """
        v = self._v_max
        pushed = self._pushed()
        self.otg.set_synchronized(not pushed)
        d = self.goal[:3] - self.x[:3]
        norm = float(np.sqrt(d @ d))
        if not pushed and norm > 1e-4:
            np.abs(d, out=v[:3])
            v[:3] *= self._v_lin / norm
            np.maximum(v[:3], 0.05 * self._v_lin, out=v[:3])
        else:
            v[:3] = self._v_lin
        self.otg.set_velocity_limits_unchecked(v)
