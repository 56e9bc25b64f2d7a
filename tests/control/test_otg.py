"""Ruckig in the loop (Algorithm 1, steps 2–3): reaching, bounds, re-planning, errors."""

from __future__ import annotations

import numpy as np
import pytest

from reactive_dsl.control.otg import TaskOTG

TS = 0.004
V = np.array([0.5, 0.5, 0.5, 1.0, 1.0, 1.0])
A = np.array([2.0, 2.0, 2.0, 4.0, 4.0, 4.0])
JERK = 50.0


def run(otg: TaskOTG, x: np.ndarray, target: np.ndarray, steps: int) -> np.ndarray:
    """Follow the plan exactly (perfect tracking); return states (steps + 1, 3, dofs)."""
    dx, ddx = np.zeros_like(x), np.zeros_like(x)
    states = [np.stack([x, dx, ddx])]
    for _ in range(steps):
        otg.update(x, dx, ddx, target)
        assert otg.ok
        x, dx, ddx = otg.x_next.copy(), otg.dx_next.copy(), otg.ddx_next.copy()
        states.append(np.stack([x, dx, ddx]))
    return np.array(states)


def test_reaches_target_within_bounds() -> None:
    otg = TaskOTG(6, TS, V, A, JERK)
    x0 = np.zeros(6)
    target = np.array([0.3, -0.2, 0.1, 0.5, -0.4, 0.2])
    s = run(otg, x0, target, 1000)
    assert otg.status == "finished"
    np.testing.assert_allclose(s[-1, 0], target, atol=1e-9)
    assert np.all(np.abs(s[:, 1]) <= V + 1e-9)
    assert np.all(np.abs(s[:, 2]) <= A + 1e-9)


def test_rest_to_rest_is_a_straight_line_with_uniform_limits() -> None:
    otg = TaskOTG(3, TS, 0.5, 2.0, JERK)
    target = np.array([0.3, -0.2, 0.1])
    s = run(otg, np.zeros(3), target, 600)
    d = target / np.linalg.norm(target)
    off_line = s[:, 0] - np.outer(s[:, 0] @ d, d)
    assert np.abs(off_line).max() < 1e-9


def test_replanning_from_own_plan_is_consistent_and_continuous() -> None:
    otg = TaskOTG(6, TS, V, A, JERK)
    x, target = np.zeros(6), np.full(6, 0.2)
    otg.update(x, np.zeros(6), np.zeros(6), target)
    _, preview = otg.preview(200)
    t_prev = np.linspace(0, otg.duration, 200)
    s = run(otg, x, target, 60)
    # Re-planning every cycle from the planned state reproduces the first plan.
    t = np.arange(61) * TS
    for dof in range(6):
        np.testing.assert_allclose(s[:, 0, dof], np.interp(t, t_prev, preview[:, dof]), atol=2e-4)
    assert np.abs(np.diff(s[:, 1], axis=0)).max() <= A.max() * TS + 1e-9


def test_push_beyond_velocity_limit_brakes_without_error() -> None:
    otg = TaskOTG(6, TS, V, A, JERK)
    x, target = np.zeros(6), np.full(6, 0.1)
    dx = 3 * V  # a push: far beyond the velocity bound
    ddx = np.zeros(6)
    speeds = []
    for _ in range(1000):
        otg.update(x, dx, ddx, target)
        assert otg.status in ("working", "finished")
        step = otg.x_next - x
        assert np.all(np.abs(step) <= np.maximum(np.abs(dx), V) * TS + 1e-9)  # no jump
        x, dx, ddx = otg.x_next.copy(), otg.dx_next.copy(), otg.ddx_next.copy()
        speeds.append(np.abs(dx).max())
    assert np.all(np.diff(speeds)[:20] <= 1e-12)  # braking first
    assert np.all(np.abs(dx) <= V + 1e-9)
    np.testing.assert_allclose(x, target, atol=1e-6)


def test_target_velocity_is_clamped_and_bad_input_holds_without_raising() -> None:
    otg = TaskOTG(3, TS, 1.0, 2.0, 20.0)
    x = np.array([0.1, 0.2, 0.3])
    otg.update(x, np.zeros(3), np.zeros(3), np.ones(3), dx_target=np.array([5.0, 0.0, 0.0]))
    assert otg.status == "clamped" and "clipped" in otg.message
    assert np.all(np.abs(otg.dx_next) <= 1.0)
    bad = x.copy()
    bad[1] = np.nan
    otg.update(bad, np.zeros(3), np.zeros(3), np.ones(3))
    assert otg.status == "error" and not otg.ok
    assert np.all(np.isfinite(otg.x_next)) and not otg.dx_next.any()
    np.testing.assert_allclose(otg.x_next[[0, 2]], x[[0, 2]])
    assert otg.duration == 0.0


def test_set_limits_applies_and_validates() -> None:
    otg = TaskOTG(2, TS, 1.0, 1.0, 10.0)
    otg.update(np.zeros(2), np.zeros(2), np.zeros(2), np.array([1.0, 0.0]))
    slow = otg.duration
    otg.set_limits(v_max=2.0, a_max=4.0)
    otg.update(np.zeros(2), np.zeros(2), np.zeros(2), np.array([1.0, 0.0]))
    assert otg.duration < slow
    s = run(otg, np.zeros(2), np.array([1.0, 0.0]), 400)
    assert np.abs(s[:, 1]).max() > 1.0 and np.abs(s[:, 1]).max() <= 2.0 + 1e-9
    with pytest.raises(ValueError, match="a_max"):
        otg.set_limits(a_max=-1.0)


def test_preview_spans_the_plan() -> None:
    otg = TaskOTG(2, TS, 1.0, 1.0, 10.0)
    target = np.array([0.5, -0.5])
    otg.update(np.zeros(2), np.zeros(2), np.zeros(2), target)
    t, xs = otg.preview(50)
    assert t.shape == (50,) and xs.shape == (50, 2)
    assert t[-1] == pytest.approx(otg.duration)
    np.testing.assert_allclose(xs[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(xs[-1], target, atol=1e-9)
