"""What keeps the command sent to a robot safe, whatever :meth:`Interpreter.step` is given.

Three guards around one cycle of Algorithm 1 (``docs/embedding.md`` states the contract):

1. **Measurements**: ``q``, ``dq`` (and ``tau`` when given) have shape exactly ``(n,)``, are
   finite and lie in a plausible envelope (positions within :data:`JOINT_LIMIT_TOL_RAD` of
   the joint limits, velocities within :data:`VELOCITY_ENVELOPE` × ``q̇_max``, torques within
   :data:`TORQUE_ENVELOPE` × ``τ_max``); the target estimate is three finite numbers within
   :data:`TARGET_ENVELOPE_M`. The time ``t`` is finite, never decreases, and the gap to the
   previous call is at most :data:`MAX_CALL_GAP_TS` periods.
2. **Postcondition** on the command: ``q_ref``, ``dq_ref``, ``tau_ff`` finite and within
   ``[q_min, q_max]``, ``±q̇_max``, ``±τ_max``. The compiled output function computes the
   check every cycle (:class:`~reactive_dsl.runtime.cycle.CycleFunctions`); a finite command
   a rounding error outside a limit is clipped here (counted), a non-finite one is a fault.
3. **Fault**: the command is a braking command inside the joint invariant set of eq. (3):
   per joint the double integrator (1) with ``u`` the acceleration of the box (3) nearest to
   ``−q̇/Ts``, from the measured state when it is usable, else from the last command; the
   feed-forward torque is gravity at the reference. A fault is latched until ``reset()``.

The fault path may allocate; the per-cycle path does not.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pinocchio as pin

from reactive_dsl.control.invariance import invariant_accel_bounds

#: A measured joint further than this beyond a position limit is a fault, rad. MuJoCo's soft
#: joint limits let a pushed joint pass its limit by a few mrad; 0.05 rad (2.9°) is a state
#: the controller never commands (its references stay inside the limits, eq. (3)).
JOINT_LIMIT_TOL_RAD = 0.05
#: A measured velocity beyond this multiple of ``q̇_max`` is implausible: a fault.
VELOCITY_ENVELOPE = 2.0
#: A measured motor torque beyond this multiple of ``τ_max`` is implausible: a fault.
TORQUE_ENVELOPE = 2.0
#: A target estimate further than this from the world origin is a fault, m.
TARGET_ENVELOPE_M = 100.0
#: A target velocity estimate faster than this is a fault, m/s.
TARGET_SPEED_ENVELOPE_M_S = 100.0
#: Calls up to this many periods apart are normal: a call up to 3 Ts late (a gap of 4 Ts),
#: with half a period of slack for the jitter of the time stamps themselves. A call over
#: 1.5 Ts after the previous one is counted in ``late_calls``; beyond this gap it is a fault:
#: the axis controllers have held one reference for that long.
MAX_CALL_GAP_TS = 4.5
LATE_CALL_TS = 1.5

#: Fault codes (``Status.fault``).
FAULTS = (
    "measurement_shape",
    "measurement_not_finite",
    "measurement_implausible",
    "joint_limit",
    "target_measurement",
    "time_not_finite",
    "time_backwards",
    "late_call",
    "command_not_finite",
)


def _shape_of(a) -> str:
    shape = getattr(a, "shape", None)
    return str(tuple(shape)) if shape is not None else type(a).__name__


def as_vector(a, n: int) -> np.ndarray | None:
    """``a`` as a float64 array of shape ``(n,)`` (no copy for such an array), else None.

    Lists and tuples of ``n`` numbers are accepted (converted); a scalar, an ``(1, n)`` array
    or anything else that numpy would broadcast is not.
    """
    if type(a) is np.ndarray:
        if a.shape == (n,) and a.dtype == np.float64:
            return a
        if a.shape != (n,) or a.dtype.kind not in "fiu":
            return None
        return a.astype(np.float64)
    if isinstance(a, list | tuple) and len(a) == n:
        try:
            v = np.asarray(a, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            return None
        return v if v.shape == (n,) else None
    return None


class SafetyGuard:
    """Measurement checks, the command's postcondition and the braking command for a robot.

    Args:
        robot: The controller's :class:`~reactive_dsl.robot.Robot` (limits, model, home).
        Ts: Control period, s.
        command: ``(q_ref, dq_ref, tau_ff)`` arrays the braking command is written into.
    """

    def __init__(self, robot, Ts: float, command: tuple[np.ndarray, np.ndarray, np.ndarray]):
        self.n = n = robot.n
        self.Ts = Ts
        self.names = list(robot.joint_names)
        self.q_min = np.asarray(robot.q_min, dtype=float).copy()
        self.q_max = np.asarray(robot.q_max, dtype=float).copy()
        self.dq_max = np.asarray(robot.dq_max, dtype=float).copy()
        self.ddq_max = np.asarray(robot.ddq_max, dtype=float).copy()
        self.tau_max = np.asarray(robot.tau_max, dtype=float).copy()
        self.q_home = np.clip(np.nan_to_num(robot.q_home), self.q_min, self.q_max)
        self.q_ref, self.dq_ref, self.tau_ff = command
        self._model = robot.model
        self._data = robot.model.createData()
        # the invariant box (3) of every joint, one Function built once (fault path only)
        sym = [ca.SX.sym(s, n) for s in ("q", "dq")]
        lo, hi = invariant_accel_bounds(
            sym[0], sym[1], ca.DM(self.q_min), ca.DM(self.q_max), ca.DM(self.dq_max),
            ca.DM(self.ddq_max), Ts,
        )  # fmt: skip
        self._box = ca.Function("brake_box", sym, [lo, hi])
        self._clip_tmp = np.zeros(n)

    # ------------------------------------------------------------------ measurements
    def envelope(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(q_lo, q_hi, |dq| max, |tau| max)`` of a plausible measurement."""
        return (
            self.q_min - JOINT_LIMIT_TOL_RAD,
            self.q_max + JOINT_LIMIT_TOL_RAD,
            VELOCITY_ENVELOPE * self.dq_max,
            TORQUE_ENVELOPE * self.tau_max,
        )

    def diagnose(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray | None) -> tuple[str, str]:
        """``(fault, message)`` for measurements the compiled check rejected (fault path)."""
        for name, a in (("q", q), ("dq", dq), ("tau", tau)):
            if a is not None and not np.all(np.isfinite(a)):
                j = int(np.argmin(np.isfinite(a)))
                return "measurement_not_finite", (
                    f"measured {name} of joint `{self.names[j]}` is {a[j]!r}, not a finite number"
                )
        for j in range(self.n):
            over = q[j] - self.q_max[j]
            under = self.q_min[j] - q[j]
            if over > JOINT_LIMIT_TOL_RAD or under > JOINT_LIMIT_TOL_RAD:
                side, by = ("upper", over) if over > 0 else ("lower", under)
                return "joint_limit", (
                    f"joint `{self.names[j]}` measured {by:.3f} rad beyond its {side} limit "
                    f"(tolerance {JOINT_LIMIT_TOL_RAD} rad)"
                )
        for j in range(self.n):
            if abs(dq[j]) > VELOCITY_ENVELOPE * self.dq_max[j]:
                return "measurement_implausible", (
                    f"measured velocity of joint `{self.names[j]}` is {dq[j]:.4g} rad/s; a "
                    f"plausible one is within ±{VELOCITY_ENVELOPE * self.dq_max[j]:.3g} rad/s "
                    f"({VELOCITY_ENVELOPE:g} x its limit)"
                )
            if tau is not None and abs(tau[j]) > TORQUE_ENVELOPE * self.tau_max[j]:
                return "measurement_implausible", (
                    f"measured torque of joint `{self.names[j]}` is {tau[j]:.4g} N m; a "
                    f"plausible one is within ±{TORQUE_ENVELOPE * self.tau_max[j]:.3g} N m "
                    f"({TORQUE_ENVELOPE:g} x its limit)"
                )
        # the compiled sum overflowed on finite values: they are implausible
        return "measurement_implausible", "measured joint state is too large to be real"

    @staticmethod
    def target_fault(position, velocity) -> str | None:
        """Why a valid target estimate is unusable (message), or None; 3 floats, cheap."""
        for name, v, bound in (
            ("position", position, TARGET_ENVELOPE_M),
            ("velocity", velocity, TARGET_SPEED_ENVELOPE_M_S),
        ):
            if v is None:
                continue
            if getattr(v, "shape", None) != (3,) and not (
                isinstance(v, list | tuple) and len(v) == 3
            ):
                return f"target {name} must have shape (3,), got {_shape_of(v)}"
            try:
                a = abs(float(v[0])) + abs(float(v[1])) + abs(float(v[2]))
            except (TypeError, ValueError, OverflowError):
                return f"target {name} must be three numbers, got {v!r}"
            if not a <= bound:  # NaN fails too
                shown = ", ".join(f"{float(x):.4g}" for x in v)
                return f"target {name} [{shown}] is not finite or beyond ±{bound:g}"
        return None

    # ------------------------------------------------------------------ the command
    def clip(self) -> None:
        """Clip a finite command into the limits (the rare path of the postcondition)."""
        np.clip(self.q_ref, self.q_min, self.q_max, out=self.q_ref)
        np.clip(self.dq_ref, -self.dq_max, self.dq_max, out=self.dq_ref)
        np.clip(self.tau_ff, -self.tau_max, self.tau_max, out=self.tau_ff)

    def holds(self) -> bool:
        """The postcondition, checked in numpy (tests and the fault path)."""
        q, dq, tau = self.q_ref, self.dq_ref, self.tau_ff
        return bool(
            np.all(np.isfinite(q))
            and np.all(np.isfinite(dq))
            and np.all(np.isfinite(tau))
            and np.all((q >= self.q_min) & (q <= self.q_max))
            and np.all(np.abs(dq) <= self.dq_max)
            and np.all(np.abs(tau) <= self.tau_max)
        )

    def brake(self, q: np.ndarray | None, dq: np.ndarray | None) -> None:
        """Write the braking command from state ``(q, dq)``, or from the last command if None.

        Per joint, ``u`` is the acceleration of the invariant box (3) at that state nearest to
        ``−q̇/Ts`` (stop within one period if the box allows), and eq. (1) integrates it one
        period ahead. A state is first clipped into the limits, so the references never leave
        them; repeated calls from the last command bring the joints to rest.
        """
        Ts = self.Ts
        if q is None or dq is None:
            q0 = np.nan_to_num(self.q_ref, nan=0.0, posinf=0.0, neginf=0.0)
            dq0 = np.nan_to_num(self.dq_ref, nan=0.0, posinf=0.0, neginf=0.0)
        else:
            q0 = np.where(np.isfinite(q), q, self.q_home)
            dq0 = np.where(np.isfinite(dq), dq, 0.0)
        q0 = np.clip(q0, self.q_min, self.q_max)
        dq0 = np.clip(dq0, -self.dq_max, self.dq_max)
        lo, hi = self._box(q0, dq0)
        u = np.clip(-dq0 / Ts, np.asarray(lo).ravel(), np.asarray(hi).ravel())
        u = np.nan_to_num(np.clip(u, -self.ddq_max, self.ddq_max))
        self.q_ref[:] = np.clip(q0 + Ts * dq0 + 0.5 * Ts * Ts * u, self.q_min, self.q_max)
        self.dq_ref[:] = np.clip(dq0 + Ts * u, -self.dq_max, self.dq_max)
        g = pin.computeGeneralizedGravity(self._model, self._data, self.q_ref)
        self.tau_ff[:] = np.clip(np.nan_to_num(g), -self.tau_max, self.tau_max)
        # the references are inside the limits by construction; never send anything else
        if not self.holds():  # pragma: no cover - a defect of the lines above
            self.q_ref[:] = self.q_home
            self.dq_ref[:] = 0.0
            self.tau_ff[:] = 0.0

    def usable_state(self, q, dq) -> bool:
        """The measured state can seed a brake: finite and within the joint-limit tolerance."""
        return bool(
            q is not None
            and dq is not None
            and np.all(np.isfinite(q))
            and np.all(np.isfinite(dq))
            and np.all(q <= self.q_max + JOINT_LIMIT_TOL_RAD)
            and np.all(q >= self.q_min - JOINT_LIMIT_TOL_RAD)
            and np.all(np.abs(dq) <= VELOCITY_ENVELOPE * self.dq_max)
        )


def time_fault(t, t_prev: float | None, Ts: float) -> tuple[str, str] | None:
    """``(fault, message)`` for a call at time ``t`` after one at ``t_prev``, or None."""
    try:
        t = float(t)
    except (TypeError, ValueError):
        return "time_not_finite", f"t must be a number of seconds, got {t!r}"
    if not math.isfinite(t):
        return "time_not_finite", f"t = {t!r} is not a finite time"
    if t_prev is None:
        return None
    gap = t - t_prev
    if gap < 0.0:
        return "time_backwards", f"time went backwards: t = {t:g} s after {t_prev:g} s"
    if gap > MAX_CALL_GAP_TS * Ts:
        return "late_call", (
            f"{gap * 1000:.1f} ms since the previous call; at most {MAX_CALL_GAP_TS * Ts * 1000:g}"
            f" ms ({MAX_CALL_GAP_TS:g} periods) keep the references valid"
        )
    return None
