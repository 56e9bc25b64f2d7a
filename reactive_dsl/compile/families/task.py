"""Task-space tracking (cost (10)), task bounds (8g, 8h) and the redundancy stage (12).

The task is the TCP position and the rotation vector of its orientation error, ``x = [p; r]``
with ``R = exp(r) R_target`` (world frame). Near the target ``ṙ ≈ ω``, so ``ẋ = J q̇`` with the
TCP's world-aligned Jacobian; unlike XYZ Euler angles (the paper's choice) this has no
singularity and no wrap-around, and the planner goes straight to ``r = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from reactive_dsl.compile.context import CompileContext
from reactive_dsl.compile.families.base import Family
from reactive_dsl.control.qp import RowBlock

TASK_DIM = 6
#: Cycles over which the hold after the outcome brakes a joint velocity (see TaskTracking).
HOLD_BRAKE_CYCLES = 10.0


def _task_accel(ctx: CompileContext, frame: str) -> tuple[ca.SX, ca.SX]:
    """``ẍ = J̇q̇ + J u`` of eq. (4) as (drift, J)."""
    f = ctx.frame(frame)
    return f.dJdq, f.jac


@dataclass(eq=False)
class TaskTracking(Family):
    """Cost (10) on the one-step prediction (5) against the planner's next state.

    ``c = ½ eᵀQ_p e + ½ ėᵀQ_v ė`` with ``e = x_{k+1} - x^ref_{k+1}``, ``ė`` likewise; scaled by
    ``1/Ts²`` (same minimiser, better conditioned).

    After the outcome the runtime sets the parameter ``hold_damping`` = λ > 0 (0 before),
    which adds ``λ (½ n_b uᵀWu + uᵀW q̇/Ts)``, ``W = diag(q̇_max⁻²)``: a damped least-squares
    hold that brakes every joint over ``n_b`` = :data:`HOLD_BRAKE_CYCLES` cycles where the
    task Jacobian is poorly conditioned (a stretched, limit-bound pose), while the stop point
    still dominates where it is not.
    """

    frame: str = "tcp"
    weight_position: float = 1.0  # Q_p = w I (paper: I)
    weight_velocity: float = 0.1  # Q_v = w I (paper: 0.1 I)

    def cost(self, ctx: CompileContext) -> tuple[ca.SX, ca.SX]:
        Ts = ctx.Ts
        lay = ctx.layout
        x = lay.add("task_x", TASK_DIM)
        x_ref = lay.add("task_x_ref", TASK_DIM)
        dx_ref = lay.add("task_dx_ref", TASK_DIM)
        drift, J = _task_accel(ctx, self.frame)
        dx = J @ ctx.dq
        e0 = x + Ts * dx + 0.5 * Ts**2 * drift - x_ref
        de0 = dx + Ts * drift - dx_ref
        qp, qv = self.weight_position, self.weight_velocity
        H = J.T @ ((0.25 * Ts**2 * qp + qv) * J)
        g = J.T @ (0.5 * qp * e0 + qv * de0 / Ts)
        # after the outcome: λ ½‖q̇_{k+1}‖²_W braked over n_b cycles, as stage 2's (12)
        hold = lay.add("hold_damping", 1)
        w = 1.0 / np.asarray(ctx.robot.dq_max, dtype=float) ** 2
        H = H + hold * ca.SX(np.diag(HOLD_BRAKE_CYCLES * w))
        g = g + hold * (ca.SX(w) * ctx.dq / Ts)
        return H, g

    def keep(self, ctx: CompileContext) -> ca.SX:
        return ctx.frame(self.frame).jac

    def parameters(self) -> dict:
        return {"Q_p": self.weight_position, "Q_v": self.weight_velocity, "frame": self.frame}

    def frames(self) -> tuple[str, ...]:
        return (self.frame,)


@dataclass(eq=False)
class TaskVelocityBounds(Family):
    """(8g) ``|ẋ_{k+1}| <= ẋ_max`` per task axis on the prediction (5)."""

    linear: float = 0.3  # m/s
    angular: float = 1.0  # rad/s
    frame: str = "tcp"

    def blocks(self, ctx: CompileContext) -> list[RowBlock]:
        drift, J = _task_accel(ctx, self.frame)
        bound = np.r_[np.full(3, self.linear), np.full(3, self.angular)]
        pred = J @ ctx.dq + ctx.Ts * drift
        return [RowBlock(self.name, ctx.Ts * J, -bound - pred, bound - pred, False, self)]

    def parameters(self) -> dict:
        return {"linear_m_s": self.linear, "angular_rad_s": self.angular}

    def frames(self) -> tuple[str, ...]:
        return (self.frame,)


@dataclass(eq=False)
class TaskAccelBounds(Family):
    """(8h) ``|J̇q̇ + J u| <= ẍ_max`` per task axis."""

    linear: float = 1.5  # m/s^2
    angular: float = 3.0  # rad/s^2
    frame: str = "tcp"

    def blocks(self, ctx: CompileContext) -> list[RowBlock]:
        drift, J = _task_accel(ctx, self.frame)
        bound = np.r_[np.full(3, self.linear), np.full(3, self.angular)]
        return [RowBlock(self.name, J, -bound - drift, bound - drift, False, self)]

    def parameters(self) -> dict:
        return {"linear_m_s2": self.linear, "angular_rad_s2": self.angular}

    def frames(self) -> tuple[str, ...]:
        return (self.frame,)


@dataclass(eq=False)
class MinJointVelocity(Family):
    """Stage 2 (12): minimise ``‖q̇_{k+1}‖²_W``, ``W = diag(q̇_max⁻²)``, keeping ``J u = J u⁰``.

    ``Q_u = Ts² W`` and ``g_u = Ts W q̇`` (paper), plus ``(n_b − 1) Ts² W`` so that a
    null-space velocity is braked over ``n_b`` cycles instead of one; scaled by ``1/Ts²``.
    """

    #: Cycles over which stage 2 removes a null-space velocity (1 = the paper's dead-beat
    #: ``min ‖q̇_{k+1}‖²_W``). Measured on the bundled arm: dead-beat braking through the axis
    #: servos rings in the null space (±0.2 rad/s at rest near the joint limits); spreading
    #: it over 10 cycles (40 ms) adds ``(n_b − 1) Ts² uᵀWu`` to (12) and does not.
    brake_cycles: float = 10.0

    def cost(self, ctx: CompileContext) -> tuple[ca.SX, ca.SX]:
        w = 1.0 / np.asarray(ctx.robot.dq_max, dtype=float) ** 2
        H2 = ca.SX(np.diag(self.brake_cycles * w))
        g2 = ca.SX(w) * ctx.dq / ctx.Ts
        return H2, g2

    def parameters(self) -> dict:
        return {"W": "diag(dq_max^-2)", "brake_cycles": self.brake_cycles}
