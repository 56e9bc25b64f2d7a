"""The robot's kinematics and dynamics as CasADi SX expressions of ``q`` and ``q̇``.

Built once from the same Pinocchio model :class:`~reactive_dsl.robot.Robot` uses, so that the
per-cycle quantities of Algorithm 1 (frame poses, world-aligned Jacobians, drifts ``J̇ q̇``,
``B``, ``h``, ``g`` and ``Cᵀ q̇``) can be compiled into the same CasADi functions as the
observer, the QP parameters and the output stage: one evaluation per cycle instead of dozens of
Pinocchio and numpy calls from Python (each ~1 µs). ``tests/robot/test_symbolic.py`` checks
every quantity against Pinocchio on random states.

Everything is expressed in world axes at the world origin (Featherstone's spatial algebra with
Pinocchio's ordering, linear part first), which keeps each recursion a plain sum:

- joint ``i``'s world motion subspace ``S_i`` (revolute: ``ω = R a``, ``v = p × ω``;
  prismatic: ``v = R a``);
- body velocities ``v_i = v_λ(i) + S_i q̇_i`` and accelerations at ``q̈ = 0``
  ``a_i = a_λ(i) + v_i × S_i q̇_i`` (the drift, eq. (1));
- composite inertias ``Ic_i = I_i + Σ Ic_child`` and ``B_jk = S_jᵀ Ic_k S_k`` for ``j`` in the
  support of ``k`` (CRBA), plus the rotor armature on the diagonal;
- ``h`` by RNEA, ``f_i = I_i (a_i − a_g) + v_i ×* I_i v_i``, ``τ_j = S_jᵀ Σ_{subtree(j)} f_i``;
- ``Cᵀ q̇ = ∂T/∂q`` with ``T = ½ q̇ᵀ B q̇`` (from ``B q̈ + C q̇ + g = τ`` and Lagrange's
  equations, for any ``C`` with ``Ḃ = C + Cᵀ``, which Pinocchio's is), by reverse-mode AD.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from reactive_dsl.errors import RobotModelError

__all__ = ["FrameExpr", "SymbolicRobot", "log3"]

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _joint_kind(joint) -> tuple[str, np.ndarray]:
    """``("R" | "P", axis in the joint frame)`` of a one-DOF revolute or prismatic joint."""
    name = joint.shortname()
    for kind, prefix in (("R", "JointModelR"), ("P", "JointModelP")):
        if name.startswith(prefix) and name[len(prefix) :] in _AXES:
            return kind, np.array(_AXES[name[len(prefix) :]])
    if name in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        axis = np.asarray(joint.extract().axis, dtype=float).reshape(3)
        return name[len("JointModel")], axis / np.linalg.norm(axis)
    raise RobotModelError(
        f"joint type {name} is not supported: the controller handles revolute and prismatic "
        "joints (MJCF hinge/slide, URDF revolute/prismatic)"
    )


def _rot(axis: np.ndarray, angle: ca.SX) -> ca.SX:
    """Rotation by ``angle`` about the unit ``axis`` (Rodrigues), as SX."""
    c, s = ca.cos(angle), ca.sin(angle)
    K = ca.SX(ca.skew(ca.DM(axis)))
    return ca.SX.eye(3) + s * K + (1 - c) * (K @ K)


def _cross(a: ca.SX, b: ca.SX) -> ca.SX:
    return ca.cross(a, b)


def _motion_cross(v: tuple[ca.SX, ca.SX], m: tuple[ca.SX, ca.SX]) -> tuple[ca.SX, ca.SX]:
    """Spatial motion cross product ``v × m`` (linear, angular)."""
    vl, w = v
    ml, mw = m
    return _cross(w, ml) + _cross(vl, mw), _cross(w, mw)


@dataclass(frozen=True)
class FrameExpr:
    """A frame's world pose, ``LOCAL_WORLD_ALIGNED`` Jacobian and drift, as SX.

    Attributes:
        pos: Origin in the world frame (3, 1), m.
        rot: World-from-frame rotation (3, 3).
        jac: ``[linear; angular]`` Jacobian at the frame origin in world axes (6, n).
        drift: Classical acceleration of the frame at ``q̈ = 0``, ``J̇ q̇`` (6, 1).
    """

    pos: ca.SX
    rot: ca.SX
    jac: ca.SX
    drift: ca.SX


class _Inertia:
    """A spatial inertia in world coordinates: mass, first moment ``h = m c``, ``I_O``."""

    def __init__(self, mass: ca.SX, h: ca.SX, I_O: ca.SX) -> None:
        self.mass, self.h, self.I_O = mass, h, I_O

    def __add__(self, other: _Inertia) -> _Inertia:
        return _Inertia(self.mass + other.mass, self.h + other.h, self.I_O + other.I_O)

    def apply(self, v: tuple[ca.SX, ca.SX]) -> tuple[ca.SX, ca.SX]:
        """Momentum ``I v`` of motion ``v = (v_O, ω)``: ``(m v − h × ω, h × v + I_O ω)``."""
        vl, w = v
        return self.mass * vl - _cross(self.h, w), _cross(self.h, vl) + self.I_O @ w


class SymbolicRobot:
    """SX kinematics and dynamics of a Pinocchio model of revolute and prismatic joints.

    Args:
        model: The Pinocchio model (``nq == nv``, one DOF per joint).
        q: Joint position symbol (n, 1).
        dq: Joint velocity symbol (n, 1).

    Raises:
        RobotModelError: A joint that is neither revolute nor prismatic.
    """

    def __init__(self, model: pin.Model, q: ca.SX, dq: ca.SX) -> None:
        self.model = model
        self.n = int(model.nv)
        self.q, self.dq = q, dq
        njoints = model.njoints
        self._R: list[ca.SX] = [ca.SX.eye(3)] * njoints
        self._p: list[ca.SX] = [ca.SX.zeros(3, 1)] * njoints
        self._S: list[tuple[ca.SX, ca.SX]] = [None] * njoints  # type: ignore[list-item]
        self._v: list[tuple[ca.SX, ca.SX]] = [(ca.SX.zeros(3, 1), ca.SX.zeros(3, 1))] * njoints
        self._a: list[tuple[ca.SX, ca.SX]] = list(self._v)
        self._idx = [0] * njoints
        self._support: list[list[int]] = [[] for _ in range(njoints)]
        for i in range(1, njoints):
            jm = model.joints[i]
            if jm.nv != 1 or jm.nq != 1:
                raise RobotModelError(f"joint {model.names[i]} has {jm.nv} DOF; one is supported")
            kind, axis = _joint_kind(jm)
            k = self._idx[i] = jm.idx_v
            lam = model.parents[i]
            pl = model.jointPlacements[i]
            R = self._R[lam] @ ca.SX(pl.rotation)
            p = self._p[lam] + self._R[lam] @ ca.SX(pl.translation)
            a_w = R @ ca.SX(axis)  # the joint axis in world axes (fixed w.r.t. the parent)
            if kind == "R":
                S = (_cross(p, a_w), a_w)
                R = R @ _rot(axis, q[k])
            else:
                S = (a_w, ca.SX.zeros(3, 1))
                p = p + a_w * q[k]
            self._R[i], self._p[i], self._S[i] = R, p, S
            Sdq = (S[0] * dq[k], S[1] * dq[k])
            v = (self._v[lam][0] + Sdq[0], self._v[lam][1] + Sdq[1])
            c = _motion_cross(v, Sdq)
            self._v[i] = v
            self._a[i] = (self._a[lam][0] + c[0], self._a[lam][1] + c[1])
            self._support[i] = [*self._support[lam], i]
        self._inertia = [self._world_inertia(i) for i in range(njoints)]
        self._gravity = ca.SX(np.asarray(model.gravity.linear, dtype=float))

    # ------------------------------------------------------------------ kinematics
    def _world_inertia(self, i: int) -> _Inertia:
        Y = self.model.inertias[i]
        R, p = self._R[i], self._p[i]
        c = p + R @ ca.SX(np.asarray(Y.lever, dtype=float))
        m = float(Y.mass)
        Ic = R @ ca.SX(np.asarray(Y.inertia, dtype=float)) @ R.T
        I_O = Ic + m * (ca.dot(c, c) * ca.SX.eye(3) - c @ c.T)
        return _Inertia(ca.SX(m), m * c, I_O)

    def frame(self, frame_id: int) -> FrameExpr:
        """Pose, world-aligned Jacobian and drift of Pinocchio frame ``frame_id``."""
        fr = self.model.frames[frame_id]
        j = fr.parentJoint
        R = self._R[j] @ ca.SX(fr.placement.rotation)
        p = self._p[j] + self._R[j] @ ca.SX(fr.placement.translation)
        J = ca.SX.zeros(6, self.n)
        for i in self._support[j]:
            Sv, Sw = self._S[i]
            col = self._idx[i]
            J[:3, col] = Sv + _cross(Sw, p)  # the point's velocity: v_O + ω × p
            J[3:, col] = Sw
        v, w = self._v[j]
        a, dw = self._a[j]
        v_p = v + _cross(w, p)
        drift = ca.vertcat(a + _cross(dw, p) + _cross(w, v_p), dw)
        return FrameExpr(p, R, J, drift)

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self) -> ca.SX:
        """Joint-space inertia ``B(q)`` (CRBA) with the rotor armature, (n, n)."""
        model, n = self.model, self.n
        njoints = model.njoints
        composite = list(self._inertia)
        for i in range(njoints - 1, 0, -1):
            lam = model.parents[i]
            if lam > 0:
                composite[lam] = composite[lam] + composite[i]
        B = ca.SX.zeros(n, n)
        for k in range(1, njoints):
            F = composite[k].apply(self._S[k])
            ck = self._idx[k]
            for j in self._support[k]:
                Sv, Sw = self._S[j]
                B[self._idx[j], ck] = ca.dot(Sv, F[0]) + ca.dot(Sw, F[1])
                B[ck, self._idx[j]] = B[self._idx[j], ck]
        return B + ca.diag(ca.SX(np.asarray(model.armature, dtype=float)))

    def _rnea(self, with_velocity: bool) -> ca.SX:
        """``τ`` at ``q̈ = 0`` with gravity; without velocity terms when ``with_velocity`` is
        False (then ``g(q)``)."""
        model, n = self.model, self.n
        njoints = model.njoints
        g = self._gravity
        f: list[tuple[ca.SX, ca.SX]] = [(ca.SX.zeros(3, 1), ca.SX.zeros(3, 1))] * njoints
        for i in range(1, njoints):
            Y = self._inertia[i]
            if with_velocity:
                v = self._v[i]
                acc = (self._a[i][0] - g, self._a[i][1])
                fa = Y.apply(acc)
                hv = Y.apply(v)
                # v ×* (I v) = (ω × f, ω × n + v × f)
                vl, w = v
                fi = (fa[0] + _cross(w, hv[0]), fa[1] + _cross(w, hv[1]) + _cross(vl, hv[0]))
            else:
                fi = Y.apply((-g, ca.SX.zeros(3, 1)))
            f[i] = fi
        tau = ca.SX.zeros(n, 1)
        for i in range(njoints - 1, 0, -1):
            Sv, Sw = self._S[i]
            tau[self._idx[i]] = ca.dot(Sv, f[i][0]) + ca.dot(Sw, f[i][1])
            lam = model.parents[i]
            if lam > 0:
                f[lam] = (f[lam][0] + f[i][0], f[lam][1] + f[i][1])
        return tau

    def nonlinear_effects(self) -> ca.SX:
        """``h(q, q̇) = C(q, q̇) q̇ + g(q)`` (RNEA at ``q̈ = 0``), (n, 1)."""
        return self._rnea(with_velocity=True)

    def gravity(self) -> ca.SX:
        """``g(q)``, (n, 1)."""
        return self._rnea(with_velocity=False)

    def coriolis_transpose_dq(self) -> ca.SX:
        """``C(q, q̇)ᵀ q̇ = ∂T/∂q``, ``T = ½ Σ v_iᵀ I_i v_i`` (the observer's term), (n, 1)."""
        T = 0
        for i in range(1, self.model.njoints):
            v = self._v[i]
            hv = self._inertia[i].apply(v)
            T = T + 0.5 * (ca.dot(v[0], hv[0]) + ca.dot(v[1], hv[1]))
        return ca.gradient(T, self.q)


def log3(R: ca.SX) -> ca.SX:
    """Rotation vector ``r`` with ``exp(r) = R`` (angle in ``[0, π]``), as SX (3, 1).

    Away from ``π`` from the skew part, ``r = θ / (2 sin θ) · vee(R − Rᵀ)`` (with its series
    below 1e-4 rad); within 1e-3 rad of ``π`` from the symmetric part, ``|r_i| = θ √((R_ii −
    cos θ) / (1 − cos θ))`` with the signs of the skew part (as ``pin.log3``).
    """
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    cos_t = ca.fmin(ca.fmax(0.5 * (tr - 1), -1.0), 1.0)
    theta = ca.acos(cos_t)
    vee = ca.vertcat(R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1])
    sin_t = ca.sin(theta)
    small = theta < 1e-4
    k = ca.if_else(small, 0.5 + theta * theta / 12.0, theta / (2 * ca.fmax(sin_t, 1e-12)))
    r_skew = k * vee
    denom = ca.fmax(1 - cos_t, 1e-12)
    mags = [theta * ca.sqrt(ca.fmax((R[i, i] - cos_t) / denom, 0.0)) for i in range(3)]

    # signs: the largest component takes the sign of the skew part (+ at exactly π, where r
    # and −r are the same rotation); the others follow from the symmetric off-diagonals
    # R_ij + R_ji = 2 (1 − cos θ) â_i â_j
    def signed(i: int) -> ca.SX:
        si = ca.if_else(vee[i] >= 0, 1.0, -1.0)
        comps = []
        for j in range(3):
            if j == i:
                comps.append(si * mags[j])
            else:
                sj = ca.if_else(R[i, j] + R[j, i] >= 0, 1.0, -1.0)
                comps.append(si * sj * mags[j])
        return ca.vertcat(*comps)

    r0, r1, r2 = signed(0), signed(1), signed(2)
    first = ca.logic_and(mags[0] >= mags[1], mags[0] >= mags[2])
    r_pi = ca.if_else(first, r0, ca.if_else(mags[1] >= mags[2], r1, r2))
    return ca.if_else(theta > np.pi - 1e-3, r_pi, r_skew)
