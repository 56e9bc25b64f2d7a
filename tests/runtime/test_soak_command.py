"""``rtask soak``: the random episode drawer, the soak figures, and the command end to end.

The figures are checked on results built to make each of them non-zero; a few real episodes
run in the default suite, a longer soak on Ray is marked slow.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from reactive_dsl.cli import app
from reactive_dsl.cli.soak import lint_clean
from reactive_dsl.language import parse
from reactive_dsl.lint import lint
from reactive_dsl.robot.facts import scene_facts
from reactive_dsl.runtime.episode import EpisodeConfig, EpisodeResult
from reactive_dsl.runtime.soak import (
    MAX_PUSH_N,
    EpisodeDrawer,
    random_episodes,
    soak_metrics,
    soak_passed,
)
from reactive_dsl.sim import Scenario

runner = CliRunner()


def test_drawn_episodes_are_lint_clean_and_cover_every_action() -> None:
    configs = random_episodes(60, 5, lint_clean)
    facts = scene_facts()
    heads, bodies, pushes = set(), set(), 0
    for c in configs:
        program = parse(c.program)
        assert lint(program, facts) == [], c.program
        heads.add(c.program.split()[0] + (" point" if "[" in c.program.split()[1] else ""))
        scenario = Scenario.model_validate(c.scenario)
        for p in scenario.push:
            assert p.peak_N <= MAX_PUSH_N + 0.1
            bodies.add(p.body)
            pushes += 1
        assert c.options["errors"] == "within" and len(c.options["q0"]) == 7
    assert heads == {"reach point", "reach", "grasp", "track"}
    assert pushes > 30 and len(bodies) >= 5  # pushes on many links, not just the hand
    assert any("wall" in c.program for c in configs)
    assert random_episodes(3, 5, lint_clean) == configs[:3]  # the same seed draws the same episodes


def test_drawn_walls_hold_at_the_drawn_start() -> None:
    drawer = EpisodeDrawer(lint_clean)
    for c in random_episodes(30, 9, lint_clean):
        start = drawer._frames_at(np.array(c.options["q0"]))
        for w in parse(c.program).instruction.walls:
            for body in w.bodies:
                assert w.margin(float(start[body][w.axis_index])) > 0.0, c.program


def _result(i: int, summary: dict | None = None, error: str | None = None) -> EpisodeResult:
    config = EpisodeConfig(program="reach orange", program_name=f"e{i}")
    return EpisodeResult(key=str(i), config=config, summary=summary, error=error)


def _summary(**kw) -> dict:
    base = {
        "success": True, "outcome": "reached", "joint_limit_violations": 0,
        "torque_limit_violations": 0, "wall_min_margin_m": 0.01, "qp_infeasible_cycles": 0,
        "fault": None,
    }  # fmt: skip
    return base | kw


def test_soak_figures_count_what_they_say() -> None:
    results = [
        _result(0, _summary()),
        _result(1, _summary(joint_limit_violations=3, qp_infeasible_cycles=7)),
        _result(2, _summary(torque_limit_violations=2, wall_min_margin_m=-0.002)),
        # not a success: its violations are reported apart, never in hard_violations
        _result(
            3,
            _summary(
                success=False,
                outcome="infeasible",
                joint_limit_violations=50,
                wall_min_margin_m=-0.05,
            ),
        ),
        _result(4, _summary(success=False, outcome="fault", fault="command_not_finite")),
        _result(5, None, "internal error: ValueError: non-finite joint reference"),
        _result(6, None, "internal error: KeyError: 'x'"),
        _result(7, None, "the scene has no body 'x'"),
        _result(8, _summary(wall_min_margin_m=-0.0009)),  # within 1 mm: no violation
    ]
    m = soak_metrics(results)
    assert m["episodes"] == 9 and m["successes"] == 4
    assert m["hard_violations"] == 3 + 2 + 1
    assert m["hard_violations_by_kind"] == {"joint": 3, "torque": 2, "wall": 1}
    assert m["hard_violations_all_episodes"] == {"joint": 53, "torque": 2, "wall": 2}
    assert m["nan_commands"] == 2  # the guard's fault and the simulator's refusal
    assert m["tracebacks"] == 2
    assert m["infeasible_cycles"] == 7
    assert m["outcomes"] == {"error": 3, "fault": 1, "infeasible": 1, "reached": 4}
    assert m["faults"] == {"command_not_finite": 1}
    assert not soak_passed(m)
    assert soak_passed(soak_metrics([_result(0, _summary()), _result(1, _summary())]))


def test_soak_command_runs_a_few_episodes(tmp_path: Path) -> None:
    out = tmp_path / "soak"
    res = runner.invoke(app, ["soak", "3", "--seed", "3", "--out", str(out), "--no-ray"])
    assert res.exit_code in (0, 1), res.output
    m = json.loads((out / "soak.json").read_text())
    keys = {"episodes", "hard_violations", "nan_commands", "tracebacks", "infeasible_cycles",
            "outcomes"}  # fmt: skip
    assert keys <= set(m)
    assert m["episodes"] == 3 and sum(m["outcomes"].values()) == 3
    assert (res.exit_code == 0) == soak_passed(m)
    rows = (out / "episodes.jsonl").read_text().splitlines()
    assert len(rows) == 3 and json.loads(rows[0])["program"]
    res = runner.invoke(app, ["soak", "3", "--out", str(out), "--no-ray"])
    assert res.exit_code == 2  # an earlier soak is not overwritten without --force
    res = runner.invoke(app, ["soak", "0", "--out", str(tmp_path / "x")])
    assert res.exit_code == 2


@pytest.mark.slow
def test_soak_on_ray(tmp_path: Path) -> None:
    res = runner.invoke(app, ["soak", "60", "--seed", "12", "--out", str(tmp_path / "s")])
    m = json.loads((tmp_path / "s" / "soak.json").read_text())
    assert m["hard_violations"] == 0 and m["nan_commands"] == 0 and m["tracebacks"] == 0, m
    assert res.exit_code == 0, res.output
