"""The arm's axis servos: which actuators drive the arm and the servo law they apply.

Every arm joint has an axis servo as on a real torque-controlled arm::

    tau = sat(tau_ff + Kp (q_ref(t) - q) + Kd (dq_ref - dq), +-tau_max)
    q_ref(t) = q_ref - dq_ref (t_k + dt - t),   t_k <= t < t_k + dt

i.e. ``q_ref`` is the set-point for the end of the period (the controller's ``q_{k+1}`` of
eq. (1)) and the servo walks up to it along the velocity reference inside the period (it
interpolates between 250 Hz set-points); ``dq_ref`` and ``tau_ff`` are held. (Advancing from
``q_ref`` instead would lead the arm by a whole period, i.e. add ``Kp dt q̇`` of
velocity-positive feedback: measured, it made joints run past their velocity limits.) MuJoCo
evaluates the law itself, at 1 kHz, inside its implicit integrator: the scene's arm actuators
are ``general`` with ``biastype="affine"``, ``biasprm = 0 -Kp -Kd`` and ``forcerange =
+-tau_max``, so ``ctrl = tau_ff + Kp q_ref(t) + Kd dq_ref``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from reactive_dsl.errors import RobotModelError

#: Name of the gripper's actuator (a position actuator on one finger), never an arm servo.
GRIPPER_ACTUATOR = "gripper"


class ArmServos:
    """The arm's actuators in ``data.ctrl`` and the servo law written into them.

    Args:
        mj: The ``mujoco`` module.
        m, d: Model and data (``ctrl`` and ``actuator_force`` are viewed, not copied).
        scene_path: For messages.
        kp, kd: Servo gains per joint (default: the model's ``biasprm``); written into the model.
        joints: The arm's joints in ``q`` order (default: every hinge actuator but the
            gripper's, in actuator order).

    Raises:
        RobotModelError: No hinge actuators, not contiguous, or not of the servo form.

    Attributes:
        n: Number of arm joints.
        joint_names: Arm joint names, in ``q`` order.
        joints: Joint ids, in ``q`` order.
        actuators: Actuator ids, in ``q`` order.
        qadr, dofadr: ``qpos``/``qvel`` addresses of the joints.
        tau_max, kp, kd: Torque limits (N m) and gains, ``(n,)``.
        ctrl, force: The arm's rows of ``data.ctrl`` and ``data.actuator_force`` (views when
            the actuators are contiguous and in joint order, else buffers).
    """

    def __init__(
        self,
        mj: Any,
        m: Any,
        d: Any,
        scene_path: str,
        kp: ArrayLike | None = None,
        kd: ArrayLike | None = None,
        joints: list[str] | None = None,
    ) -> None:
        if joints is None:  # every hinge actuator but the gripper, in actuator order
            arm = [
                a
                for a in range(m.nu)
                if m.actuator_trntype[a] == mj.mjtTrn.mjTRN_JOINT
                and m.jnt_type[m.actuator_trnid[a, 0]] == mj.mjtJoint.mjJNT_HINGE
                and mj.mj_id2name(m, mj.mjtObj.mjOBJ_ACTUATOR, a) != GRIPPER_ACTUATOR
            ]
            if not arm:
                raise RobotModelError(f"{scene_path}: no hinge-joint actuators (arm servos)")
        else:  # the given joints' actuators, in joint order
            arm = []
            for name in joints:
                j = mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, name)
                mine = [a for a in range(m.nu) if m.actuator_trntype[a] == mj.mjtTrn.mjTRN_JOINT
                        and m.actuator_trnid[a, 0] == j]  # fmt: skip
                if j < 0 or len(mine) != 1:
                    raise RobotModelError(
                        f"{scene_path}: joint '{name}' needs exactly one actuator (has {len(mine)})"
                    )
                arm.append(mine[0])
        for a in arm:
            name = mj.mj_id2name(m, mj.mjtObj.mjOBJ_ACTUATOR, a)
            ok = (
                m.actuator_gaintype[a] == mj.mjtGain.mjGAIN_FIXED
                and m.actuator_gainprm[a, 0] == 1.0
                and m.actuator_biastype[a] == mj.mjtBias.mjBIAS_AFFINE
                and m.actuator_biasprm[a, 0] == 0.0
                and abs(m.actuator_gear[a, 0]) == 1.0
                and not m.actuator_ctrllimited[a]
                and m.actuator_forcelimited[a]
            )
            if not ok:
                raise RobotModelError(
                    f"{scene_path}: actuator '{name}' is not an axis servo: expected "
                    '<general gainprm="1" biastype="affine" biasprm="0 -Kp -Kd" '
                    'forcerange="-tau_max tau_max"> with gear 1 and no ctrlrange (a published '
                    "model's actuators are converted when it is loaded with its ArmModel)"
                )
        self.actuators = np.array(arm)
        self.joints = [int(m.actuator_trnid[a, 0]) for a in arm]
        self.n = len(arm)
        self.joint_names = [mj.mj_id2name(m, mj.mjtObj.mjOBJ_JOINT, j) for j in self.joints]
        self.qadr = np.array([m.jnt_qposadr[j] for j in self.joints])
        self.dofadr = np.array([m.jnt_dofadr[j] for j in self.joints])
        self.tau_max = np.min(np.abs(m.actuator_forcerange[arm]), axis=1).astype(float)
        for name, gains, col in (("kp", kp, 1), ("kd", kd, 2)):
            if gains is not None:
                g = np.broadcast_to(np.asarray(gains, dtype=float), (self.n,))
                if np.any(g < 0) or not np.all(np.isfinite(g)):
                    raise ValueError(f"{name} must be finite and >= 0, got {g}")
                m.actuator_biasprm[arm, col] = -g
        self.kp = -m.actuator_biasprm[arm, 1].astype(float)
        self.kd = -m.actuator_biasprm[arm, 2].astype(float)
        self._d = d
        # Contiguous, ordered actuators (the usual case): views into MjData, nothing to copy.
        self._contiguous = arm == list(range(arm[0], arm[0] + len(arm)))
        if self._contiguous:
            act_slice = slice(arm[0], arm[-1] + 1)
            self.ctrl = d.ctrl[act_slice]
            self._force = d.actuator_force[act_slice]
        else:  # scattered: buffers copied to/from MjData (no allocation per cycle)
            self.ctrl = np.zeros(self.n)
            self._force = np.zeros(self.n)
        self._inc = np.zeros(self.n)
        self._tmp = np.zeros(self.n)
        self._dem = np.zeros(self.n)

    @property
    def force(self) -> np.ndarray:
        """The arm's actuator forces (after saturation) of the last substep, N m."""
        if not self._contiguous:
            np.take(self._d.actuator_force, self.actuators, out=self._force)
        return self._force

    def flush(self) -> None:
        """Write the command buffer into ``data.ctrl`` (a no-op for the usual views)."""
        if not self._contiguous:
            self._d.ctrl[self.actuators] = self.ctrl

    def hold(self, d: Any) -> None:
        """Hold the current pose: ``ctrl = g(q0) + Kp q0`` (so ``tau = g(q0)`` at rest)."""
        self.ctrl[:] = d.qfrc_bias[self.dofadr] + self.kp * d.qpos[self.qadr]
        self.flush()

    def command(
        self, q_ref: ArrayLike, dq_ref: ArrayLike, tau_ff: ArrayLike, substeps: int, h: float
    ) -> None:
        """Write the period's first-substep command; :meth:`advance` after each substep.

        Raises:
            ValueError: A non-finite command.
        """
        ctrl, inc, tmp = self.ctrl, self._inc, self._tmp
        kp = self.kp
        np.multiply(kp, q_ref, out=ctrl)
        np.multiply(self.kd, dq_ref, out=tmp)
        ctrl += tmp
        ctrl += tau_ff
        np.multiply(kp, dq_ref, out=inc)
        inc *= h
        # q_ref is where the joint should be at the END of the period (eq. (1): the controller
        # sends q_{k+1}); the servo's reference walks up to it along dq_ref.
        np.multiply(inc, substeps, out=tmp)
        ctrl -= tmp
        if not math.isfinite(ctrl @ inc):  # NaN or inf anywhere (or 1e154 overflow)
            raise ValueError("non-finite servo command (q_ref, dq_ref or tau_ff)")
        self.flush()

    def advance(self) -> None:
        """Walk the servo reference one physics substep along ``dq_ref``."""
        self.ctrl += self._inc
        self.flush()

    def demand_excess(self, d: Any) -> float:
        """Largest ``|demanded| - tau_max`` now, N m: the servo law (feed-forward plus PD terms)
        at the current state, before the actuator clips it (``ctrl - Kp q - Kd dq``)."""
        tmp, dem = self._tmp, self._dem
        np.take(d.qpos, self.qadr, out=tmp)
        tmp *= self.kp
        np.subtract(self.ctrl, tmp, out=dem)
        np.take(d.qvel, self.dofadr, out=tmp)
        tmp *= self.kd
        dem -= tmp
        np.abs(dem, out=dem)
        dem -= self.tau_max
        return float(dem.max())

    def torque_violation(self) -> bool:
        """Some servo demanded more than its limit in the last substep (and was clipped)."""
        return bool(np.any(np.abs(self.force) >= self.tau_max * (1.0 - 1e-9)))
