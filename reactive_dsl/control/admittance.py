"""Mass-damper admittance on the task reference, eqs. (13)–(14), with the anti-windup reset.

The filter turns an external force ``μ`` at the TCP into a deviation ``(Δx, Δẋ)`` of the
reference the QP tracks, so the arm yields to a push like a mass ``M`` with damping ``D``
(paper: ``M = I``, ``D = 20 I``). Because the trajectory generator re-plans every cycle from the
*measured* state, the deviation the robot already made is part of that state; the filter only
has to add the deviation of the next cycle, ``Ts Δẋ_k + ½ Ts² Δẍ_k`` and ``Δẋ_{k+1}``, to
``(x^ref_{k+1}, ẋ^ref_{k+1})`` (eq. (14)).

Anti-windup (section 4.2): when constraints stop the TCP from following the filtered reference,
``Δẋ`` is reset from what the robot was commanded to do, ``Δẋ_{k+1} = ẋ_{k+1} − ẋ^ref_{k+1}``,
so the filter never accumulates a velocity the robot cannot have.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def admittance_step(
    force: ca.SX, dx: ca.SX, inv_mass: np.ndarray, damping: np.ndarray, Ts: float
) -> tuple[ca.SX, ca.SX, ca.SX]:
    """Eq. (13) for one cycle: ``(Ts Δẋ_k + ½ Ts² Δẍ_k, Δẋ_{k+1}, Δẍ_k)`` as SX.

    ``Δẍ_k = M⁻¹ (μ_k − D Δẋ_k)``; eq. (14) adds the first to ``x^ref_{k+1}`` and the second
    to ``ẋ^ref_{k+1}``.
    """
    ddx = ca.DM(inv_mass) * (force - ca.DM(damping) * dx)
    return Ts * dx + (0.5 * Ts * Ts) * ddx, dx + Ts * ddx, ddx


def admittance_limit(dx: ca.SX, dx_next: ca.SX, dx_ref_plan: ca.SX) -> ca.SX:
    """The anti-windup: ``Δẋ`` moved towards ``ẋ_{k+1} − ẋ^ref_{k+1}`` within ``[min(Δẋ, 0),
    max(Δẋ, 0)]`` per axis (see :meth:`Admittance.anti_windup`), as SX."""
    achieved = dx_next - dx_ref_plan
    return ca.fmin(ca.fmax(achieved, ca.fmin(dx, 0)), ca.fmax(dx, 0))


class Admittance:
    """Discrete mass-damper filter of eq. (13) over ``dim`` task axes (diagonal M and D).

    Evaluates :func:`admittance_step` and :func:`admittance_limit` (the interpreter compiles
    the same two formulas into its cycle functions).

    Args:
        mass: ``M`` per axis (kg for forces), scalar or ``(dim,)``, > 0.
        damping: ``D`` per axis (N s/m), scalar or ``(dim,)``, ≥ 0.
        Ts: Sampling time, s.
        dim: Number of axes (3: TCP position).

    Attributes:
        dx: Current deviation velocity ``Δẋ_k``, ``(dim,)``.
        ddx: Deviation acceleration of the last update, ``(dim,)``.
    """

    def __init__(self, mass, damping, Ts: float, dim: int = 3) -> None:
        m = np.broadcast_to(np.asarray(mass, dtype=float), (dim,)).copy()
        d = np.broadcast_to(np.asarray(damping, dtype=float), (dim,)).copy()
        if not (np.all(m > 0) and np.all(d >= 0) and Ts > 0):
            raise ValueError("admittance needs mass > 0, damping >= 0 and Ts > 0")
        self.inv_mass = 1.0 / m
        self.damping = d
        self.Ts = float(Ts)
        self.dim = dim
        self.dx = np.zeros(dim)
        self.ddx = np.zeros(dim)
        f, v, vn, vp = (ca.SX.sym(nm, dim) for nm in ("force", "dx", "dx_next", "dx_plan"))
        self._step = ca.Function(
            "admittance_step", [f, v], list(admittance_step(f, v, self.inv_mass, d, self.Ts))
        )
        self._limit = ca.Function("admittance_limit", [v, vn, vp], [admittance_limit(v, vn, vp)])

    def reset(self) -> None:
        """Back to rest (no deviation)."""
        self.dx[:] = 0.0
        self.ddx[:] = 0.0

    def update(self, force: np.ndarray, x_ref: np.ndarray, dx_ref: np.ndarray) -> None:
        """Advance (13) by one cycle under ``force`` and shift the reference in place (14).

        Args:
            force: External force ``μ_k`` at the TCP, ``(dim,)`` (N).
            x_ref: Planned position one cycle ahead, modified in place, ``(dim,)``.
            dx_ref: Planned velocity one cycle ahead, modified in place, ``(dim,)``.
        """
        shift, dx_new, ddx = self._step(np.asarray(force, dtype=float), self.dx)
        self.ddx[:] = np.asarray(ddx).ravel()
        self.dx[:] = np.asarray(dx_new).ravel()
        x_ref += np.asarray(shift).ravel()
        dx_ref += self.dx

    def anti_windup(self, dx_next: np.ndarray, dx_ref_plan: np.ndarray) -> None:
        """Limit ``Δẋ_{k+1}`` to the deviation the robot really makes, ``ẋ_{k+1} − ẋ^ref_{k+1}``.

        Per axis, ``Δẋ`` is moved towards the achieved deviation but never past zero or beyond
        its own value: it shrinks when constraints stop the TCP (the section 4.2 reset), and a
        tracking error in an axis the filter does not drive creates no deviation there. (The
        literal reset ``Δẋ = ẋ_{k+1} − ẋ^ref_{k+1}`` on every axis fed such errors back into the
        reference: measured, it let the TCP drift at the velocity bound under a push.)

        Args:
            dx_next: Task velocity the QP's solution gives at ``k+1`` (eq. (5)), ``(dim,)``.
            dx_ref_plan: The planner's ``ẋ^ref_{k+1}`` *before* the filter shifted it.
        """
        out = self._limit(self.dx, np.asarray(dx_next, dtype=float), np.asarray(dx_ref_plan))
        self.dx[:] = np.asarray(out).ravel()
