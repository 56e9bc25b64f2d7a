"""``keep_visible``: the target's image point stays inside the image minus a margin (30)–(33).

With ``d = p_o - p_c`` (world), the point in the camera frame is ``c = Rᵀ d`` (OpenCV axes) and
its pixel ``ξ = (f c_x / c_z + c_u, f c_y / c_z + c_v)``. For the camera twist ``[v; ω] = J_c q̇``
and a target moving with ``v_o``:

    ċ = Rᵀ (d × ω + v_o - v)
    c̈ = Rᵀ ((d × ω + v_o - v) × ω + (v_o - v) × ω) + Rᵀ [-I, [d]×] (J̇_c q̇ + J_c u)

and ``ü = (f / c_z)(c̈_x - (c_x / c_z) c̈_z) - 2 (ċ_z / c_z) u̇`` (likewise ``v``), which is
``P u + Ṗ q̇`` of eq. (31) with ``P = L J_c``. Each pixel coordinate is a position-dependent
scalar bounded on both sides with section 5's construction; with ``robust`` the error box is
``(δξ, δξ̇)`` on the measured feature and the same as model error (8 px, 4 px/s).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from reactive_dsl.compile.context import CompileContext
from reactive_dsl.compile.families.base import Family
from reactive_dsl.control import robust
from reactive_dsl.control.qp import RowBlock

MIN_DEPTH_M = 0.03  # the rows are meaningless for a target at or behind the lens
VISIBILITY_PRIORITY = 10.0  # ℓ1 weight in the relaxed QP: after walls, before task bounds


@dataclass(eq=False)
class KeepVisibleConstraint(Family):
    margin_px: float = 20.0
    accel_max_px_s2: float = 1500.0
    camera: str = "camera"

    def feature_expr(self, ctx: CompileContext):
        """Symbolic ``(ξ (2,), ξ̇ (2,), drift (2,), P (2, n))`` of the target's pixel."""
        lay = ctx.layout
        p_o = lay.add("target_pos", 3)
        v_o = lay.add("target_vel", 3)
        cam = ctx.frame(self.camera)
        spec = ctx.robot.camera
        f_px, cu, cv = spec.focal_px, spec.cu, spec.cv
        R = cam.rot
        d = p_o - cam.pos
        tw = cam.jac @ ctx.dq
        v, w = tw[:3], tw[3:]
        c = R.T @ d
        cz = ca.fmax(c[2], MIN_DEPTH_M)
        y = ca.cross(d, w) + v_o - v
        dc = R.T @ y
        c_drift = R.T @ (ca.cross(y, w) + ca.cross(v_o - v, w))
        skew_d = ca.skew(d)
        Ac = R.T @ ca.horzcat(-ca.SX.eye(3), skew_d)  # c̈ = Ac a + c_drift
        c_drift = c_drift + Ac @ cam.dJdq
        Ac_J = Ac @ cam.jac
        xi = ca.vertcat(f_px * c[0] / cz + cu, f_px * c[1] / cz + cv)
        dxi = ca.vertcat(
            f_px / cz * (dc[0] - c[0] / cz * dc[2]),
            f_px / cz * (dc[1] - c[1] / cz * dc[2]),
        )
        P = ca.vertcat(
            f_px / cz * (Ac_J[0, :] - c[0] / cz * Ac_J[2, :]),
            f_px / cz * (Ac_J[1, :] - c[1] / cz * Ac_J[2, :]),
        )
        drift = ca.vertcat(
            f_px / cz * (c_drift[0] - c[0] / cz * c_drift[2]) - 2 * dc[2] / cz * dxi[0],
            f_px / cz * (c_drift[1] - c[1] / cz * c_drift[2]) - 2 * dc[2] / cz * dxi[1],
        )
        return xi, dxi, drift, P

    def blocks(self, ctx: CompileContext) -> list[RowBlock]:
        lay = ctx.layout
        valid = lay.add("target_valid", 1)  # 0 while the target is not perceived: rows off
        err = lay.add("robust_feature", 5)  # δξ, δξ̇, v_ξ, v_ξ̇, Δξ̈ (23); zeros when not robust
        spec = ctx.robot.camera
        xi, dxi, drift, P = self.feature_expr(ctx)
        hi_px = ca.vertcat(spec.width - self.margin_px, spec.height - self.margin_px)
        lo_px = ca.SX([self.margin_px, self.margin_px])
        args = (self.accel_max_px_s2, ctx.Ts, err[0], err[1], err[2], err[3], err[4])
        up = robust.robust_upper_accel(xi, dxi, hi_px, *args)
        lo = robust.robust_lower_accel(xi, dxi, lo_px, *args)
        on = valid > 0.5
        lb = ca.if_else(on, lo - drift, -ca.inf)
        ub = ca.if_else(on, up - drift, ca.inf)
        return [RowBlock(self.name, P, lb, ub, False, self, VISIBILITY_PRIORITY)]

    def parameters(self) -> dict:
        return {"margin_px": self.margin_px, "feature_accel_px_s2": self.accel_max_px_s2}

    def frames(self) -> tuple[str, ...]:
        return (self.camera,)
