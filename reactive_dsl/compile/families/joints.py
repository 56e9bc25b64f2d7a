"""The robot's own hard limits: joint invariant-set bounds (3) and torque limits (8d, 8f, 29)."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from reactive_dsl.compile.context import CompileContext
from reactive_dsl.compile.families.base import Family
from reactive_dsl.control import invariance, robust
from reactive_dsl.control.qp import RowBlock


@dataclass(eq=False)
class JointInvariantBounds(Family):
    """Box ``u_inf(q, dq) <= u <= u_sup(q, dq)`` of eq. (3): braking is always possible."""

    #: The set is built for limits this much inside the robot's (rad, and a share of q̇_max),
    #: so that the servo's tracking error (measured: ~0.01 mrad, ~0.01 rad/s) never reaches
    #: the real limits, which the summary counts as violations.
    position_margin: float = 1e-3
    velocity_margin: float = 0.01

    def box(self, ctx: CompileContext) -> tuple[ca.SX, ca.SX]:
        r = ctx.robot
        q_min = np.asarray(r.q_min, dtype=float) + self.position_margin
        q_max = np.asarray(r.q_max, dtype=float) - self.position_margin
        dq_max = np.asarray(r.dq_max, dtype=float) * (1.0 - self.velocity_margin)
        ddq_max = np.asarray(r.ddq_max, dtype=float)
        limited = np.isfinite(q_min) & np.isfinite(q_max)
        if limited.all():
            return invariance.invariant_accel_bounds(
                ctx.q, ctx.dq, q_min, q_max, dq_max, ddq_max, ctx.Ts
            )
        # A continuous joint (no range) has no position condition in its set: only the
        # velocity box and |q̈| <= q̈_max of eq. (3) (a finite stand-in keeps the graph NaN-free;
        # its position branch is never read).
        far = np.where(limited, 0.0, 1.0)
        lo_b, hi_b = invariance.invariant_accel_bounds(
            ctx.q, ctx.dq, np.where(limited, q_min, -1.0), np.where(limited, q_max, 1.0),
            dq_max, ddq_max, ctx.Ts,
        )  # fmt: skip
        lo_v, hi_v = invariance.velocity_accel_bounds(ctx.dq, dq_max, ddq_max, ctx.Ts)
        pick = ca.DM(far)
        return ca.if_else(pick, lo_v, lo_b), ca.if_else(pick, hi_v, hi_b)

    def parameters(self) -> dict:
        return {
            "joints": "all",
            "limits": "q, dq, ddq from the robot model (no q rows for continuous joints)",
            "position_margin_rad": self.position_margin,
            "velocity_margin_share": self.velocity_margin,
        }


@dataclass(eq=False)
class TorqueLimits(Family):
    """``-tau_max <= B u + h + tau_f <= tau_max`` (8d, 8f); with ``robust``, for every friction
    torque within ``tau_f ± spread (F_c + F_v |dq|)`` (eq. (29)), and with a share ``reserve``
    of ``tau_max`` left to the servos' feedback, which adds to ``τ_ff`` what the nominal
    ``B u + h`` gets wrong (the plant's masses, inertias, payload): eq. (29) with the interval
    widened by that model error, so the commanded acceleration stays one the servo can
    deliver. ``tau_f`` here is the torque fed forward besides ``B u + h`` (friction minus
    the compensated push, runtime/cycle.py), so the rows bound what the servo is sent."""

    friction_uncertainty: float = 0.0  # fraction of the nominal friction model
    torque_reserve: float = 0.0  # fraction of tau_max left to the servos' feedback

    def blocks(self, ctx: CompileContext) -> list[RowBlock]:
        spread = ctx.layout.add("friction_spread", 1)  # fraction; 0 when not robust
        reserve = ctx.layout.add("torque_reserve", 1)  # fraction of tau_max; 0 when not robust
        tau_max = np.asarray(ctx.robot.tau_max, dtype=float) * (1.0 - reserve)
        fc = np.asarray(ctx.robot.friction_coulomb, dtype=float)
        fv = np.asarray(ctx.robot.friction_viscous, dtype=float)
        delta = spread * (fc + fv * ca.fabs(ctx.dq))
        lo, hi = robust.robust_torque_bounds(tau_max, ctx.tau_f - delta, ctx.tau_f + delta)
        return [RowBlock(self.name, ctx.M, lo - ctx.h, hi - ctx.h, hard=True, tag=self)]

    def parameters(self) -> dict:
        return {
            "friction_uncertainty": self.friction_uncertainty,
            "torque_reserve": self.torque_reserve,
        }
