"""`rtask run`: exit codes, the outcome table and the summary.json contract of DESIGN.md."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from reactive_dsl.cli import app
from reactive_dsl.runtime.summary import CONTRACT_KEYS
from reactive_dsl.runtime.trace import load_trace

ROOT = Path(__file__).resolve().parents[2]
DESIGN_KEYS = CONTRACT_KEYS

runner = CliRunner()


def _run(*args: str, input: str | None = None):
    return runner.invoke(app, ["run", *args], input=input)


def test_success_writes_the_contract_keys(tmp_path: Path) -> None:
    res = _run(str(ROOT / "programs" / "reach_point.task"), "--perception", "truth",
               "--out", str(tmp_path))  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "reached" in res.output
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary) >= DESIGN_KEYS
    assert summary["success"] is True and summary["outcome"] == "reached"
    for key in ("cycle_us", "qp_us"):
        assert set(summary[key]) == {"mean", "p50", "p99", "max"}
    assert summary["wall_min_margin_m"] is None and summary["visibility_min_margin_px"] is None
    trace = load_trace(tmp_path)
    assert trace["q"].shape == (summary["cycles"], 7)
    assert np.all(np.isfinite(trace["q_ref"]))
    assert len(trace["row_names"]) > 0


def test_case_study_with_the_camera(tmp_path: Path) -> None:
    res = _run(str(ROOT / "programs" / "case_study.task"), "--out", str(tmp_path))
    assert res.exit_code == 0, res.output
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["robust"] is True and summary["perception"] == "camera"
    assert summary["frames_target_outside"] == 0
    assert summary["visibility_min_margin_px"] > 0
    assert summary["wall_min_margin_m"] >= 0.0


def test_failed_task_exits_1(tmp_path: Path) -> None:
    behind = "reach [0.5, 0.0, 0.3] wall y >= 0.2\n"  # L309: the target is behind the wall
    res = _run("-", "--perception", "truth", "--duration", "3", "--out", str(tmp_path / "x"),
               input=behind)  # fmt: skip
    assert res.exit_code == 2 and "L309" in res.output, res.output  # lint stops it
    assert not (tmp_path / "x").exists()
    res = _run("-", "--perception", "truth", "--duration", "3", "--out", str(tmp_path),
               "--ignore-lint", input=behind)  # fmt: skip
    assert res.exit_code == 1, res.output
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["success"] is False and summary["outcome"] in ("infeasible", "timeout")


def test_bad_input_exits_2(tmp_path: Path) -> None:
    assert _run("-", input="reach orange keep_visable\n").exit_code == 2
    assert _run(str(tmp_path / "missing.task")).exit_code == 2
    bad = tmp_path / "bad.toml"
    bad.write_text("[[push]]\nstart_s = -1\n")
    prog = str(ROOT / "programs" / "reach_point.task")
    res = _run(prog, "--scenario", str(bad), "--perception", "truth")
    assert res.exit_code == 2 and "start_s" in res.output
    res = _run(prog, "--perception", "psychic")
    assert res.exit_code == 2 and "perception" in res.output
    res = _run(prog, "--backend", "nope", "--perception", "truth")
    assert res.exit_code == 2 and "unknown QP backend" in res.output
    assert _run(prog, "--duration", "-1").exit_code == 2


def test_errors_option_records_the_magnitudes(tmp_path: Path) -> None:
    res = _run(str(ROOT / "programs" / "reach_point.task"), "--perception", "truth",
               "--errors", "within", "--error-scale", "0.5", "--no-video",
               "--out", str(tmp_path))  # fmt: skip
    assert res.exit_code in (0, 1), res.output
    e = json.loads((tmp_path / "summary.json").read_text())["errors"]
    assert e["source"] == "within" and e["scale"] == 0.5
    assert e["encoder_bias_rad"] == 0.5e-3 and e["payload_kg"] == 0.1
    assert len(e["mass_factors"]) >= 7 and len(e["encoder_bias_drawn_rad"]) == 7


def test_bad_errors_option_is_bad_input(tmp_path: Path) -> None:
    res = _run(str(ROOT / "programs" / "reach_point.task"), "--errors", "wthin")
    assert res.exit_code == 2 and "not a preset" in res.output
    bad = tmp_path / "e.toml"
    bad.write_text("[errors]\nmass_scale = 3\n")
    res = _run(str(ROOT / "programs" / "reach_point.task"), "--errors", str(bad))
    assert res.exit_code == 2 and "mass_scale" in res.output
