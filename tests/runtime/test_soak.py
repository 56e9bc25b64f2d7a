"""Soak (marked `slow`, not in the default run): many random programs and pushes in a row.

Run with ``pytest -m slow``. Every run must end in a DESIGN.md outcome with no hard-limit
violation and no NaN command, whatever the target and the push; a program that lints clean
(start and target on the allowed side of its wall) keeps the wall to 1 mm under the push.
(A target behind the wall, lint L309, presses the TCP against it; a 44 N push onto a pressed
TCP was measured to drive it ~7 mm through before the observer catches up.)
"""

from __future__ import annotations

import numpy as np
import pytest

from reactive_dsl.language import parse
from reactive_dsl.lint import lint
from reactive_dsl.robot import Robot
from reactive_dsl.robot.facts import scene_facts
from reactive_dsl.runtime.run import RunConfig, run_program
from reactive_dsl.sim import Push, Scenario

OUTCOMES = {"reached", "grasped", "timeout", "lost_target", "infeasible", "fault"}


@pytest.mark.slow
def test_random_programs_under_random_pushes() -> None:
    robot = Robot.bundled()
    facts = scene_facts()
    rng = np.random.default_rng(2026)
    for i in range(40):
        x, y, z = rng.uniform([0.2, 0.0, 0.1], [0.65, 0.75, 0.6]).round(3)
        wall_y = round(float(rng.uniform(0.0, 0.3)), 3)
        mods = [f"wall y >= {wall_y}"]
        if rng.random() < 0.5:
            mods.append("compliant")
        if rng.random() < 0.5:
            mods.append("robust")
        prog = parse(f"reach [{x}, {y}, {z}] " + " ".join(mods) + " timeout 6 s")
        force = rng.uniform(-40, 40, 3).round(1)
        force[2] = 0.0
        start = float(rng.uniform(0.2, 2.0))
        scenario = Scenario(
            name=f"soak{i}",
            push=[Push(start_s=start, duration_s=1.0, body="hand", force_N=tuple(force))],
        )
        cfg = RunConfig(perception="truth", seed=i, duration=7.0)
        res = run_program(prog, cfg, robot=robot, sim=_sim(scenario, i))
        s, tr = res.summary, res.trace
        where = f"run {i}: {prog.source} push {force} at {start:.2f} s -> {s.outcome}"
        assert s.outcome in OUTCOMES, where
        assert s.joint_limit_violations == 0 and s.torque_limit_violations == 0, where
        for col in ("q_ref", "dq_ref", "tau_ff"):
            assert np.all(np.isfinite(tr[col])), where
        if not {"L308", "L309"} & {d.code for d in lint(prog, facts)}:
            assert s.wall_min_margin_m >= -0.001, where


def _sim(scenario: Scenario, seed: int):
    from reactive_dsl.sim import Sim

    return Sim(scenario=scenario, seed=seed)
