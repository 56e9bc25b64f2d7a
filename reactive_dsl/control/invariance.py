"""Joint acceleration bounds from the largest controlled invariant set, eq. (3).

Each joint is the discrete double integrator (1) with ``|q̈| ≤ q̈_max``. Its invariant set is
the intersection of Scheint's set (17)–(19) for the upper position limit, the mirrored set for
the lower one and the velocity box ``|q̇| ≤ q̇_max``. The box ``u_inf ≤ u ≤ u_sup`` of eq. (3)
is exactly the set of ``u`` that puts the *next sampled* state, computed with (1), back into
that set, built from the same scalar construction as the robust bounds of section 5 (with
zero errors). Derivation and the proof that the box is never empty inside the set (provided
``q_max − q_min ≥ ½ q̈_max Ts²``) are in ``docs/control.md``.

Written with CasADi primitives (elementwise, ``SX`` columns of joints or floats); the
``*_np`` wrapper evaluates the same graph on numpy arrays.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from reactive_dsl.control.robust import (
    Expr,
    as_expr,
    evaluate_numeric,
    invariant_phi,
    nonempty_box,
    robust_lower_accel,
    robust_upper_accel,
)

_EPS = 1e-12


def invariant_accel_bounds(
    q: Expr,
    dq: Expr,
    q_min: Expr,
    q_max: Expr,
    dq_max: Expr,
    ddq_max: Expr,
    Ts: Expr,
) -> tuple[Expr, Expr]:
    """Per-joint acceleration box ``u_inf ≤ u ≤ u_sup`` of eq. (3).

    ``u_sup = min(q̈_max, p̈_sup(q_max), (q̇_max − q̇)/Ts)`` and
    ``u_inf = max(−q̈_max, p̈_inf(q_min), (−q̇_max − q̇)/Ts)``, where ``p̈_sup``/``p̈_inf`` are
    the nominal bounds (22) for the position limits. Every one-sided condition is monotone in
    ``u``, so any ``u`` in the box keeps the next state (1) inside the invariant set; inside
    the set the box is non-empty (``docs/control.md``).

    Outside the set, the bound that cannot be met is ``∓q̈_max`` (the most braking command);
    if bounds still cross, the box collapses to the single value nearest to stopping the
    joint (``−q̇/Ts``), so the box is never empty and never NaN (the QP keeps these rows hard).

    Args:
        q: Joint positions (rad or m), scalar or column of ``n``.
        dq: Joint velocities (rad/s), same shape.
        q_min: Lower position limits (rad).
        q_max: Upper position limits (rad).
        dq_max: Velocity limits (rad/s, > 0).
        ddq_max: Acceleration limits (rad/s^2, > 0).
        Ts: Sampling time (s, > 0).

    Returns:
        ``(u_inf, u_sup)`` (rad/s^2), elementwise, with ``u_inf ≤ u_sup``.
    """
    q, dq, q_min, q_max = as_expr(q), as_expr(dq), as_expr(q_min), as_expr(q_max)
    dq_max, ddq_max, Ts = as_expr(dq_max), as_expr(ddq_max), as_expr(Ts)
    T = ca.fmax(Ts, _EPS)
    a = ca.fmax(ddq_max, 0.0)
    hi_pos = robust_upper_accel(q, dq, q_max, a, T)
    lo_pos = robust_lower_accel(q, dq, q_min, a, T)
    hi_vel = ca.fmax((dq_max - dq) / T, -a)
    lo_vel = ca.fmin((-dq_max - dq) / T, a)
    hi = ca.fmin(hi_pos, hi_vel)
    lo = ca.fmax(lo_pos, lo_vel)
    return nonempty_box(lo, hi, -dq / T)


def velocity_accel_bounds(dq: Expr, dq_max: Expr, ddq_max: Expr, Ts: Expr) -> tuple[Expr, Expr]:
    """The box of eq. (3) for a joint without position limits (a continuous joint): only
    ``|q̇| ≤ q̇_max`` and ``|q̈| ≤ q̈_max`` constrain the next state (1).

    ``u_sup = min(q̈_max, (q̇_max − q̇)/Ts)``, ``u_inf = max(−q̈_max, (−q̇_max − q̇)/Ts)``, each
    clipped like :func:`invariant_accel_bounds` so the box is never empty.
    """
    dq, dq_max, ddq_max, Ts = as_expr(dq), as_expr(dq_max), as_expr(ddq_max), as_expr(Ts)
    T = ca.fmax(Ts, _EPS)
    a = ca.fmax(ddq_max, 0.0)
    hi = ca.fmin(a, ca.fmax((dq_max - dq) / T, -a))
    lo = ca.fmax(-a, ca.fmin((-dq_max - dq) / T, a))
    return nonempty_box(lo, hi, -dq / T)


def invariant_set_violation(
    q: Expr, dq: Expr, q_min: Expr, q_max: Expr, dq_max: Expr, ddq_max: Expr
) -> Expr:
    """How far a joint state is outside its invariant set (``≤ 0`` inside), eqs. (17)–(19).

    ``max(φ_upper, φ_lower, |q̇| − q̇_max)``: the overshoot (rad) of the stopping position
    beyond either limit, or the velocity excess (rad/s). Lint uses it for start states.

    Args:
        q: Joint positions (rad).
        dq: Joint velocities (rad/s).
        q_min: Lower position limits (rad).
        q_max: Upper position limits (rad).
        dq_max: Velocity limits (rad/s).
        ddq_max: Acceleration limits (rad/s^2).

    Returns:
        The violation, elementwise (mixed units rad or rad/s; only its sign is meaningful).
    """
    q, dq, q_min, q_max = as_expr(q), as_expr(dq), as_expr(q_min), as_expr(q_max)
    dq_max, ddq_max = as_expr(dq_max), as_expr(ddq_max)
    upper = invariant_phi(q, dq, q_max, ddq_max)
    lower = invariant_phi(-q, -dq, -q_min, ddq_max)
    return ca.fmax(ca.fmax(upper, lower), ca.fabs(dq) - dq_max)


def invariant_accel_bounds_np(
    q: Any, dq: Any, q_min: Any, q_max: Any, dq_max: Any, ddq_max: Any, Ts: Any
) -> tuple[np.ndarray, np.ndarray]:
    """Numeric :func:`invariant_accel_bounds` on broadcastable numpy arrays."""
    return evaluate_numeric(invariant_accel_bounds, 2, q, dq, q_min, q_max, dq_max, ddq_max, Ts)


def invariant_set_violation_np(
    q: Any, dq: Any, q_min: Any, q_max: Any, dq_max: Any, ddq_max: Any
) -> np.ndarray:
    """Numeric :func:`invariant_set_violation` on broadcastable numpy arrays."""
    return evaluate_numeric(invariant_set_violation, 1, q, dq, q_min, q_max, dq_max, ddq_max)
