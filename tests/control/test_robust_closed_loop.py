"""Robust wall bound in closed loop: brute-force error sequences from the box, many steps.

The one-step tests (``test_robust.py``) check eq. (22) against the corners of the error box.
Here a double integrator brakes towards a wall ``p ≥ 0`` commanding exactly the bound every
cycle, while every error of eq. (20) is drawn from its box each cycle, the actuation error of
eq. (23) included, with the worst persistent shortfall as one of the draws: the true ``p`` must
never go below zero. With the same errors but no ``Δp̈`` in the bound, a persistent shortfall
of the braking crosses the wall (the mechanism that crossed the simulator's walls).
"""

from __future__ import annotations

import numpy as np

from reactive_dsl.control.robust import robust_lower_accel_np

TS = 0.004
A_MAX = 1.5
BOX = {"delta_p": 1e-3, "delta_dp": 1e-3, "v_p": 1e-5, "v_dp": 1e-3, "delta_ddp": 0.3}


def _closed_loop(rng, n_runs: int, steps: int, bound_knows_ddp: bool, persistent: bool):
    """Worst true ``p`` of each run, m."""
    dp = rng.uniform(-0.5, -0.05, n_runs)  # towards the wall, from inside the robust set
    b_eff = A_MAX - BOX["delta_ddp"] - BOX["v_dp"] / TS
    p = dp**2 / (2.0 * b_eff) + rng.uniform(0.003, 0.05, n_runs)
    worst = p.copy()
    b = BOX
    # a per-cycle velocity error that may persist is an acceleration error v_ṗ/Ts in the
    # cycles to come: the set must count on braking only what remains (eq. (23))
    ddp_in_bound = b["delta_ddp"] + b["v_dp"] / TS if bound_knows_ddp else 0.0
    for _ in range(steps):
        u = rng.uniform(-1.0, 1.0, (5, n_runs))
        p_meas = p + u[0] * b["delta_p"]
        dp_meas = dp + u[1] * b["delta_dp"]
        a = robust_lower_accel_np(
            p_meas, dp_meas, 0.0, A_MAX, TS, b["delta_p"], b["delta_dp"], b["v_p"], b["v_dp"],
            ddp_in_bound,
        )  # fmt: skip
        # the real acceleration falls short by up to Δp̈ (always the full shortfall if persistent)
        # (and the velocity model error, always towards the wall)
        if persistent:
            u[2] = u[4] = 1.0
        a_real = a - u[2] * b["delta_ddp"]
        p = p + TS * dp + 0.5 * TS * TS * a_real - u[3] * b["v_p"]
        dp = dp + TS * a_real - u[4] * b["v_dp"]
        worst = np.minimum(worst, p)
    return worst


def test_bound_holds_for_every_error_sequence_in_the_box() -> None:
    rng = np.random.default_rng(14)
    for persistent in (False, True):
        worst = _closed_loop(rng, 2000, 300, bound_knows_ddp=True, persistent=persistent)
        # the true state never leaves p >= 0; measured residual margin, not a loosened bound
        assert worst.min() >= -1e-12, (persistent, worst.min())


def test_a_persistent_shortfall_unknown_to_the_bound_crosses_the_wall() -> None:
    rng = np.random.default_rng(15)
    worst = _closed_loop(rng, 2000, 300, bound_knows_ddp=False, persistent=True)
    assert worst.min() < -1e-3  # crossed by more than 1 mm
