"""The arithmetic of one cycle around Ruckig and the QP, as three compiled CasADi functions.

Per cycle of Algorithm 1 (:meth:`~reactive_dsl.runtime.Interpreter.step`):

1. :meth:`CycleFunctions.sense`: kinematics and dynamics at the measured state
   (:class:`~reactive_dsl.robot.symbolic.SymbolicRobot`: frame poses, world-aligned Jacobians,
   drifts ``J̇ q̇``, ``B``, ``h``), the task state ``x = [p; log(R R_goalᵀ)]`` and ``ẋ = J q̇``,
   the momentum observer, the push beyond the deadband, and the torque fed forward (friction
   minus the observer's estimate of the torque the model misses);
2. Python: the goal logic and Ruckig;
3. :meth:`CycleFunctions.reference`: the admittance (13)–(14) shifts Ruckig's next state into
   the QP's references;
4. the two QP stages (:class:`~reactive_dsl.control.qp.TwoStageQP`);
5. :meth:`CycleFunctions.output`: eq. (1), ``τ_ff = B u + h + τ_comp``, the commanded task
   acceleration and the predicted task velocity (5), and the admittance's anti-windup.

Each function is bound once to the arrays it reads and writes (``Function.buffer()``), which
include views of the QP's parameter vector and the robot's per-frame arrays, so a cycle copies
nothing between them; the three are compiled together (:mod:`reactive_dsl.control.jit`).
Numpy's arrays are row-major and CasADi's column-major: a bound ``(6, n)`` array reads as
``Jᵀ``, so matrices are written transposed where noted.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from reactive_dsl.control.admittance import admittance_limit, admittance_step
from reactive_dsl.control.jit import compile_functions
from reactive_dsl.control.observer import OBSERVER_DAMPING, OBSERVER_GAIN, observer_step
from reactive_dsl.control.qp import BoundFunction
from reactive_dsl.robot.symbolic import SymbolicRobot, log3
from reactive_dsl.runtime.compliance import FORCE_DEADBAND_N, push_force
from reactive_dsl.runtime.safety import JOINT_LIMIT_TOL_RAD, TORQUE_ENVELOPE, VELOCITY_ENVELOPE

TASK_DIM = 6
#: The observer's wrench averaged over this window of the first cycles (s) is its *tare*: what
#: the nominal model gets wrong at the start pose (a payload, link masses off by some per cent;
#: the bundled arm with the `within` errors reads about 5 N down at rest), taken off every
#: later estimate, as a force-controlled arm tares its sensor. Without it that bias plus
#: what the errors add as the arm moves crossed the push deadband, and the admittance yielded
#: to it: the TCP sank at up to 0.3 m/s into the table with no push acting (in a randomized
#: episode, after its push had ended). A window whose mean is no smaller than the deadband
#: is a push, not a bias, and is not tared.
TARE_WINDOW_S = (0.02, 0.1)


def _row_major(X: ca.SX) -> ca.SX:
    """``X`` flattened row by row (what a C-ordered numpy array of its shape holds)."""
    return ca.vec(X.T)


class CycleFunctions:
    """The sense, reference and output functions of a controller, bound to their arrays.

    Args:
        robot: The controller's :class:`~reactive_dsl.robot.Robot`; ``pos``, ``rot``, ``jac``,
            ``dJdq``, ``M`` and ``h`` of the selected frames are written each cycle.
        frames: ``Robot.frame_selection`` of the frames the program binds (TCP included).
        i_tcp: Row of the TCP frame.
        Ts: Control period, s.
        p: The QP's parameter vector; slices: its named slices (written in place).
        otg_next: Ruckig's ``(x_next, dx_next)`` arrays, read by :meth:`reference`.
        u: The QP's solution array, read by :meth:`output`.
        command: ``(q_ref, dq_ref, tau_ff)`` arrays, written by :meth:`output`.
        compliance: ``(mass, damping)`` of the admittance, or None.
        jit: Compile mode (:mod:`reactive_dsl.control.jit`).

    Attributes:
        q, dq, tau: The cycle's measurements; write them before :meth:`sense`.
        tau_valid: Set to 1.0 when ``tau`` holds motor torques this cycle, else 0.0.
        R_goal: Orientation the task converges to (3, 3); x's rotation is relative to it.
        x: Task state (6,) (a view of the QP parameters); dx: task velocity ``J q̇`` (6,).
        x_ref, dx_ref: The QP's references (6,) (views of the QP parameters).
        ddx: Commanded task acceleration ``J u + J̇ q̇`` (6,); dx_next: ``ẋ + Ts ẍ`` (6,).
        push: TCP force beyond the deadband (3,), N; tau_comp: torque fed forward besides
            ``B u + h`` (n,), N m.
        wrench: The observer's TCP wrench estimate (6,) (N, N m), less the tare; residual:
            its joint torque estimate (n,), N m.
        tare: The observer's wrench at rest at the start (6,), taken off every estimate
            (see :data:`TARE_WINDOW_S`).
    """

    def __init__(
        self,
        robot,
        frames: list[tuple[int, int]],
        i_tcp: int,
        Ts: float,
        p: np.ndarray,
        slices: dict[str, slice],
        otg_next: tuple[np.ndarray, np.ndarray],
        u: np.ndarray,
        command: tuple[np.ndarray, np.ndarray, np.ndarray],
        compliance: tuple[float, float] | None,
        jit: str | None,
    ) -> None:
        n = robot.n
        self.n = n
        pv = {name: p[sl] for name, sl in slices.items()}

        def param(name: str, size: int) -> np.ndarray:
            return pv[name] if name in pv else np.zeros(size)

        self.q, self.dq, self.tau = np.zeros(n), np.zeros(n), np.zeros(n)
        self.obs = np.zeros(3 * n + 6)  # [p0, integral, residual, wrench]
        self._obs_next = np.zeros(3 * n + 6)
        self._flags = np.zeros(2)  # [observer started, tau valid]
        self.R_goal = np.eye(3)
        #: [sum of the measurements (finite iff they are), largest excess over the envelope
        #: of :mod:`~reactive_dsl.runtime.safety` (> 0: implausible)]
        self.check = np.zeros(2)
        #: The command's postcondition: [sum of q_ref, dq_ref, tau_ff (finite iff they are),
        #: largest excess over the robot's limits (> 0: outside one)]
        self.out_check = np.zeros(2)
        self.x = param("task_x", TASK_DIM)
        self.dx = np.zeros(TASK_DIM)
        self.x_ref = param("task_x_ref", TASK_DIM)
        self.dx_ref = param("task_dx_ref", TASK_DIM)
        self.ddx = np.zeros(TASK_DIM)
        self.dx_next = np.zeros(TASK_DIM)
        self.push = np.zeros(3)
        self.tau_comp = np.zeros(n)
        self._adm = np.zeros(3)
        self._adm_mid = np.zeros(3)
        self.wrench = np.zeros(6)
        self.residual = self.obs[2 * n : 3 * n]
        self.tare = np.zeros(6)
        self._tare_sum = np.zeros(6)
        self._tare_window = (round(TARE_WINDOW_S[0] / Ts), round(TARE_WINDOW_S[1] / Ts))
        self._cycles = 0

        fns, sense_out = self._functions(robot, frames, i_tcp, Ts, compliance)
        sense, reference, output = compile_functions(fns, jit)
        #: True when the functions run as compiled code.
        self.compiled = not sense.is_a("SXFunction")

        # ---- bindings ----------------------------------------------------------------
        s = self._sense = BoundFunction(sense)
        ins = [self.q, self.dq, self.tau, self.obs, self._flags, self.R_goal, self.tare]
        for k, arr in enumerate(ins):
            s.arg(k, arr.reshape(-1))
        targets: list[list[np.ndarray]] = [[self.check]]
        for row, _ in frames:
            targets += [
                [robot.pos[row], pv["frame_pos"][3 * row : 3 * row + 3]],
                [robot.rot[row].reshape(-1), pv["frame_rot"][9 * row : 9 * row + 9]],
                [robot.jac[row].reshape(-1), pv["frame_jac"][6 * n * row : 6 * n * (row + 1)]],
                [robot.dJdq[row], pv["frame_dJdq"][6 * row : 6 * row + 6]],
            ]
        targets += [
            [robot.M.reshape(-1), pv["M"]], [robot.h, pv["h"]], [pv["q"]], [pv["dq"]],
            [self.x], [self.dx], [self._obs_next], [self.push], [self.tau_comp, pv["tau_f"]],
            [self.wrench],
        ]  # fmt: skip
        k = 0
        for arrays in targets:
            for arr in arrays:
                s.res(k, arr)
                k += 1
        assert k == sense_out, (k, sense_out)
        rf = self._reference = BoundFunction(reference)
        for k, arr in enumerate([otg_next[0], otg_next[1], self.push, self._adm]):
            rf.arg(k, arr)
        for k, arr in enumerate([self.x_ref, self.dx_ref, self._adm_mid]):
            rf.res(k, arr)
        o = self._output = BoundFunction(output)
        i = i_tcp
        ins = [self.q, self.dq, u, robot.M.reshape(-1), robot.h, self.tau_comp,
               robot.jac[i].reshape(-1), robot.dJdq[i], self.dx, self._adm_mid,
               otg_next[1]]  # fmt: skip
        for k, arr in enumerate(ins):
            o.arg(k, arr)
        for k, arr in enumerate([*command, self.ddx, self.dx_next, self._adm, self.out_check]):
            o.res(k, arr)

    # ------------------------------------------------------------------ construction
    def _functions(self, robot, frames, i_tcp, Ts, compliance) -> tuple[list[ca.Function], int]:
        n = self.n
        q, dq, tau = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("tau", n)
        obs = ca.SX.sym("obs", 3 * n + 6)
        flags = ca.SX.sym("flags", 2)
        RgT = ca.SX.sym("R_goal", 3, 3)  # a row-major R_goal read column-major: R_goalᵀ
        tare = ca.SX.sym("tare", 6)
        sr = SymbolicRobot(robot.model, q, dq)
        M, h = sr.mass_matrix(), sr.nonlinear_effects()
        # NaN or inf anywhere in the measurements shows in this sum; a value outside the
        # plausible envelope (runtime/safety.py) makes the second entry positive
        q_lo, q_hi = robot.q_min - JOINT_LIMIT_TOL_RAD, robot.q_max + JOINT_LIMIT_TOL_RAD
        excess = ca.vertcat(
            q - ca.DM(q_hi),
            ca.DM(q_lo) - q,
            ca.fabs(dq) - ca.DM(VELOCITY_ENVELOPE * robot.dq_max),
            ca.if_else(flags[1] > 0.5, ca.fabs(tau) - ca.DM(TORQUE_ENVELOPE * robot.tau_max), -1.0),
        )
        total = ca.sum1(q) + ca.sum1(dq) + ca.if_else(flags[1] > 0.5, ca.sum1(tau), 0)
        outs: list[ca.SX] = [ca.vertcat(total, ca.mmax(excess))]
        tcp = None
        for row, fid in frames:
            fe = sr.frame(fid)
            rot, jac = _row_major(fe.rot), _row_major(fe.jac)
            outs += [fe.pos, fe.pos, rot, rot, jac, jac, fe.drift, fe.drift]
            if row == i_tcp:
                tcp = fe
        if tcp is None:
            raise ValueError("the frame selection must include the TCP")
        J = tcp.jac
        x = ca.vertcat(tcp.pos, log3(tcp.rot @ RgT))
        dx = J @ dq
        # momentum observer (first cycle with torques: start it; none this cycle: keep it)
        p0, integ, resid = obs[:n], obs[n : 2 * n], obs[2 * n : 3 * n]
        fric = robot.friction_expr(dq)
        r1, i1, w1 = observer_step(
            M, sr.coriolis_transpose_dq(), sr.gravity(), dq, tau, fric, J, p0, integ, resid,
            Ts, OBSERVER_GAIN, OBSERVER_DAMPING,
        )  # fmt: skip
        updated = ca.vertcat(p0, i1, r1, w1)
        started = ca.vertcat(M @ dq, ca.SX.zeros(2 * n + 6, 1))
        obs_next = ca.if_else(flags[1] > 0.5, ca.if_else(flags[0] > 0.5, updated, started), obs)
        wrench = obs_next[3 * n :] - tare
        force = wrench[:3]
        # friction minus the observer's residual r ≈ τ_ext (eq. (1) with the torque the model
        # misses): the feed-forward makes the arm realise the QP's u whatever the model gets
        # wrong (a push, a payload, link masses off by 10 %), and the arm yields only through
        # the admittance (``compliant``). Compensating only the TCP force beyond the push
        # deadband (as before) left the model's errors to the servos' PD, which realised u
        # only to ~1–2 rad/s² (p99); through the camera's interaction matrix that was a
        # 1500 px/s² shortfall on the braking of the image point, and the target left the
        # image in 27 of 200 robust randomized episodes (3 with this).
        tau_comp = fric - obs_next[2 * n : 3 * n]
        outs += [M, M, h, h, q, dq, x, dx, obs_next, push_force(force), tau_comp, tau_comp]
        outs += [wrench]
        sense = ca.Function("cycle_sense", [q, dq, tau, obs, flags, RgT, tare], outs, {"cse": True})

        x_next, dx_next = ca.SX.sym("x_next", TASK_DIM), ca.SX.sym("dx_next", TASK_DIM)
        push, adm = ca.SX.sym("push", 3), ca.SX.sym("adm", 3)
        if compliance is not None:
            mass, damping = compliance
            shift, adm_mid, _ = admittance_step(
                push, adm, np.full(3, 1.0 / mass), np.full(3, float(damping)), Ts
            )
            zero = ca.SX.zeros(3, 1)
            refs = [x_next + ca.vertcat(shift, zero), dx_next + ca.vertcat(adm_mid, zero)]
        else:
            adm_mid = adm
            refs = [x_next, dx_next]
        reference = ca.Function("cycle_reference", [x_next, dx_next, push, adm], [*refs, adm_mid])

        u, h_in, tauc = ca.SX.sym("u", n), ca.SX.sym("h", n), ca.SX.sym("tau_comp", n)
        M_in = ca.SX.sym("M", n, n)
        JT = ca.SX.sym("JT", n, TASK_DIM)
        drift, dx_in = ca.SX.sym("drift", TASK_DIM), ca.SX.sym("dx", TASK_DIM)
        adm_in, plan = ca.SX.sym("adm_mid", 3), ca.SX.sym("dx_plan", TASK_DIM)
        ddx = JT.T @ u + drift
        dxn = dx_in + Ts * ddx
        adm_out = admittance_limit(adm_in, dxn[:3], plan[:3]) if compliance else adm_in
        q_ref, dq_ref, tau_ff = q + Ts * dq + 0.5 * Ts * Ts * u, dq + Ts * u, M_in @ u + h_in + tauc
        # the postcondition (runtime/safety.py): finite, and within the robot's limits
        limit_excess = ca.mmax(ca.vertcat(
            q_ref - ca.DM(robot.q_max), ca.DM(robot.q_min) - q_ref,
            ca.fabs(dq_ref) - ca.DM(robot.dq_max), ca.fabs(tau_ff) - ca.DM(robot.tau_max),
        ))  # fmt: skip
        post = ca.vertcat(ca.sum1(q_ref) + ca.sum1(dq_ref) + ca.sum1(tau_ff), limit_excess)
        output = ca.Function(
            "cycle_output",
            [q, dq, u, M_in, h_in, tauc, JT, drift, dx_in, adm_in, plan],
            [q_ref, dq_ref, tau_ff, ddx, dxn, adm_out, post],
        )
        return [sense, reference, output], len(outs)

    def warm_up(self) -> None:
        """Run each function once on the arrays as they are (the first call of a compiled
        function pages in its code and allocates CasADi's work memory: ~250 µs for *sense*).

        Leaves no state behind: the observer's result is not committed and :meth:`reset`
        clears the admittance.
        """
        self._sense.trigger()
        self._reference.trigger()
        self._output.trigger()
        self.reset()

    # ------------------------------------------------------------------ per cycle
    def reset(self) -> None:
        """Forget the observer's and the admittance's state."""
        self.obs[:] = 0.0
        self._flags[:] = 0.0
        self.tare[:] = 0.0
        self._tare_sum[:] = 0.0
        self._cycles = 0
        self._adm[:] = 0.0
        self._adm_mid[:] = 0.0
        self.ddx[:] = 0.0

    def sense(self, tau_valid: bool) -> bool:
        """Step 1 at :attr:`q`, :attr:`dq`, :attr:`tau`; False if a measurement is not finite
        or outside the plausible envelope (:mod:`~reactive_dsl.runtime.safety`).

        The observer's new state is kept by :meth:`commit`; until then :meth:`sense` may run
        again (after :attr:`R_goal` changed) with the same result for it.
        """
        self._flags[1] = 1.0 if tau_valid else 0.0
        self._sense.trigger()
        c = self.check
        return math.isfinite(c[0]) and c[1] <= 0.0

    def commit(self) -> None:
        """Keep the observer's state of the last :meth:`sense` (and tare it in the window of
        :data:`TARE_WINDOW_S`)."""
        self.obs[:] = self._obs_next
        if self._flags[1]:
            self._flags[0] = 1.0
            k = self._cycles = self._cycles + 1
            first, last = self._tare_window
            if first < k <= last:
                self._tare_sum += self._obs_next[3 * self.n :]
                if k == last:
                    mean = self._tare_sum / (last - first)
                    if np.linalg.norm(mean[:3]) < FORCE_DEADBAND_N:
                        self.tare[:] = mean

    def reference(self) -> None:
        """Step 3: the QP's references from Ruckig's next state and the admittance."""
        self._reference.trigger()

    def output(self) -> None:
        """Step 5: the command, the task acceleration and the anti-windup."""
        self._output.trigger()
