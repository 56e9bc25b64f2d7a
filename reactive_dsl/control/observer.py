"""Sensorless external-force estimate: the generalised-momentum observer (De Luca & Mattone 2005).

The arm's dynamics (1) with friction and an external joint torque ``τ_ext``::

    B(q) q̈ + C(q, q̇) q̇ + g(q) + τ_f(q̇) = τ + τ_ext

give, for the generalised momentum ``p = B q̇`` and ``Ḃ = C + Cᵀ``,
``ṗ = τ + τ_ext + Cᵀ q̇ − g − τ_f``. The observer integrates the known part and feeds back
its own residual::

    r_k = K (p_k − p_0 − Σ_j Ts (τ_j + Cᵀ_j q̇_j − g_j − τ_f,j + r_{j−1}))

so ``ṙ = K (τ_ext − r)``: ``r`` is ``τ_ext`` through a first-order filter of bandwidth ``K``,
using only the motor torques and the measured ``q, q̇`` (no force sensor, no acceleration).
The TCP force is then the least-squares solution of ``Jᵀ [f; m] = r`` (``J`` the TCP's
``(6, n)`` world-aligned Jacobian), damped near singularities.
"""

from __future__ import annotations

import cv2
import numpy as np


class MomentumObserver:
    """Estimates ``τ_ext`` and the TCP wrench from motor torques and joint measurements.

    Args:
        robot: A :class:`~reactive_dsl.robot.Robot` (its ``M``, ``C``, ``g`` and friction).
        Ts: Sampling time, s.
        gain: Observer bandwidth ``K`` per joint, 1/s (larger: faster, noisier).
        damping: Damping of the least-squares wrench solve (N m units).

    Attributes:
        residual: Estimated external joint torque ``r ≈ τ_ext``, ``(n,)`` N m.
        wrench: Estimated TCP wrench ``[f; m]`` in world axes, ``(6,)`` N and N m.
    """

    def __init__(self, robot, Ts: float, gain: float = 80.0, damping: float = 1e-3) -> None:
        n = robot.n
        self.robot = robot
        self.Ts = float(Ts)
        self.gain = float(gain)
        self.damping = float(damping)
        self.residual = np.zeros(n)
        self.wrench = np.zeros(6)
        self._integral = np.zeros(n)
        self._p0 = np.zeros(n)
        self._p = np.zeros(n)
        self._known = np.zeros(n)
        self._fric = np.zeros(n)
        self._A = np.zeros((6, 6))
        self._b = np.zeros((6, 1))
        self._w = np.zeros((6, 1))
        self._started = False

    def reset(self) -> None:
        self._started = False
        self.residual[:] = 0.0
        self.wrench[:] = 0.0

    def update(
        self,
        dq: np.ndarray,
        tau: np.ndarray,
        jac: np.ndarray,
        friction: np.ndarray | None = None,
    ) -> np.ndarray:
        """One observer step at the state of the robot's last ``update(q, dq)``.

        Args:
            dq: Measured joint velocities, ``(n,)`` rad/s.
            tau: Motor torques applied over the last cycle, ``(n,)`` N m.
            jac: The TCP's ``(6, n)`` Jacobian at this state.
            friction: The friction model's torque at ``dq`` if the caller has it already.

        Returns:
            :attr:`wrench` (updated in place).
        """
        r = self.robot
        r.update_dynamics_terms()
        np.matmul(r.M, dq, out=self._p)
        if not self._started:
            self._started = True
            self._p0[:] = self._p
            self._integral[:] = 0.0
            self.residual[:] = 0.0
            self.wrench[:] = 0.0
            return self.wrench
        k = self._known
        np.matmul(r.C.T, dq, out=k)
        k += tau
        k -= r.g
        k -= r.friction_torque_into(dq, self._fric) if friction is None else friction
        k += self.residual
        self._integral += self.Ts * k
        np.subtract(self._p, self._p0, out=self.residual)
        self.residual -= self._integral
        self.residual *= self.gain
        # Least squares J^T w = r, damped: w = J (J^T J + λ I)^-1 r would be n x n; use the
        # 6 x 6 normal equations of min |J^T w - r|^2 + λ|w|^2 instead.
        A = self._A
        np.matmul(jac, jac.T, out=A)
        A.flat[::7] += self.damping  # the diagonal
        np.matmul(jac, self.residual, out=self._b[:, 0])
        # OpenCV's Cholesky solve: the normal matrix is SPD; ~3x cheaper than numpy's here
        cv2.solve(A, self._b, self._w, cv2.DECOMP_CHOLESKY)
        self.wrench[:] = self._w[:, 0]
        return self.wrench
