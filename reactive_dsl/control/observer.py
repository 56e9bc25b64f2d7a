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

import casadi as ca
import numpy as np

from reactive_dsl.control.qp import BoundFunction

#: Observer bandwidth ``K``, 1/s, and damping of the wrench's least-squares solve (defaults).
OBSERVER_GAIN = 80.0
OBSERVER_DAMPING = 1e-3


def observer_step(
    M: ca.SX,
    CTdq: ca.SX,
    g: ca.SX,
    dq: ca.SX,
    tau: ca.SX,
    fric: ca.SX,
    J: ca.SX,
    p0: ca.SX,
    integral: ca.SX,
    residual: ca.SX,
    Ts: float,
    gain: float,
    damping: float,
) -> tuple[ca.SX, ca.SX, ca.SX]:
    """One observer step as SX: ``(r_k, Σ_k, [f; m])`` from the module docstring's formulas.

    Args:
        M: ``B(q)`` (n, n). CTdq: ``C(q, q̇)ᵀ q̇`` (n, 1). g: ``g(q)``. dq: ``q̇``.
        tau: Motor torques. fric: Friction model ``τ_f(q̇)``. J: TCP Jacobian (6, n).
        p0: Momentum at the start. integral: ``Σ`` so far. residual: ``r_{k−1}``.
        Ts, gain, damping: Period, bandwidth ``K`` and least-squares damping.
    """
    known = CTdq + tau - g - fric + residual
    integ_new = integral + Ts * known
    resid_new = gain * (M @ dq - p0 - integ_new)
    A = J @ J.T + damping * ca.SX.eye(6)
    return resid_new, integ_new, ca.solve(A, J @ resid_new)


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

    def __init__(
        self, robot, Ts: float, gain: float = OBSERVER_GAIN, damping: float = OBSERVER_DAMPING
    ) -> None:
        n = robot.n
        self.robot = robot
        self.Ts = float(Ts)
        self.gain = float(gain)
        self.damping = float(damping)
        self.residual = np.zeros(n)
        self.wrench = np.zeros(6)
        self._integral = np.zeros(n)
        self._p0 = np.zeros(n)
        self._fric = np.zeros(n)
        self._build(n)
        self._started = False

    def _build(self, n: int) -> None:
        """One CasADi Function for a whole observer step, called through its zero-copy buffer.

        Inputs are bound to preallocated arrays (the robot's ``M``, ``C``, ``g`` and private
        copies of the cycle's data); numpy matrices are row-major, CasADi's column-major, so
        the bound ``C`` reads as ``Cᵀ`` and the bound ``(6, n)`` Jacobian as ``Jᵀ`` — exactly
        what the formulas need. (Fifteen numpy calls per cycle cost ~3x more.)
        """
        r = self.robot
        M = ca.SX.sym("M", n, n)  # symmetric: its transpose is itself
        CT = ca.SX.sym("CT", n, n)
        g, dq, tau, fric = (ca.SX.sym(nm, n) for nm in ("g", "dq", "tau", "fric"))
        JT = ca.SX.sym("JT", n, 6)
        p0, integ, resid = (ca.SX.sym(nm, n) for nm in ("p0", "integral", "residual"))
        resid_new, integ_new, w = observer_step(
            M, CT @ dq, g, dq, tau, fric, JT.T, p0, integ, resid, self.Ts, self.gain, self.damping
        )
        fn = ca.Function(
            "momentum_observer",
            [M, CT, g, dq, tau, fric, JT, p0, integ, resid],
            [resid_new, integ_new, w],
        )
        self._fn = BoundFunction(fn)
        self._dq = np.zeros(n)
        self._tau = np.zeros(n)
        self._jac = np.zeros((6, n))
        self._resid_out = np.zeros(n)
        self._integ_out = np.zeros(n)
        for i, arr in enumerate(
            [r.M, r.C, r.g, self._dq, self._tau, self._fric, self._jac, self._p0,
             self._integral, self.residual]
        ):  # fmt: skip
            self._fn.arg(i, arr.reshape(-1) if arr.ndim > 1 else arr)
        self._fn.res(0, self._resid_out)
        self._fn.res(1, self._integ_out)
        self._fn.res(2, self.wrench)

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
        self._dq[:] = dq
        if not self._started:
            self._started = True
            np.matmul(r.M, dq, out=self._p0)
            self._integral[:] = 0.0
            self.residual[:] = 0.0
            self.wrench[:] = 0.0
            return self.wrench
        self._tau[:] = tau
        if friction is None:
            r.friction_torque_into(dq, self._fric)
        else:
            self._fric[:] = friction
        self._jac[:] = jac
        self._fn.trigger()
        self.residual[:] = self._resid_out
        self._integral[:] = self._integ_out
        return self.wrench
