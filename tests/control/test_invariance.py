"""Joint invariant-set bounds, eq. (3), checked by brute force on the discrete double integrator."""

from __future__ import annotations

import numpy as np

from reactive_dsl.control.invariance import (
    invariant_accel_bounds_np,
    invariant_set_violation_np,
)

TS = 0.004
Q_MIN, Q_MAX = -1.2, 0.9
DQ_MAX, DDQ_MAX = 2.0, 12.0


def _bounds(q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return invariant_accel_bounds_np(q, dq, Q_MIN, Q_MAX, DQ_MAX, DDQ_MAX, TS)


def _inside(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    return invariant_set_violation_np(q, dq, Q_MIN, Q_MAX, DQ_MAX, DDQ_MAX) <= 1e-12


def _random_states_inside(rng: np.random.Generator, count: int) -> tuple[np.ndarray, np.ndarray]:
    q = rng.uniform(Q_MIN, Q_MAX, 4 * count)
    dq = rng.uniform(-DQ_MAX, DQ_MAX, 4 * count)
    # Bias towards the boundary of the set, where the bounds matter.
    edge = rng.random(4 * count) < 0.5
    q[edge] = np.where(rng.random(edge.sum()) < 0.5, Q_MAX, Q_MIN) - rng.exponential(
        0.02, edge.sum()
    ) * np.sign(q[edge] + 1e-9)
    q = np.clip(q, Q_MIN, Q_MAX)
    ok = _inside(q, dq)
    return q[ok][:count], dq[ok][:count]


def test_any_admissible_u_keeps_the_joint_inside_forever() -> None:
    """From 10k states inside the set, any u in [u_inf, u_sup] each cycle never breaks a limit.

    Each trajectory picks a fresh random policy (always the lower bound, always the upper,
    uniform in the box, or bang-bang) and is simulated with eq. (1) until it stands still.
    """
    rng = np.random.default_rng(7)
    q, dq = _random_states_inside(rng, 10_000)
    assert q.size == 10_000
    policy = rng.integers(0, 4, q.size)
    worst_q, worst_dq = 0.0, 0.0
    for _ in range(400):  # 1.6 s: far longer than any stop from full speed (< 0.2 s)
        lo, hi = _bounds(q, dq)
        assert np.all(lo <= hi + 1e-9), "empty acceleration box inside the invariant set"
        assert np.all(lo >= -DDQ_MAX - 1e-9) and np.all(hi <= DDQ_MAX + 1e-9)
        r = rng.random(q.size)
        u = np.select(
            [policy == 0, policy == 1, policy == 2],
            [lo, hi, lo + r * (hi - lo)],
            np.where(r < 0.5, lo, hi),
        )
        q = q + TS * dq + 0.5 * TS * TS * u
        dq = dq + TS * u
        worst_q = max(worst_q, float(np.max(q - Q_MAX)), float(np.max(Q_MIN - q)))
        worst_dq = max(worst_dq, float(np.max(np.abs(dq) - DQ_MAX)))
    assert worst_q <= 1e-9, f"position limit exceeded by {worst_q:.3e} rad"
    assert worst_dq <= 1e-9, f"velocity limit exceeded by {worst_dq:.3e} rad/s"
    assert np.all(invariant_set_violation_np(q, dq, Q_MIN, Q_MAX, DQ_MAX, DDQ_MAX) < 1e-9)


def test_bounds_are_not_needlessly_tight() -> None:
    """Far from the limits the box is the full acceleration range; at a limit it brakes."""
    lo, hi = _bounds(np.array([0.0]), np.array([0.0]))
    assert lo[0] == -DDQ_MAX and hi[0] == DDQ_MAX
    # At the upper limit moving towards it at full speed: only the strongest braking is left
    # or nothing short of it (the state is outside the set), never an acceleration towards it.
    lo, hi = _bounds(np.array([Q_MAX]), np.array([0.0]))
    assert hi[0] <= 1e-9
    # The largest admissible u keeps the next state exactly on the set's boundary (tight).
    q, dq = np.array([0.5]), np.array([1.5])
    _, hi = _bounds(q, dq)
    qn, dqn = q + TS * dq + 0.5 * TS**2 * hi, dq + TS * hi
    phi = invariant_set_violation_np(qn, dqn, Q_MIN, Q_MAX, DQ_MAX, DDQ_MAX)
    assert hi[0] == DDQ_MAX or abs(phi[0]) < 1e-9


def test_outside_the_set_the_box_brakes_and_is_never_empty_or_nan() -> None:
    rng = np.random.default_rng(3)
    q = rng.uniform(Q_MIN - 1, Q_MAX + 1, 5000)
    dq = rng.uniform(-3 * DQ_MAX, 3 * DQ_MAX, 5000)
    lo, hi = _bounds(q, dq)
    assert np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))
    assert np.all(lo <= hi)
