"""One-step residuals of the robust quantities: what the error boxes of section 5 must cover.

For a scalar ``p(q)`` with the controller's nominal model, the robust bound (22) assumes the
real next state lies in ``A π̂_k + B p̈_k ⊕ A𝒟 ⊕ 𝒱`` (eq. (20)), where ``π̂_k = (p̂, ṗ̂)`` is what
the controller measured and ``p̈_k = J_p u_k + J̇_p q̇`` what it commanded. From a run's trace
(measured and true joint states, commanded ``u``) this module measures, per cycle:

* the measurement error ``Δ_k = π̂_k − π_k`` (encoders, through the nominal kinematics),
* the model error ``v_k = π_{k+1} − (A π_k + B p̈_k)`` (plant parameters, payload, pushes,
  friction, the servo's tracking), and
* the whole one-step residual ``r_{k+1} = π_{k+1} − (A π̂_k + B p̈_k)`` = ``A Δ ⊕ v`` realised,

for every wall (position of the constrained frame along the wall's normal) and every joint.
A box ``(δp, δṗ, v_p, v_ṗ)`` covers the cycle when ``|r_p| ≤ δp + Ts δṗ + v_p`` and
``|r_ṗ| ≤ δṗ + v_ṗ`` (the upper corner the closed form of (22) shifts by).

The kinematics are the nominal model's at both the measured and the true joint state (the
plant's link geometry is exact; its inertial parameters are not), so ``π_k`` is the true
state of the frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

#: Skip the first cycles: the controller starts from rest and its first commands are exact.
SKIP_CYCLES = 2


@dataclass
class Residual:
    """Residual statistics of one robust quantity over a run (units of ``p``: m or rad).

    Attributes:
        name: What it is (``wall y>=0.2 [tcp]``, ``joint 3``).
        delta_p, delta_dp: Largest measurement error on ``p`` and ``ṗ``.
        v_p, v_dp: Largest model error on the next ``p`` and ``ṗ``.
        r_p, r_dp: Largest one-step residual on the next ``p`` and ``ṗ``.
        r_p_p99, r_dp_p99: Their 99th percentiles.
        cycles: Cycles measured.
    """

    name: str
    delta_p: float
    delta_dp: float
    v_p: float
    v_dp: float
    r_p: float
    r_dp: float
    r_p_p99: float
    r_dp_p99: float
    cycles: int

    def as_dict(self) -> dict[str, Any]:
        return {k: (round(v, 9) if isinstance(v, float) else v) for k, v in self.__dict__.items()}


def _stats(name: str, meas: np.ndarray, true: np.ndarray, acc: np.ndarray, Ts: float):
    """``meas``/``true``: ``(K, 2)`` arrays of ``(p, ṗ)``; ``acc``: ``(K,)`` commanded p̈."""
    A = np.array([[1.0, Ts], [0.0, 1.0]])
    B = np.array([0.5 * Ts * Ts, Ts])
    s = slice(SKIP_CYCLES, len(acc) - 1)
    delta = meas[s] - true[s]
    nxt = true[SKIP_CYCLES + 1 :]
    v = nxt - (true[s] @ A.T + np.outer(acc[s], B))
    r = nxt - (meas[s] @ A.T + np.outer(acc[s], B))
    if len(r) == 0:
        z = 0.0
        return Residual(name, z, z, z, z, z, z, z, z, 0), r
    ab = np.abs
    return (
        Residual(
            name,
            float(ab(delta[:, 0]).max()),
            float(ab(delta[:, 1]).max()),
            float(ab(v[:, 0]).max()),
            float(ab(v[:, 1]).max()),
            float(ab(r[:, 0]).max()),
            float(ab(r[:, 1]).max()),
            float(np.percentile(ab(r[:, 0]), 99)),
            float(np.percentile(ab(r[:, 1]), 99)),
            len(r),
        ),
        r,
    )


def covered_share(r: np.ndarray, box: tuple[float, float, float, float], Ts: float) -> float:
    """Share of one-step residuals ``r`` ``(K, 2)`` inside the corner of box ``(δp, δṗ, v_p,
    v_ṗ)``: ``|r_p| ≤ δp + Ts δṗ + v_p`` and ``|r_ṗ| ≤ δṗ + v_ṗ``."""
    if len(r) == 0:
        return 1.0
    dp, ddp, vp, vdp = box
    ok = (np.abs(r[:, 0]) <= dp + Ts * ddp + vp) & (np.abs(r[:, 1]) <= ddp + vdp)
    return float(ok.mean())


def wall_series(trace: Any, robot: Any, wall: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(measured (K, 2), true (K, 2), commanded p̈ (K,))`` of one wall's signed distance."""
    q, dq, u = trace["q"], trace["dq"], trace["u"]
    qt, dqt = trace["q_true"], trace["dq_true"]
    K = len(q)
    i = robot.frame_index(wall.body)
    sel = robot.frame_selection([wall.body])
    a = "xyz".index(wall.axis)
    meas, true, acc = np.zeros((K, 2)), np.zeros((K, 2)), np.zeros(K)
    for k in range(K):
        robot.update(q[k], dq[k], sel)
        row = wall.sign * robot.jac[i, a]
        meas[k] = wall.sign * (robot.pos[i, a] - wall.value), row @ dq[k]
        acc[k] = row @ u[k] + wall.sign * robot.dJdq[i, a]
        robot.update(qt[k], dqt[k], sel)
        true[k] = wall.sign * (robot.pos[i, a] - wall.value), wall.sign * robot.jac[i, a] @ dqt[k]
    return meas, true, acc


def one_step_residuals(trace: Any, robot: Any, walls: list[Any], Ts: float) -> dict[str, Any]:
    """Residuals of every wall and joint of a run (see the module docstring).

    Args:
        trace: A run's :class:`~reactive_dsl.runtime.trace.Trace` (with ``q_true``).
        robot: The controller's (nominal) model; its arrays are overwritten.
        walls: The compiled program's wall families.
        Ts: Sampling time, s.

    Returns:
        ``{"walls": {name: (Residual, r)}, "joints": (Residual, r_per_joint list)}``.
    """
    out: dict[str, Any] = {"walls": {}, "joints": []}
    for w in walls:
        meas, true, acc = wall_series(trace, robot, w)
        out["walls"][w.name] = _stats(w.name, meas, true, acc, Ts)
    q, dq, u = trace["q"], trace["dq"], trace["u"]
    qt, dqt = trace["q_true"], trace["dq_true"]
    for j in range(q.shape[1]):
        meas = np.stack([q[:, j], dq[:, j]], axis=1)
        true = np.stack([qt[:, j], dqt[:, j]], axis=1)
        out["joints"].append(_stats(f"joint {j + 1}", meas, true, u[:, j], Ts))
    return out
