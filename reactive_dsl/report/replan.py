"""The paper's Fig. 10 after the fact: the Ruckig plans the controller re-planned, from the trace.

Nothing extra is recorded in the hot loop. At cycle ``k`` the interpreter re-planned from the
measured task state ``(x_k, ẋ_k)`` and the task acceleration it commanded at ``k - 1`` to that
cycle's goal; all three follow from recorded columns (``ẋ = J q̇``, ``ẍ = J u + J̇q̇`` with
the robot's kinematics at the recorded ``q``, ``q̇``), so the same planner with the same bounds
gives the same plan again.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from reactive_dsl.report.inputs import Preview

#: ``trace["phase"]`` index of the phase ``done`` (``runtime.trace.PHASES``).
_DONE = "done"


def replan_previews(
    trace: Mapping[str, np.ndarray],
    robot: Any,
    speed: float,
    accel: float,
    *,
    Ts: float = 0.004,
    every: int = 25,
    samples: int = 60,
) -> list[Preview]:
    """Re-create the plan of every ``every``-th cycle that had a goal.

    Args:
        trace: A run's trace (``q``, ``dq``, ``u``, ``x``, ``goal``, ``t``; ``force_est`` and
            ``phase`` if present).
        robot: The controller's robot model (kinematics; left at the last cycle's state).
        speed: TCP speed bound, m/s (``TaskController.speed``).
        accel: TCP acceleration bound, m/s² (``TaskController.accel``).
        Ts: Control period, s.
        every: Cycles between two drawn plans (≥ 1).
        samples: Points per plan.

    Returns:
        The plans, in time order (empty for a trace without goals).
    """
    from reactive_dsl.compile.compiler import ANGULAR_ACCEL_RAD_S2, ANGULAR_SPEED_RAD_S
    from reactive_dsl.control.otg import TaskOTG
    from reactive_dsl.runtime.compliance import FORCE_DEADBAND_N
    from reactive_dsl.runtime.interpreter import OTG_ACCEL_SHARE, OTG_JERK_PER_ACCEL
    from reactive_dsl.runtime.trace import PHASES

    q, dq, u = (np.asarray(trace[c], dtype=float) for c in ("q", "dq", "u"))
    x, goal, t = (np.asarray(trace[c], dtype=float) for c in ("x", "goal", "t"))
    n_cycles = len(t)
    if n_cycles == 0:
        return []
    force = np.asarray(trace.get("force_est", np.zeros((n_cycles, 3))), dtype=float)
    phase = np.asarray(trace.get("phase", np.zeros(n_cycles)), dtype=int)
    done = PHASES.index(_DONE)
    a_max = np.r_[np.full(3, accel), np.full(3, ANGULAR_ACCEL_RAD_S2)]
    v_max = np.r_[np.full(3, speed), np.full(3, ANGULAR_SPEED_RAD_S)]
    otg = TaskOTG(6, Ts, v_max, OTG_ACCEL_SHARE * a_max, OTG_JERK_PER_ACCEL * a_max)
    i_tcp = robot.frame_index("tcp")
    target = np.zeros(6)
    out: list[Preview] = []
    for k in range(0, n_cycles, max(1, int(every))):
        if phase[k] == done or not np.any(goal[k]):
            continue  # no goal yet (target not perceived), or stopped where the outcome fell
        robot.update(q[k], dq[k])
        dx = robot.jac[i_tcp] @ dq[k]
        if k > 0:
            robot.update(q[k - 1], dq[k - 1])
            ddx = robot.jac[i_tcp] @ u[k - 1] + robot.dJdq[i_tcp]
        else:
            ddx = np.zeros(6)
        target[:3] = goal[k]
        # the interpreter's per-cycle speed scaling (`Interpreter._scale_speed`): a straight
        # line to the goal unless a push was felt at the previous cycle
        pushed = k > 0 and float(np.linalg.norm(force[k - 1])) > FORCE_DEADBAND_N
        otg.set_synchronized(not pushed)
        v = v_max.copy()
        d = goal[k] - x[k, :3]
        norm = float(np.linalg.norm(d))
        if not pushed and norm > 1e-4:
            v[:3] = np.maximum(np.abs(d) * speed / norm, 0.05 * speed)
        otg.set_limits(v_max=v)
        otg.update(x[k], dx, ddx, target)
        if not otg.ok:
            continue
        _, xs = otg.preview(samples)
        out.append(Preview(k, float(t[k]), xs[:, :3].copy(), otg.duration, otg.x_next[:3].copy()))
    return out
