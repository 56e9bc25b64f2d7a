"""`rtask sweep`: grid axes, aggregation, Ray against in-process runs, resuming."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from typer.testing import CliRunner

from reactive_dsl.cli import app
from reactive_dsl.runtime.episode import EpisodeConfig, EpisodeRunner
from reactive_dsl.runtime.sweep import (
    Axis,
    SweepError,
    SweepSpec,
    aggregate_group,
    parse_axis,
    read_episodes,
    wilson,
)

runner = CliRunner()
TIMING = ("cycle_us_", "qp_us_", "setup_s", "run_s", "worker")
# Not the case study: a point target, its wall a placeholder.
TEMPLATE = "reach [0.45, 0.32, 0.3] wall y >= {wall_y} m compliant robust timeout 3 s\n"


def _spec(**kw) -> SweepSpec:
    base = {
        "program": TEMPLATE,
        "program_name": "t.task",
        "axes": [Axis("wall_y", (0.1,))],
        "seeds": [0],
        "robust": [True],
        "scenario": {"name": "nominal", "push": []},
    }
    return SweepSpec(**{**base, **kw})


def test_axes_parse_ranges_inclusive_and_lists() -> None:
    assert parse_axis("push_N=10:80:8").values == (10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0)
    assert parse_axis("push_duration_s=0.1:0.3:3").values == (0.1, 0.2, 0.3)
    assert parse_axis("push_dir_deg=-90,0,90").values == (-90.0, 0.0, 90.0)
    assert parse_axis("push_body=hand, link5").values == ("hand", "link5")
    assert parse_axis("backend=daqp,qpoases").values == ("daqp", "qpoases")
    for bad, msg in (
        ("push_N", "expected name="),
        ("push_N=1:2", "start:stop:count"),
        ("push_N=1:2:0", "at least 1"),
        ("push_N=1:2:x", "not an integer"),
        ("push_N=a,b", "not a number"),
        ("push_N=1,,2", "empty value"),
        ("push_N=nan,1", "finite"),
    ):
        with pytest.raises(SweepError, match=msg):
            parse_axis(bad)


def test_unknown_axes_and_unfilled_placeholders_are_named() -> None:
    with pytest.raises(SweepError, match=r"unknown grid axis `push_force`.*push_N.*wall_y"):
        _spec(axes=[Axis("wall_y", (0.1,)), Axis("push_force", (1.0,))])
    with pytest.raises(SweepError, match=r"placeholder `\{wall_y\}` has no grid axis"):
        _spec(axes=[])
    with pytest.raises(SweepError, match="given twice"):
        _spec(axes=[Axis("wall_y", (0.1,)), Axis("wall_y", (0.2,))])


def test_push_axes_edit_the_first_push() -> None:
    axes = [Axis("wall_y", (0.1,)), Axis("push_N", (30.0,)), Axis("push_dir_deg", (-90.0, 0.0)),
            Axis("push_duration_s", (0.2,))]  # fmt: skip
    spec = _spec(axes=axes)
    # a base without pushes gets the built-in push's shape
    pushes = [spec.scenario_at(p)["push"][0] for p in spec.points()]
    assert pushes[0]["force_N"] == [0.0, -30.0, 0.0]
    assert pushes[1]["force_N"] == [30.0, 0.0, 0.0]
    assert pushes[0]["duration_s"] == 0.2 and pushes[0]["ramp_s"] == pytest.approx(0.1)
    scaled = _spec(
        axes=[Axis("wall_y", (0.1,)), Axis("push_N", (10.0,))],
        scenario={"push": [{"start_s": 1, "duration_s": 1, "body": "hand",
                            "force_N": [3.0, 4.0, 0.0]}]},
    )  # fmt: skip
    assert scaled.scenario_at(scaled.points()[0])["push"][0]["force_N"] == [6.0, 8.0, 0.0]


def test_episodes_cover_points_flags_and_seeds() -> None:
    spec = _spec(axes=[Axis("wall_y", (0.1, 0.2)), Axis("truth_noise_px", (0.5, 2.0))],
                 seeds=[0, 1, 2], robust=[True, False])  # fmt: skip
    eps = spec.episodes()
    assert len(eps) == 2 * 2 * 2 * 3
    assert len({c.key() for _, c in eps}) == len(eps)
    i, last = eps[-1]
    assert i == 3 and "wall y >= 0.2 m" in last.program
    assert last.options == {"truth_noise_px": 2.0} and last.seed == 2 and last.robust is False


def test_wilson_interval() -> None:
    # reference values of the Wilson score interval (z = 1.96)
    lo, hi = wilson(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson(5, 10)
    assert (lo, hi) == (pytest.approx(0.2366, abs=1e-4), pytest.approx(0.7634, abs=1e-4))
    lo, hi = wilson(20, 20)
    assert hi == 1.0 and lo == pytest.approx(0.8389, abs=1e-4)
    assert wilson(0, 0) is None


def test_aggregate_counts_each_kind_of_failure() -> None:
    ok = {"error": None, "success": True, "outcome": "reached", "wall_min_margin_m": 0.01,
          "visibility_min_margin_px": 12.0, "frames_target_outside": 0,
          "joint_limit_violations": 0, "torque_limit_violations": 0,
          "qp_infeasible_cycles": 0}  # fmt: skip
    crossed = {**ok, "success": False, "outcome": "timeout", "wall_min_margin_m": -0.004,
               "visibility_min_margin_px": -3.0, "frames_target_outside": 7,
               "joint_limit_violations": 2, "torque_limit_violations": 1,
               "qp_infeasible_cycles": 5}  # fmt: skip
    err = {"error": "the worker died 2 times running it"}
    g = aggregate_group([ok, crossed, ok, err])
    assert (g["episodes"], g["errors"], g["successes"]) == (4, 1, 2)
    assert g["success_rate"] == pytest.approx(2 / 3)
    assert g["worst_wall_margin_m"] == -0.004 and g["worst_visibility_margin_px"] == -3.0
    assert g["episodes_wall_crossed"] == 1 and g["episodes_target_outside"] == 1
    assert g["violations"] == {"frames_target_outside": 7, "joint_limit_violations": 2,
                               "torque_limit_violations": 1, "qp_infeasible_cycles": 5}  # fmt: skip
    assert g["outcomes"] == {"reached": 2, "timeout": 1}


# ---------------------------------------------------------------------------- the command
def _sweep(prog: Path, out: Path, *extra: str):
    args = ["sweep", str(prog), "--perception", "truth", "--duration", "0.6", "--out", str(out)]
    return runner.invoke(app, [*args, *extra])


@pytest.fixture
def prog(tmp_path: Path) -> Path:
    p = tmp_path / "wall.task"
    p.write_text(TEMPLATE)
    return p


def test_bad_sweeps_exit_2_before_running(prog: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    res = _sweep(prog, out, "--grid", "wall_y=0.1", "--grid", "push_force=1,2")
    assert res.exit_code == 2 and "unknown grid axis `push_force`" in res.output
    assert "push_dir_deg" in res.output and "wall_y" in res.output
    res = _sweep(prog, out, "--grid", "wall_y=0.1", "--no-robust", "--both")
    assert res.exit_code == 2
    res = _sweep(prog, prog, "--grid", "wall_y=0.1")
    assert res.exit_code == 2 and "not a directory" in res.output
    res = _sweep(prog, out, "--grid", "wall_y=0.1", "--grid", "push_N=20,strong")
    assert res.exit_code == 2 and "`strong` is not a number" in res.output
    res = _sweep(prog, out, "--grid", "wall_y=0.1", "--grid", "push_body=hand,nose")
    assert res.exit_code == 2 and "no body 'nose'" in res.output
    bad = tmp_path / "bad.task"
    bad.write_text("reach [0.4, 0.3, 0.3] wall y >= {w} parsecs\n")
    res = _sweep(bad, out, "--grid", "w=1")
    assert res.exit_code == 2 and "at grid point {'w': 1.0}" in res.output
    assert not out.exists()


@pytest.fixture(scope="module")
def ray_local():
    ray = pytest.importorskip("ray")
    from reactive_dsl.runtime.episode import start_ray

    started = start_ray(workers=2)
    yield ray
    if started:
        ray.shutdown()


def _comparable(row: dict) -> dict:
    return {k: v for k, v in row.items() if not k.startswith(TIMING)}


def test_sweep_on_ray_equals_in_process_runs_and_resumes(ray_local, prog, tmp_path) -> None:
    out = tmp_path / "sweep"
    grid = ["--grid", "wall_y=0.1,0.25", "--grid", "push_N=20:50:2", "--grid",
            "push_dir_deg=-90", "--grid", "push_start_s=0.1"]  # fmt: skip
    res = _sweep(prog, out, *grid, "--seeds", "2", "--workers", "2")
    assert res.exit_code == 0, res.output
    rows = read_episodes(out / "episodes.parquet").to_pylist()
    assert len(rows) == 8 and len({r["key"] for r in rows}) == 8
    assert len({r["worker"] for r in rows}) == 2
    # episode by episode, what Ray ran is what one process runs from the recorded config
    here = EpisodeRunner()
    for row in rows:
        cfg = EpisodeConfig.model_validate_json(row["config"])
        assert cfg.key() == row["key"]
        mine = here.run(cfg)
        assert mine.ok, mine.error
        for key, value in mine.summary.items():
            if isinstance(value, dict):
                continue  # the wall-time statistics
            want = json.dumps(value) if isinstance(value, list) else value
            assert row[key] == want, key
    assert {r["max_push_N"] for r in rows} == {20.0, 50.0}
    sweep = json.loads((out / "sweep.json").read_text())
    assert sweep["complete"] and sweep["episodes"] == 8 and len(sweep["points"]) == 4
    assert all(p["episodes"] == 2 for p in sweep["points"])
    walls = {p["axes"]["wall_y"]: p["worst_wall_margin_m"] for p in sweep["points"]}
    assert walls[0.25] < walls[0.1]  # the nearer wall leaves the smaller margin
    assert {f.name for f in (out / "figures").iterdir()} >= {
        "wall_y.png", "push_N.png", "push_dir_deg.png"}  # fmt: skip

    # the same sweep again: nothing left to run
    again = _sweep(prog, out, *grid, "--seeds", "2", "--no-ray")
    assert again.exit_code == 0 and "resuming: 8 of 8 episodes recorded" in again.output
    assert json.loads((out / "sweep.json").read_text())["this_run"]["episodes"] == 0
    # one seed more: only its 4 episodes run; the 8 recorded rows are kept as they were
    more = _sweep(prog, out, *grid, "--seeds", "3", "--no-ray")
    assert more.exit_code == 0 and "resuming: 8 of 12" in more.output
    after = read_episodes(out / "episodes.parquet").to_pylist()
    assert len(after) == 12
    old = {r["key"]: _comparable(r) for r in rows}
    assert all(_comparable(r) == old[r["key"]] for r in after if r["key"] in old)
    assert sorted(r["seed"] for r in after if r["key"] not in old) == [2, 2, 2, 2]
    final = json.loads((out / "sweep.json").read_text())
    assert final["this_run"]["episodes"] == 4 and final["recorded"] == 12
    assert all(p["episodes"] == 3 for p in final["points"])
    assert all(math.isfinite(p["worst_wall_margin_m"]) for p in final["points"])


def test_errors_and_their_scale_reach_the_run(tmp_path: Path) -> None:
    prog = tmp_path / "p.task"
    prog.write_text(TEMPLATE.replace("{wall_y}", "0.1"))
    out = tmp_path / "err"
    res = _sweep(prog, out, "--errors", "within", "--grid", "error_scale=0,2", "--no-ray")
    assert res.exit_code == 0, res.output
    rows = sorted(read_episodes(out / "episodes.parquet").to_pylist(), key=lambda r: r["point"])
    opts = [EpisodeConfig.model_validate_json(r["config"]).options for r in rows]
    assert opts == [{"errors": "within", "error_scale": 0.0},
                    {"errors": "within", "error_scale": 2.0}]  # fmt: skip
    # the scaled errors change what happens (the exact world does not)
    assert rows[0]["final_position_error_m"] != rows[1]["final_position_error_m"]


def test_a_sweep_on_another_arm(tmp_path: Path) -> None:
    """The second arm of examples/robots: its own bodies are push targets, its frames come
    from its sidecar; a body it lacks is refused before anything runs."""
    iiwa = Path(__file__).resolve().parents[2] / "examples" / "robots" / "iiwa14_scene.xml"
    prog = tmp_path / "p.task"
    prog.write_text("reach [0.5, 0.25, 0.35] wall y >= 0.05 m robust timeout 3 s\n")
    out = tmp_path / "iiwa"
    bad = _sweep(prog, out, "--robot", str(iiwa), "--grid", "push_body=link4,wrist3")
    assert bad.exit_code == 2 and "no body 'wrist3'" in bad.output and "link7" in bad.output
    res = _sweep(prog, out, "--robot", str(iiwa), "--grid", "push_body=link4,link7",
                 "--grid", "push_N=30", "--no-ray")  # fmt: skip
    assert res.exit_code == 0, res.output
    rows = read_episodes(out / "episodes.parquet").to_pylist()
    assert sorted(r["push_body"] for r in rows) == ["link4", "link7"]
    for r in rows:
        cfg = EpisodeConfig.model_validate_json(r["config"])
        assert cfg.robot == str(iiwa.resolve())
        assert cfg.scenario["push"][0]["body"] == r["push_body"]
        assert r["error"] is None and r["max_push_N"] == pytest.approx(30.0)
