"""Online trajectory generation in the loop (Algorithm 1, steps 2–3), with Ruckig.

Every control cycle :meth:`TaskOTG.update` re-plans a jerk-limited, time-optimal trajectory
from the robot's **measured** task state ``(x_k, ẋ_k)`` (and the acceleration last commanded)
to the target under the task bounds (6) ``|ẋ| ≤ ẋ_max``, ``|ẍ| ≤ ẍ_max`` and a jerk bound, and
samples it one cycle ahead: ``(x^ref_{k+1}, ẋ^ref_{k+1})`` feeds the QP (8). Ruckig is the
successor of the Reflexxes library the paper used; it also bounds jerk.

The plan asks for phase synchronisation, so a rest-to-rest motion under equal per-axis limits is
a straight line in task space; Ruckig silently falls back to time synchronisation when phase
synchronisation is impossible (e.g. different limits per axis: ~1 cm off the line in a test).

Hot-loop notes (measured with ruckig 0.19): assigning a Python list to an ``InputParameter``
field costs ~0.15 µs, a numpy array ~1.2 µs, ``ndarray.tolist()`` + assignment ~0.3 µs; a
6-DOF re-plan ~4 µs. Inputs are therefore passed as lists; outputs are copied into
preallocated numpy arrays.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from ruckig import InputParameter, OutputParameter, Result, Ruckig, RuckigError, Synchronization

__all__ = ["OTG_CLAMPED", "OTG_ERROR", "OTG_FINISHED", "OTG_WORKING", "TaskOTG"]

#: The plan moves towards the target.
OTG_WORKING = "working"
#: The state one cycle ahead is the target state.
OTG_FINISHED = "finished"
#: The plan was made after clamping an input (target velocity beyond ``v_max``, ...).
OTG_CLAMPED = "clamped"
#: No plan: invalid input or Ruckig failed; the output holds the measured position at rest.
OTG_ERROR = "error"


def _limit(value: ArrayLike, dofs: int, what: str) -> np.ndarray:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (dofs,)).copy()
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"{what} must be finite and positive, got {arr}")
    return arr


class TaskOTG:
    """Ruckig re-planning every cycle from the measured task state (Algorithm 1, steps 2–3).

    Args:
        dofs: Number of task variables ``m`` (e.g. 6: TCP position, m, and orientation, rad).
        Ts: Control period, s (paper: 0.004).
        v_max: Velocity bound ``ẋ_max``, scalar or shape (dofs,), units/s.
        a_max: Acceleration bound ``ẍ_max``, scalar or shape (dofs,), units/s².
        j_max: Jerk bound, scalar or shape (dofs,), units/s³.

    Attributes:
        x_next: Planned position one cycle ahead ``x^ref_{k+1}``, shape (dofs,).
        dx_next: Planned velocity one cycle ahead ``ẋ^ref_{k+1}``, shape (dofs,).
        ddx_next: Planned acceleration one cycle ahead, shape (dofs,).
        status: One of ``"working"``, ``"finished"``, ``"clamped"``, ``"error"``.
        message: Why the last call clamped or failed ("" otherwise).
    """

    def __init__(
        self, dofs: int, Ts: float, v_max: ArrayLike, a_max: ArrayLike, j_max: ArrayLike
    ) -> None:
        if dofs < 1 or not Ts > 0:
            raise ValueError(f"need dofs >= 1 and Ts > 0, got {dofs}, {Ts}")
        self.dofs = dofs
        self.Ts = float(Ts)
        self._otg = Ruckig(dofs, self.Ts)
        self._inp = InputParameter(dofs)
        self._out = OutputParameter(dofs)
        self._inp.synchronization = Synchronization.Phase
        self._synchronized = True
        self.x_next = np.zeros(dofs)
        self.dx_next = np.zeros(dofs)
        self.ddx_next = np.zeros(dofs)
        self._dx_target = np.zeros(dofs)
        self._zeros = [0.0] * dofs
        self.status = OTG_ERROR
        self.message = "not planned yet"
        self._planned = False
        self.set_limits(v_max, a_max, j_max)
        self._v_max0 = self.v_max.copy()  # the per-cycle fast path changes v_max

    def set_limits(
        self,
        v_max: ArrayLike | None = None,
        a_max: ArrayLike | None = None,
        j_max: ArrayLike | None = None,
    ) -> None:
        """Change the task bounds (6); ``None`` keeps a bound. Effective at the next update.

        Raises:
            ValueError: A bound is not finite and positive.
        """
        if v_max is not None:
            self.v_max = _limit(v_max, self.dofs, "v_max")
            self._inp.max_velocity = self.v_max.tolist()
        if a_max is not None:
            self.a_max = _limit(a_max, self.dofs, "a_max")
            self._inp.max_acceleration = self.a_max.tolist()
        if j_max is not None:
            self.j_max = _limit(j_max, self.dofs, "j_max")
            self._inp.max_jerk = self.j_max.tolist()

    def update(
        self,
        x: np.ndarray,
        dx: np.ndarray,
        ddx: np.ndarray,
        x_target: np.ndarray,
        dx_target: np.ndarray | None = None,
    ) -> None:
        """Re-plan from the measured state and fill :attr:`x_next`, :attr:`dx_next`, ...

        A current velocity or acceleration beyond the bounds (after a push) is accepted: the
        plan first brakes into the bounds (Ruckig's brake profile). A target velocity beyond
        ``v_max`` is clipped (status ``"clamped"``). Never raises: non-finite input or a Ruckig
        failure gives status ``"error"`` and holds the measured position at rest.

        Args:
            x: Measured task position ``x_k``, shape (dofs,).
            dx: Measured task velocity ``ẋ_k``, shape (dofs,).
            ddx: Task acceleration commanded last cycle, shape (dofs,).
            x_target: Target position, shape (dofs,).
            dx_target: Target velocity, shape (dofs,); ``None`` means zero (rest).
        """
        inp = self._inp
        self.message = ""
        status = OTG_WORKING
        if dx_target is None:
            tv = self._zeros
        else:
            dxt = self._dx_target
            np.clip(dx_target, -self.v_max, self.v_max, out=dxt)
            if not np.array_equal(dxt, dx_target):
                status = OTG_CLAMPED
                self.message = "target velocity clipped to v_max"
            tv = dxt.tolist()
        xs, dxs, ddxs, xts = x.tolist(), dx.tolist(), ddx.tolist(), x_target.tolist()
        if not math.isfinite(sum(xs) + sum(dxs) + sum(ddxs) + sum(xts) + sum(tv)):
            self._hold(x, "non-finite input")
            return
        inp.current_position = xs
        inp.current_velocity = dxs
        inp.current_acceleration = ddxs
        inp.target_position = xts
        inp.target_velocity = tv
        out = self._out
        try:
            result = self._otg.update(inp, out)
        except (RuckigError, ValueError) as e:  # ValueError: a code the enum lacks (-101)
            self._hold(x, str(e).strip())
            return
        if result == Result.Finished:
            if status == OTG_WORKING:
                status = OTG_FINISHED
        elif result != Result.Working:
            self._hold(x, f"ruckig: {result.name}")
            return
        self.x_next[:] = out.new_position
        self.dx_next[:] = out.new_velocity
        self.ddx_next[:] = out.new_acceleration
        self.status = status
        self._planned = True

    def _hold(self, x: np.ndarray, why: str) -> None:
        """No usable plan: stay at the measured position (where finite), at rest."""
        self.x_next[:] = np.where(np.isfinite(x), x, self.x_next)
        self.dx_next[:] = 0.0
        self.ddx_next[:] = 0.0
        self.status = OTG_ERROR
        self.message = why
        self._planned = False

    def reset(self) -> None:
        """Forget the last plan (the next :meth:`update` plans from scratch) and go back to the
        bounds and synchronisation given at construction."""
        self._otg.reset()
        self.set_limits(v_max=self._v_max0)
        self.x_next[:] = 0.0
        self.dx_next[:] = 0.0
        self.ddx_next[:] = 0.0
        self.set_synchronized(True)
        self.status = OTG_ERROR
        self.message = "not planned yet"
        self._planned = False

    def set_velocity_limits_unchecked(self, v_max: list[float]) -> None:
        """Per-cycle fast path of :meth:`set_limits` for the velocity bound alone.

        The caller guarantees ``v_max`` is ``dofs`` finite positive floats (no check here).
        """
        self.v_max[:] = v_max
        self._inp.max_velocity = v_max

    def set_synchronized(self, synchronized: bool) -> None:
        """Phase-synchronise the axes (a straight line from rest) or plan each axis alone.

        Phase synchronisation falls back to time synchronisation when the state is not on the
        line to the target (after a push, or a moved target); a time-synchronised plan can send
        an axis *away* from its target to last as long as the slowest axis (measured under a
        push against a wall). Planning each axis alone never does that.
        """
        if synchronized != self._synchronized:
            self._synchronized = synchronized
            self._inp.synchronization = (
                Synchronization.Phase if synchronized else Synchronization.No
            )

    @property
    def ok(self) -> bool:
        """True when the last update produced a plan."""
        return self.status != OTG_ERROR

    @property
    def duration(self) -> float:
        """Duration of the current plan from the last measured state to the target, s."""
        return float(self._out.trajectory.duration) if self._planned else 0.0

    def preview(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Sample the current plan (for figures such as the paper's Fig. 10; allocates).

        Args:
            n: Number of samples (≥ 2), evenly spaced from 0 to :attr:`duration`.

        Returns:
            ``(t, x)``: times from the last update, s, shape (n,); positions, shape (n, dofs).
            Without a plan, ``x`` repeats :attr:`x_next`.
        """
        t = np.linspace(0.0, self.duration, n)
        xs = np.empty((n, self.dofs))
        if not self._planned:
            xs[:] = self.x_next
            return t, xs
        traj = self._out.trajectory
        for i, ti in enumerate(t.tolist()):
            xs[i] = traj.at_time(ti)[0]
        return t, xs
