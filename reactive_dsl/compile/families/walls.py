"""``wall <axis> (>=|<=) <value>``: a virtual plane a robot frame may not cross (8i).

For a body position ``s (p_axis - value) >= 0`` (``s = +1`` for ``>=``, ``-1`` for ``<=``) the
scalar ``p`` has ``p̈ = s (J̇q̇ + J u)_axis`` and is bounded with the invariant-set construction
of section 5 (eqs. (17)–(24)); with ``robust`` the error box is ``(δp, δṗ)`` on the measurement
and the same values as model error (case study: 1 mm, 1 mm/s), and the uncertain actuation of
eq. (23) is ``Δp̈ + v_ṗ/Ts`` (a velocity error that persists is an acceleration shortfall; the
brute-force closed-loop test ``tests/control/test_robust_closed_loop.py`` shows a persistent
shortfall the bound does not know about crossing the wall).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from reactive_dsl.compile.context import CompileContext
from reactive_dsl.compile.families.base import Family
from reactive_dsl.control import robust
from reactive_dsl.control.qp import RowBlock

AXES = {"x": 0, "y": 1, "z": 2}
#: ℓ1 weight of a wall row in the relaxed QP against 1 for task bounds and 10 for visibility:
#: when the rows cannot all hold, the task's speed and acceleration give way first.
WALL_PRIORITY = 100.0
#: A frame pushed out of its wall's invariant set may brake with this many times the task's
#: acceleration bound (the set itself counts only on the task's): measured, a 55 N push ramped
#: in over 0.1 s next to the wall outran the observer's feed-forward by ~3 m/s² and the TCP,
#: braking at 1.5 m/s², crossed by 11-27 mm (the task-acceleration rows then give way first).
WALL_BRAKE_FACTOR = 3.0


@dataclass(eq=False)
class WallConstraint(Family):
    axis: str = "y"
    sign: float = 1.0
    value: float = 0.0
    body: str = "tcp"
    accel_max: float = 1.5  # m/s^2 available to brake towards the wall

    def margin_expr(self, ctx: CompileContext) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        """``(p, ṗ, drift, J_row)`` of the signed distance to the wall."""
        f = ctx.frame(self.body)
        a = AXES[self.axis]
        p = self.sign * (f.pos[a] - self.value)
        row = self.sign * f.jac[a, :]
        dp = row @ ctx.dq
        drift = self.sign * f.dJdq[a]
        return p, dp, drift, row

    def blocks(self, ctx: CompileContext) -> list[RowBlock]:
        # δp, δṗ, v_p, v_ṗ, Δp̈ (eq. (23)); zeros when not robust
        err = ctx.layout.add("robust_wall", 5)
        p, dp, drift, row = self.margin_expr(ctx)
        # A velocity model error v_ṗ that persists (a push the observer lags behind, a heavier
        # link: measured, the residual keeps its sign for whole braking manoeuvres) takes
        # v_ṗ/Ts off the braking in every cycle to come: eq. (23) with Δp̈ + v_ṗ/Ts.
        # The set counts on braking with the task's acceleration; the shortfall is made up by
        # commanding up to that much more (within WALL_BRAKE_FACTOR x the task's), so a large
        # measured shortfall costs harder braking at the wall, not a wall that cannot be
        # approached.
        ddp_err = err[4] + err[3] / ctx.Ts
        lo = robust.robust_lower_accel(
            p, dp, 0.0, self.accel_max + ddp_err, ctx.Ts, err[0], err[1], err[2], err[3],
            ddp_err, WALL_BRAKE_FACTOR * self.accel_max,
        )  # fmt: skip
        return [RowBlock(self.name, row, lo - drift, ca.SX(ca.inf), False, self, WALL_PRIORITY)]

    def parameters(self) -> dict:
        op = ">=" if self.sign > 0 else "<="
        return {
            "plane": f"{self.axis} {op} {self.value:g} m",
            "body": self.body,
            "brake_accel_m_s2": self.accel_max,
        }

    def frames(self) -> tuple[str, ...]:
        return (self.body,)
