"""Robust acceleration bounds for scalar constraints (paper section 5, eqs. (15)–(29)).

Every bound is written once with CasADi primitives, so the same expression is used

* symbolically, inside the QP's SX ``Function`` (arguments may be ``casadi.SX`` column vectors;
  every operation is elementwise, so one call bounds many rows at once), and
* numerically, through the ``*_np`` wrappers (a ``casadi.Function`` built once and mapped over
  numpy arrays) in tests, lint and reports.

Plain Python floats also work with the symbolic functions and give floats.

The expressions never produce NaN for finite arguments: square roots only see non-negative
numbers, divisors are bounded away from zero, distances are capped far beyond any physical
value, and a state already outside the invariant set gives the most braking admissible bound
(``-ddp_max``) instead of an undefined root. The derivations are in ``docs/control.md``.

Units are those of the quantity ``p`` (m for a wall distance, rad for a joint, px for an image
feature), its rate (unit/s) and acceleration (unit/s^2); times in s.
"""

from __future__ import annotations

from functools import cache, lru_cache
from typing import Any

import casadi as ca
import numpy as np

#: A scalar/vector expression: a float, an ``SX``/``MX``/``DM`` column, or a numpy array.
Expr = Any

#: Smallest braking acceleration and sampling time used in divisions (guards only).
_EPS = 1e-12
#: Distances are clipped to +-_BIG before the root so that huge "no limit" values (Pinocchio
#: uses 1.8e308) cannot overflow into inf/inf.
_BIG = 1e100


def as_expr(x: Expr) -> Expr:
    """Return ``x`` usable in the formulas: numpy arrays become ``DM`` columns (0-d: float).

    Numpy must never be the left operand next to an ``SX`` (it would broadcast over Python
    objects), so every public formula converts its arguments with this first.
    """
    if isinstance(x, np.ndarray):
        return ca.DM(x.astype(float).reshape(-1, 1)) if x.ndim else float(x)
    return x


def _clip(x: Expr, lo: Expr, hi: Expr) -> Expr:
    return ca.fmin(ca.fmax(x, lo), hi)


def invariant_phi(p: Expr, dp: Expr, p_max: Expr, ddp_max: Expr) -> Expr:
    """Scheint's invariant-set function ``φ(p, ṗ)`` of eq. (18); the set (19) is ``φ ≤ 0``.

    ``φ = p + ṗ²/(2 p̈_max) − p_max`` if ``ṗ > 0``, else ``φ = p − p_max``: the position at
    which braking with ``p̈_max`` would stop, minus the bound.

    Args:
        p: Position-dependent quantity (unit).
        dp: Its rate ``ṗ`` (unit/s).
        p_max: Upper bound of ``p`` (unit).
        ddp_max: Braking acceleration the set may count on (unit/s^2, > 0).

    Returns:
        ``φ`` (unit), elementwise; ``≤ 0`` inside the set.
    """
    p, dp, p_max, ddp_max = as_expr(p), as_expr(dp), as_expr(p_max), as_expr(ddp_max)
    b = ca.fmax(ddp_max, _EPS)
    dp_pos = ca.fmax(dp, 0.0)
    return p + dp_pos * dp_pos / (2.0 * b) - p_max


def robust_upper_accel(
    p: Expr,
    dp: Expr,
    p_max: Expr,
    ddp_max: Expr,
    Ts: Expr,
    delta_p: Expr = 0.0,
    delta_dp: Expr = 0.0,
    v_p: Expr = 0.0,
    v_dp: Expr = 0.0,
    delta_ddp: Expr = 0.0,
    ddp_cmd_max: Expr | None = None,
) -> Expr:
    """Largest commanded ``p̈`` that keeps ``p ≤ p_max`` robustly invariant, eqs. (22)–(23).

    Closed form of problem (22): the largest ``p̈ ∈ [−p̈_max, p̈_max]`` such that the real next
    state (20), ``π_{k+1} = A(π_k + Δ_k) + B(p̈ + Δp̈) + v_k``, lies in the invariant set (19)
    for every measurement error ``|Δp| ≤ δp, |Δṗ| ≤ δṗ``, model error ``|v_p| ≤ v_p,
    |v_ṗ| ≤ v_ṗ`` and actuation error ``|Δp̈| ≤ Δp̈_max``. ``φ`` is non-decreasing in ``p``
    and ``ṗ``, so the worst case over the box ``A𝒟 ⊕ 𝒱`` is its upper corner and the answer
    is the largest root of the second-order polynomial ``φ(π_{k+1}(p̈)) = 0`` (or of its linear
    branch when the next velocity is not positive).

    Uncertain actuation (23): the next state is predicted with the worst real acceleration
    ``p̈ + Δp̈_max`` and the set counts only on the braking ``p̈_max − Δp̈_max`` that a command
    of ``−p̈_max`` guarantees (NOTES.md: "replace p̈_max by p̈_max − Δp̈_max"; the extracted
    paper text states the replacement only for the admissible set 𝒫̈, which alone would not
    keep the set invariant). With every error zero this is the nominal bound of eq. (22).

    The result is clipped to ``[−p̈_max, p̈_max]`` (the set 𝒫̈ of eq. (22)); when no admissible
    ``p̈`` satisfies the condition (a state outside the set, or errors larger than the margin
    left) it is ``−p̈_max``, the most braking command. The QP row is then eq. (24):
    ``J_p u ≤ p̈_sup − J̇_p q̇``.

    Args:
        p: Measured quantity ``p_k`` (unit).
        dp: Measured rate ``ṗ_k`` (unit/s).
        p_max: Upper bound (unit).
        ddp_max: Bound on the commanded ``|p̈|`` and braking capability (unit/s^2, > 0).
        Ts: Sampling time (s, > 0).
        delta_p: Half-width ``δp`` of the measurement error on ``p`` (unit).
        delta_dp: Half-width ``δṗ`` of the measurement error on ``ṗ`` (unit/s).
        v_p: Half-width of the model error on the next ``p`` (unit).
        v_dp: Half-width of the model error on the next ``ṗ`` (unit/s).
        delta_ddp: Actuation error bound ``Δp̈_max`` (unit/s^2, ``< ddp_max``).
        ddp_cmd_max: Bound on the braking command when it differs from the braking the set
            counts on (``ddp_max``): a state pushed out of the set while moving towards the
            bound brakes with up to this, but never harder than stopping within one cycle
            (``ṗ/Ts``) needs (unit/s^2, ``≥ ddp_max``); None: ``ddp_max``.

    Returns:
        ``p̈_sup`` (unit/s^2), elementwise.
    """
    p, dp, p_max, ddp_max, Ts = (
        as_expr(p),
        as_expr(dp),
        as_expr(p_max),
        as_expr(ddp_max),
        as_expr(Ts),
    )
    dlt_p, dlt_dp = ca.fabs(as_expr(delta_p)), ca.fabs(as_expr(delta_dp))
    vp, vdp, dlt_a = ca.fabs(as_expr(v_p)), ca.fabs(as_expr(v_dp)), ca.fabs(as_expr(delta_ddp))
    a_max = ca.fmax(ddp_max, 0.0)
    b = ca.fmax(a_max - dlt_a, _EPS)
    T = ca.fmax(Ts, _EPS)
    # Worst-case next state at zero real acceleration: upper corner of A𝒟 ⊕ 𝒱.
    P0 = p + T * dp + dlt_p + T * dlt_dp + vp
    V0 = dp + dlt_dp + vdp
    # Margin left at the real acceleration that stops the next velocity exactly.
    c = _clip(p_max - P0 + 0.5 * T * V0, -_BIG, _BIG)
    c_pos = ca.fmax(c, 0.0)
    # Largest next velocity w with w²/(2b) + T w/2 ≤ c, in cancellation-free form.
    w = 4.0 * c_pos / (T + ca.sqrt(T * T + 8.0 * c_pos / b))
    s_quadratic = (w - V0) / T
    s_linear = 2.0 * _clip(p_max - P0, -_BIG, _BIG) / (T * T)
    s_real = ca.if_else(c >= 0, s_quadratic, s_linear)
    if ddp_cmd_max is None:
        return _clip(s_real - dlt_a, -a_max, a_max)
    # harder braking only to stop a motion towards the bound (never to drive back faster)
    a_brake = ca.fmin(ca.fmax(as_expr(ddp_cmd_max), a_max), ca.fmax(a_max, V0 / T))
    return _clip(s_real - dlt_a, -a_brake, a_max)


def robust_lower_accel(
    p: Expr,
    dp: Expr,
    p_min: Expr,
    ddp_max: Expr,
    Ts: Expr,
    delta_p: Expr = 0.0,
    delta_dp: Expr = 0.0,
    v_p: Expr = 0.0,
    v_dp: Expr = 0.0,
    delta_ddp: Expr = 0.0,
    ddp_cmd_max: Expr | None = None,
) -> Expr:
    """Smallest commanded ``p̈`` that keeps ``p ≥ p_min`` robustly invariant (eq. (22) mirrored).

    By symmetry (paper, footnote 2): ``p̈_inf(p, ṗ, p_min) = −p̈_sup(−p, −ṗ, −p_min)`` with the
    same (symmetric) error boxes. See :func:`robust_upper_accel` for the arguments; the result
    lies in ``[−p̈_max, p̈_max]`` and is ``+p̈_max`` (most braking) when nothing is admissible.

    Returns:
        ``p̈_inf`` (unit/s^2), elementwise.
    """
    return -robust_upper_accel(
        -as_expr(p),
        -as_expr(dp),
        -as_expr(p_min),
        ddp_max,
        Ts,
        delta_p,
        delta_dp,
        v_p,
        v_dp,
        delta_ddp,
        ddp_cmd_max,
    )


def robust_velocity_upper_accel(
    dp: Expr,
    dp_max: Expr,
    Ts: Expr,
    delta_dp: Expr = 0.0,
    v_dp: Expr = 0.0,
    delta_ddp: Expr = 0.0,
    ddp_max: Expr = ca.inf,
) -> Expr:
    """Largest commanded ``p̈`` that keeps a velocity-dependent ``ṗ ≤ ṗ_max``, eqs. (25)–(27).

    The constraint has relative degree one and is its own invariant set, so (27) is linear:
    ``ṗ_k + δṗ + Ts (p̈ + Δp̈_max) + v_ṗ ≤ ṗ_max``, i.e.
    ``p̈_sup = (ṗ_max − ṗ_k − δṗ − v_ṗ)/Ts − Δp̈_max``, clipped to ``[−p̈_max, p̈_max]``
    when ``ddp_max`` is given.

    Args:
        dp: Measured rate ``ṗ_k`` (unit/s).
        dp_max: Upper bound of ``ṗ`` (unit/s).
        Ts: Sampling time (s, > 0).
        delta_dp: Measurement error half-width on ``ṗ`` (unit/s).
        v_dp: Model error half-width on the next ``ṗ`` (unit/s).
        delta_ddp: Actuation error bound (unit/s^2).
        ddp_max: Bound on the commanded ``|p̈|`` (unit/s^2); ``inf`` (default) means no clip.

    Returns:
        ``p̈_sup`` (unit/s^2), elementwise.
    """
    dp, dp_max, Ts = as_expr(dp), as_expr(dp_max), as_expr(Ts)
    T = ca.fmax(Ts, _EPS)
    margin = _clip(dp_max - dp - ca.fabs(as_expr(delta_dp)) - ca.fabs(as_expr(v_dp)), -_BIG, _BIG)
    a_max = ca.fmax(as_expr(ddp_max), 0.0)
    return _clip(margin / T - ca.fabs(as_expr(delta_ddp)), -a_max, a_max)


def robust_velocity_lower_accel(
    dp: Expr,
    dp_min: Expr,
    Ts: Expr,
    delta_dp: Expr = 0.0,
    v_dp: Expr = 0.0,
    delta_ddp: Expr = 0.0,
    ddp_max: Expr = ca.inf,
) -> Expr:
    """Smallest commanded ``p̈`` that keeps ``ṗ ≥ ṗ_min``, eqs. (25)–(27) mirrored.

    ``p̈_inf = −p̈_sup(−ṗ, −ṗ_min)``; see :func:`robust_velocity_upper_accel`.

    Returns:
        ``p̈_inf`` (unit/s^2), elementwise.
    """
    return -robust_velocity_upper_accel(
        -as_expr(dp), -as_expr(dp_min), Ts, delta_dp, v_dp, delta_ddp, ddp_max
    )


def nonempty_box(lo: Expr, hi: Expr, preferred: Expr) -> tuple[Expr, Expr]:
    """Make ``lo ≤ hi`` hold: an empty interval collapses to one point of ``[hi, lo]``.

    When the bounds cross (a state outside its set, or constraints that cannot all hold) the
    returned box is the single value of ``[hi, lo]`` closest to ``preferred`` (the callers pass
    the acceleration that stops the motion, ``−ṗ/Ts``, so the box brakes as hard as the
    crossing bounds allow). A non-empty interval is returned unchanged.

    Args:
        lo: Lower bounds, elementwise.
        hi: Upper bounds, elementwise.
        preferred: Value to approach when the interval is empty.

    Returns:
        ``(lo, hi)`` with ``lo ≤ hi`` elementwise.
    """
    lo, hi, preferred = as_expr(lo), as_expr(hi), as_expr(preferred)
    empty = lo > hi
    point = _clip(preferred, hi, lo)
    return ca.if_else(empty, point, lo), ca.if_else(empty, point, hi)


def robust_accel_bounds(
    p: Expr,
    dp: Expr,
    p_min: Expr,
    p_max: Expr,
    ddp_max: Expr,
    Ts: Expr,
    delta_p: Expr = 0.0,
    delta_dp: Expr = 0.0,
    v_p: Expr = 0.0,
    v_dp: Expr = 0.0,
    delta_ddp: Expr = 0.0,
) -> tuple[Expr, Expr]:
    """Two-sided robust box ``p̈_inf ≤ p̈ ≤ p̈_sup`` for ``p_min ≤ p ≤ p_max`` (eqs. (22), (33)).

    The image-feature rows (33) and any two-sided position constraint use this. If the two
    one-sided bounds cross (interval narrower than the errors allow), the box collapses to the
    braking value per :func:`nonempty_box`. Arguments as in :func:`robust_upper_accel`.

    Returns:
        ``(p̈_inf, p̈_sup)`` (unit/s^2), elementwise, with ``p̈_inf ≤ p̈_sup``.
    """
    errors = (delta_p, delta_dp, v_p, v_dp, delta_ddp)
    hi = robust_upper_accel(p, dp, p_max, ddp_max, Ts, *errors)
    lo = robust_lower_accel(p, dp, p_min, ddp_max, Ts, *errors)
    return nonempty_box(lo, hi, -as_expr(dp) / ca.fmax(as_expr(Ts), _EPS))


def robust_torque_bounds(tau_max: Expr, tau_f_min: Expr, tau_f_max: Expr) -> tuple[Expr, Expr]:
    """Friction-robust bounds on ``B u + h``, eqs. (28)–(29).

    The motor torque is ``τ = B u + h + τ_f`` (eq. (1)) with the friction only known to lie in
    ``τ_f,min ≤ τ_f ≤ τ_f,max`` (28). ``|τ| ≤ τ_max`` for every such friction is
    ``−τ_max − τ_f,min ≤ B u + h ≤ τ_max − τ_f,max``. (The extracted paper text prints
    ``−τ_max + τ_f,min`` for the lower bound; that is a sign slip: with exact friction,
    ``τ_f,min = τ_f,max = τ_f``, only the form used here reduces to ``|B u + h + τ_f| ≤ τ_max``.)

    Works on floats, numpy arrays and CasADi expressions alike (plain arithmetic).

    Args:
        tau_max: Torque limits (N m), shape (n,).
        tau_f_min: Lower friction bound at the current state (N m), shape (n,).
        tau_f_max: Upper friction bound at the current state (N m), shape (n,).

    Returns:
        ``(lo, hi)`` (N m) for the row ``lo ≤ B u + h ≤ hi``.
    """
    return -tau_max - tau_f_min, tau_max - tau_f_max


# ---------------------------------------------------------------------------------------------
# Numeric wrappers: one scalar casadi.Function per formula, mapped over arrays (both cached).


@cache
def _scalar_function(fn: Any, n_in: int, n_out: int) -> ca.Function:
    args = [ca.SX.sym(f"a{i}") for i in range(n_in)]
    out = fn(*args)
    outs = list(out) if n_out > 1 else [out]
    return ca.Function(fn.__name__, args, outs)


@lru_cache(maxsize=128)
def _mapped_function(fn: Any, n_in: int, n_out: int, n: int) -> ca.Function:
    return _scalar_function(fn, n_in, n_out).map(n)


def evaluate_numeric(fn: Any, n_out: int, *args: Any) -> Any:
    """Evaluate a scalar CasADi formula elementwise on numpy arrays through a cached Function.

    The formula is traced once on scalar ``SX`` symbols into a ``casadi.Function`` and mapped
    over the broadcast size of the arguments (both cached), so the numbers come from exactly
    the expression graph the QP uses.

    Args:
        fn: A formula of this package taking ``len(args)`` scalar expressions.
        n_out: Number of outputs of ``fn`` (1 for a bare expression, 2 for a pair).
        *args: Broadcastable numpy arrays or floats.

    Returns:
        A float64 array of the broadcast shape, or a tuple of ``n_out`` such arrays.
    """
    arrays = np.broadcast_arrays(*[np.asarray(a, dtype=float) for a in args])
    shape = arrays[0].shape
    n = max(int(np.prod(shape)), 1)
    f = _mapped_function(fn, len(args), n_out, n)
    res = f(*[a.reshape(1, n) for a in arrays])
    outs = tuple(res) if n_out > 1 else (res,)
    values = tuple(np.asarray(o, dtype=float).reshape(shape) for o in outs)
    return values if n_out > 1 else values[0]


def invariant_phi_np(p: Any, dp: Any, p_max: Any, ddp_max: Any) -> np.ndarray:
    """Numeric :func:`invariant_phi` on broadcastable arrays."""
    return evaluate_numeric(invariant_phi, 1, p, dp, p_max, ddp_max)


def robust_upper_accel_np(
    p: Any,
    dp: Any,
    p_max: Any,
    ddp_max: Any,
    Ts: Any,
    delta_p: Any = 0.0,
    delta_dp: Any = 0.0,
    v_p: Any = 0.0,
    v_dp: Any = 0.0,
    delta_ddp: Any = 0.0,
) -> np.ndarray:
    """Numeric :func:`robust_upper_accel` on broadcastable arrays."""
    return evaluate_numeric(
        robust_upper_accel, 1, p, dp, p_max, ddp_max, Ts, delta_p, delta_dp, v_p, v_dp, delta_ddp
    )


def robust_lower_accel_np(
    p: Any,
    dp: Any,
    p_min: Any,
    ddp_max: Any,
    Ts: Any,
    delta_p: Any = 0.0,
    delta_dp: Any = 0.0,
    v_p: Any = 0.0,
    v_dp: Any = 0.0,
    delta_ddp: Any = 0.0,
) -> np.ndarray:
    """Numeric :func:`robust_lower_accel` on broadcastable arrays."""
    return evaluate_numeric(
        robust_lower_accel, 1, p, dp, p_min, ddp_max, Ts, delta_p, delta_dp, v_p, v_dp, delta_ddp
    )


def robust_accel_bounds_np(
    p: Any,
    dp: Any,
    p_min: Any,
    p_max: Any,
    ddp_max: Any,
    Ts: Any,
    delta_p: Any = 0.0,
    delta_dp: Any = 0.0,
    v_p: Any = 0.0,
    v_dp: Any = 0.0,
    delta_ddp: Any = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Numeric :func:`robust_accel_bounds` on broadcastable arrays, returns ``(lo, hi)``."""
    errors = (delta_p, delta_dp, v_p, v_dp, delta_ddp)
    return evaluate_numeric(robust_accel_bounds, 2, p, dp, p_min, p_max, ddp_max, Ts, *errors)


def robust_velocity_upper_accel_np(
    dp: Any,
    dp_max: Any,
    Ts: Any,
    delta_dp: Any = 0.0,
    v_dp: Any = 0.0,
    delta_ddp: Any = 0.0,
    ddp_max: Any = np.inf,
) -> np.ndarray:
    """Numeric :func:`robust_velocity_upper_accel` on broadcastable arrays."""
    return evaluate_numeric(
        robust_velocity_upper_accel, 1, dp, dp_max, Ts, delta_dp, v_dp, delta_ddp, ddp_max
    )


def robust_velocity_lower_accel_np(
    dp: Any,
    dp_min: Any,
    Ts: Any,
    delta_dp: Any = 0.0,
    v_dp: Any = 0.0,
    delta_ddp: Any = 0.0,
    ddp_max: Any = np.inf,
) -> np.ndarray:
    """Numeric :func:`robust_velocity_lower_accel` on broadcastable arrays."""
    return evaluate_numeric(
        robust_velocity_lower_accel, 1, dp, dp_min, Ts, delta_dp, v_dp, delta_ddp, ddp_max
    )
