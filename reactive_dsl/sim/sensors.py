"""What the arm measures: joint encoders, joint velocities, motor torques, gripper opening.

Read from the scene's sensors (``jointpos``, ``jointvel``, ``actuatorfrc``) where it has them,
else from the state itself, with optional seeded Gaussian noise on ``q``/``dq``; never MuJoCo's
contact or constraint forces.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass
class Measured:
    """What the robot measures at time ``t`` (the arm's sensors only).

    The arrays are preallocated and **overwritten by the next** :meth:`Sim.step` or
    :meth:`Sim.reset`; use :meth:`copy` to keep one.

    Attributes:
        t: Time, s.
        q: Joint positions, shape ``(n,)``, rad (encoders, plus noise if configured).
        dq: Joint velocities, shape ``(n,)``, rad/s (plus noise if configured).
        tau: Motor torques actually applied, shape ``(n,)``, N m: the servo's output after
            saturation, during the last physics substep. Never contact forces.
        gripper: Gripper opening (distance between the fingers), m.
    """

    t: float
    q: FloatArray
    dq: FloatArray
    tau: FloatArray
    gripper: float

    def copy(self) -> Measured:
        """An independent copy (the arrays of the one :meth:`Sim.step` returns are reused)."""
        return Measured(self.t, self.q.copy(), self.dq.copy(), self.tau.copy(), self.gripper)


def as_slice(idx: NDArray[np.int_]) -> slice | NDArray[np.int_]:
    """A slice for contiguous indices (a view, no gather), else the indices themselves."""
    if idx.size and np.all(np.diff(idx) == 1):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx


class ArmSensors:
    """Sensor addresses for ``q``, ``dq``, ``tau`` and the fingers, and the reading of them.

    Args:
        mj: The ``mujoco`` module.
        m: The model.
        joints, actuators: Arm joint and actuator ids, in ``q`` order.
        qadr, dofadr: The joints' ``qpos``/``qvel`` addresses (used without sensors).
        finger_joints, finger_qadr: The gripper's finger joints and their ``qpos`` addresses.

    Attributes:
        complete: Every quantity has a sensor (else all are read from the state).
    """

    def __init__(
        self,
        mj: Any,
        m: Any,
        joints: list[int],
        actuators: NDArray[np.int_],
        qadr: NDArray[np.int_],
        dofadr: NDArray[np.int_],
        finger_joints: list[int],
        finger_qadr: NDArray[np.int_],
    ) -> None:
        S = mj.mjtSensor

        def adr(kind: int, obj: int) -> int:
            for s in range(m.nsensor):
                if m.sensor_type[s] == kind and m.sensor_objid[s] == obj and m.sensor_dim[s] == 1:
                    return int(m.sensor_adr[s])
            return -1

        s_q = np.array([adr(S.mjSENS_JOINTPOS, j) for j in joints])
        s_dq = np.array([adr(S.mjSENS_JOINTVEL, j) for j in joints])
        s_tau = np.array([adr(S.mjSENS_ACTUATORFRC, a) for a in actuators])
        s_finger = np.array([adr(S.mjSENS_JOINTPOS, j) for j in finger_joints])
        self.complete = bool(
            np.all(s_q >= 0) and np.all(s_dq >= 0) and np.all(s_tau >= 0) and np.all(s_finger >= 0)
        )
        self._r_q, self._r_dq, self._r_tau = (as_slice(a) for a in (s_q, s_dq, s_tau))
        self._s_finger = [int(a) for a in s_finger]
        self._qadr, self._dofadr = qadr, dofadr
        self._finger_qadr = finger_qadr
        self._has_fingers = bool(finger_joints)
        self._noise = np.zeros(len(joints))

    def read(self, meas: Measured, d: Any, act_force: FloatArray) -> None:
        """Fill ``meas`` (not ``t``) from the sensors, or from the state without them."""
        if self.complete:
            s = d.sensordata
            meas.q[:] = s[self._r_q]
            meas.dq[:] = s[self._r_dq]
            meas.tau[:] = s[self._r_tau]
            meas.gripper = sum(float(s[a]) for a in self._s_finger)
        else:  # a scene without sensors: the same quantities from the state
            np.take(d.qpos, self._qadr, out=meas.q)
            np.take(d.qvel, self._dofadr, out=meas.dq)
            meas.tau[:] = act_force
            meas.gripper = float(d.qpos[self._finger_qadr].sum()) if self._has_fingers else 0.0

    def add_noise(self, meas: Measured, rng: np.random.Generator, q_std: float, dq_std: float):
        """Add seeded Gaussian noise to ``meas.q`` and ``meas.dq`` (in place)."""
        if q_std > 0.0:
            rng.standard_normal(out=self._noise)
            self._noise *= q_std
            meas.q += self._noise
        if dq_std > 0.0:
            rng.standard_normal(out=self._noise)
            self._noise *= dq_std
            meas.dq += self._noise
