"""`rtask reproduce --episodes`: draws, the Wilson interval, the aggregate and the command."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from reactive_dsl.cli import app
from reactive_dsl.runtime.episodes import aggregate, draw_episodes, wilson
from reactive_dsl.sim import parse_scenario

STATS_KEYS = {
    "episodes", "success_rate", "success_ci95", "runs_target_outside", "cycles_target_outside",
    "runs_wall_crossed", "worst_wall_margin_m", "runs_joint_violation", "runs_torque_saturated",
    "qp_relaxed_cycles",
}  # fmt: skip


def test_draws_are_seeded_varied_and_valid_scenarios() -> None:
    a, b, c = draw_episodes(20, 3), draw_episodes(20, 3), draw_episodes(20, 4)
    assert a == b and a != c
    forces = np.array([d.force_N for d in a])
    mags = np.linalg.norm(forces, axis=1)
    assert mags.min() >= 15 - 1e-9 and mags.max() <= 60 + 1e-9 and mags.std() > 5
    assert np.all(forces[:, 1] < 0)  # towards the wall, within +-60 deg
    assert len({round(d.start_s, 3) for d in a}) == 20
    for d in a:
        sc = parse_scenario(d.scenario_toml("hand"))
        assert sc.push[0].peak_N == pytest.approx(np.linalg.norm(d.force_N), rel=1e-3)


def test_wilson_interval() -> None:
    lo, hi = wilson(0, 200)
    assert lo == pytest.approx(0.0, abs=1e-12) and 0.015 < hi < 0.02  # near 3.84 / 200
    lo, hi = wilson(100, 200)
    assert lo == pytest.approx(0.4314, abs=1e-3) and hi == pytest.approx(0.5686, abs=1e-3)
    assert wilson(5, 5)[1] == 1.0


def test_aggregate_counts() -> None:
    base = {"success": True, "outcome": "reached", "frames_target_outside": 0,
            "wall_min_margin_m": 0.002, "wall_crossed": False, "wall_relaxed_cycles": 0,
            "joint_limit_violations": 0, "torque_limit_violations": 0,
            "torque_saturated_cycles": 0, "qp_relaxed_cycles": 0,
            "scene_contact_cycles": 0, "object_contact_cycles": 0}  # fmt: skip
    bad = base | {"success": False, "outcome": "lost_target", "frames_target_outside": 40,
                  "wall_min_margin_m": -0.004, "wall_crossed": True,
                  "torque_saturated_cycles": 3, "qp_relaxed_cycles": 7,
                  "scene_contact_cycles": 12, "object_contact_cycles": 5}  # fmt: skip
    s = aggregate([base, base, bad])
    assert s["episodes"] == 3 and s["success_rate"] == pytest.approx(2 / 3)
    assert s["runs_target_outside"] == 1 and s["cycles_target_outside"] == 40
    assert s["runs_wall_crossed"] == 1 and s["worst_wall_margin_m"] == -0.004
    assert s["runs_torque_saturated"] == 1 and s["qp_relaxed_cycles"] == 7
    assert s["runs_scene_contact"] == 1 and s["runs_wall_crossed_with_contact"] == 1
    assert s["runs_object_contact"] == 1 and s["runs_target_outside_with_object_contact"] == 1


def test_reproduce_episodes_writes_stats(tmp_path: Path) -> None:
    res = CliRunner().invoke(app, ["reproduce", "--episodes", "2", "--errors", "within",
                                   "--seed", "5", "--perception", "truth", "--duration", "2.5",
                                   "--out", str(tmp_path)])  # fmt: skip
    assert res.exit_code in (0, 1), res.output
    stats = json.loads((tmp_path / "stats.json").read_text())
    for label in ("robust", "non_robust"):
        assert set(stats[label]) >= STATS_KEYS and stats[label]["episodes"] == 2
    assert stats["errors"]["source"] == "within" and stats["errors"]["pixel_bias_px"] == 5.0
    assert (tmp_path / "stats.png").stat().st_size > 10_000
    lines = (tmp_path / "episodes.jsonl").read_text().splitlines()
    assert len(lines) == 4
    assert len(list((tmp_path / "episodes").glob("*.toml"))) == 2


def test_reproduce_episodes_needs_out() -> None:
    res = CliRunner().invoke(app, ["reproduce", "--episodes", "2"])
    assert res.exit_code == 2 and "--out" in res.output
