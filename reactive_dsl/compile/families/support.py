"""The surface the objects stand on: the hand's lowest point may not go below it.

No program states it; the scene does. A run in a scene with a table (the highest fixed,
collidable surface under the hand, :func:`reactive_dsl.sim.support.support_surface`) adds one
row: the lowest of the hand's collision-geometry points (corners of the hand's and fingers'
boxes, in the TCP frame) stays ``clearance`` above the table top. It is a wall ``z >= top``
(8i) on a point that moves on the hand, bounded with the same invariant set and robust boxes
as a program's walls (eqs. (17)–(24)), so a push that drives the hand down is braked before
the fingers touch the table, as a push towards a wall is braked before the wall.

Why it is needed (measured, 200 randomized pushed episodes with the ``within`` errors): a push
with a downward part drove the open fingers onto the table beside the orange in 1–3 robust
runs per 200; the table's reaction, which the observer cannot tell from a push, was fed
forward, the wrist's torque rows ran out of room and the wall ``y >= 0.2`` was crossed by up
to 10 mm and the target left the image. Every robust failure of the statistic had that
contact.

While the hand approaches its target from above (the phases whose goal is above it: ``reach``,
``pregrasp``, ``track``) a second row of the same kind, :class:`OverTargetConstraint`, keeps
the lowest point ``target_clearance`` above the target's top, from the cycle on that the hand
is above that level: the hand may then not come down onto the object it is going to
(measured, the failure left after the table row: a push, or the observer's error while the
arm was off its start pose, put the fingers on the orange and knocked it out of the image).
Its plane is the parameter ``over_target`` (on, height), which the interpreter writes each
cycle (:meth:`~reactive_dsl.runtime.Interpreter.step`). It gives way before ``keep_visible``
(:data:`OVER_TARGET_PRIORITY`): a few millimetres of the clearance are worth less than the
image (measured, a hand turning back after a push dipped a corner towards the plane, the
row braked it at the price of the image rows and the target left the image).

The lowest point is chosen inside the compiled function (a chain of ``if_else`` over the
points' heights), so the row follows whichever corner is lowest as the hand turns; its
Jacobian and drift are those of a point fixed on the TCP frame:
``ṗ = v + ω × r``, ``p̈ = a + α × r + ω × (ω × r)`` with ``r = R o``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca

from reactive_dsl.compile.context import CompileContext
from reactive_dsl.compile.families.walls import WallConstraint
from reactive_dsl.control.qp import RowBlock

#: How far above the table top the hand's lowest point is kept, m.
SUPPORT_CLEARANCE_M = 0.005
#: How far above the target's top it is kept while the hand approaches from above, m: the
#: camera's estimate of the target's height was off by up to 10 mm with the ``within`` errors.
TARGET_CLEARANCE_M = 0.015
#: ℓ1 weight of the row over the target in the relaxed QP: after walls, the table and
#: ``keep_visible`` (10), before the task's speed and acceleration bounds (1).
OVER_TARGET_PRIORITY = 3.0


@dataclass(frozen=True)
class SupportSurface:
    """A horizontal surface under the hand, for :class:`SupportConstraint`.

    Attributes:
        top_z: Height of the surface (world z), m.
        points: Points of the hand's collision geometry in the TCP frame, m (each ``(x, y,
            z)``); an empty tuple constrains the TCP itself.
        clearance: Height above ``top_z`` the lowest point keeps, m.
        objects: ``(name, height)`` of the scene's objects: how far each one's top is above
            the position the perception reports for it (its body's origin), m. A program
            whose target is one of them keeps the hand above it while approaching it.
        target_clearance: Height above the target's top the lowest point keeps then, m.
    """

    top_z: float
    points: tuple[tuple[float, float, float], ...] = ()
    clearance: float = SUPPORT_CLEARANCE_M
    objects: tuple[tuple[str, float], ...] = ()
    target_clearance: float = TARGET_CLEARANCE_M


@dataclass(eq=False)
class SupportConstraint(WallConstraint):
    """``z(lowest hand point) >= top_z + clearance``: a wall on a point that moves on the hand."""

    points: tuple[tuple[float, float, float], ...] = ()
    top_z: float = 0.0

    def lowest_offset(self, rot: ca.SX) -> ca.SX:
        """The world-frame offset ``R o`` of the point lowest in world z, as SX (3, 1)."""
        pts = self.points or ((0.0, 0.0, 0.0),)
        best = rot @ ca.DM(pts[0])
        for o in pts[1:]:
            r = rot @ ca.DM(o)
            best = ca.if_else(r[2] < best[2], r, best)
        return best

    def plane(self, ctx: CompileContext) -> ca.SX:
        """Height of the plane the lowest point keeps above, as SX."""
        return ca.SX(self.value)

    def margin_expr(self, ctx: CompileContext) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        f = ctx.frame(self.body)
        r = self.lowest_offset(f.rot)
        Jv, Jw = f.jac[:3, :], f.jac[3:, :]
        w = Jw @ ctx.dq
        # z of v + ω × r: (ω × r)_z = ω_x r_y − ω_y r_x, linear in q̇ through J_ω
        row = Jv[2, :] + r[1] * Jw[0, :] - r[0] * Jw[1, :]
        p = f.pos[2] + r[2] - self.plane(ctx)
        dp = row @ ctx.dq
        a, alpha = f.dJdq[:3], f.dJdq[3:]
        drift = a[2] + (ca.cross(alpha, r) + ca.cross(w, ca.cross(w, r)))[2]
        return p, dp, drift, row

    def parameters(self) -> dict:
        return {
            "plane": f"z >= {self.value:g} m",
            "table_top_z_m": self.top_z,
            "body": f"lowest of {max(len(self.points), 1)} hand points",
            "brake_accel_m_s2": self.accel_max,
        }


@dataclass(eq=False)
class OverTargetConstraint(SupportConstraint):
    """``z(lowest hand point) >= over_target[1]`` while ``over_target[0]`` is on.

    The interpreter turns it on and sets the height (the target's estimated position plus
    ``target_top`` plus ``target_clearance``) while the hand approaches the target from above.
    """

    target_top: float = 0.0
    target_clearance: float = TARGET_CLEARANCE_M
    priority: float = OVER_TARGET_PRIORITY

    def plane(self, ctx: CompileContext) -> ca.SX:
        return ctx.layout.add("over_target", 2)[1]

    def blocks(self, ctx: CompileContext) -> list[RowBlock]:
        on = ctx.layout.add("over_target", 2)[0] > 0.5
        out = []
        for b in super().blocks(ctx):
            lb = ca.if_else(on, b.lb, -ca.inf)
            out.append(dataclasses.replace(b, lb=lb, priority=self.priority))
        return out

    def parameters(self) -> dict:
        return {
            "plane": (
                f"{self.target_clearance * 1e3:g} mm above the target's top "
                f"({self.target_top * 1e3:g} mm above its position), while approaching it"
            ),
            "body": f"lowest of {max(len(self.points), 1)} hand points",
            "brake_accel_m_s2": self.accel_max,
        }
