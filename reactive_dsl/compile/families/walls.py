"""``wall <axis> (>=|<=) <value>``: a virtual plane a robot frame may not cross (8i).

For a body position ``s (p_axis - value) >= 0`` (``s = +1`` for ``>=``, ``-1`` for ``<=``) the
scalar ``p`` has ``p̈ = s (J̇q̇ + J u)_axis`` and is bounded with the invariant-set construction
of section 5 (eqs. (17)–(24)); with ``robust`` the error box is ``(δp, δṗ)`` on the measurement
and the same values as model error (case study: 1 mm, 1 mm/s).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from reactive_dsl.compile.context import CompileContext
from reactive_dsl.compile.families.base import Family
from reactive_dsl.control import robust
from reactive_dsl.control.qp import RowBlock

AXES = {"x": 0, "y": 1, "z": 2}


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
        err = ctx.layout.add("robust_wall", 4)  # δp, δṗ, v_p, v_ṗ (zeros when not robust)
        p, dp, drift, row = self.margin_expr(ctx)
        lo = robust.robust_lower_accel(
            p, dp, 0.0, self.accel_max, ctx.Ts, err[0], err[1], err[2], err[3]
        )
        return [RowBlock(self.name, row, lo - drift, ca.SX(ca.inf), False, self)]

    def parameters(self) -> dict:
        op = ">=" if self.sign > 0 else "<="
        return {
            "plane": f"{self.axis} {op} {self.value:g} m",
            "body": self.body,
            "brake_accel_m_s2": self.accel_max,
        }

    def frames(self) -> tuple[str, ...]:
        return (self.body,)
