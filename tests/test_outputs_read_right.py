"""Outputs that read right: one length formatter, constraint names with their frames, and
`explain` that wraps between words at 80 columns."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from reactive_dsl.cli import app
from reactive_dsl.cli.run import outcome_table
from reactive_dsl.display import constraint_name, length
from reactive_dsl.runtime.summary import RelaxedRows, RobotEntry, Stats, Summary


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (-3.8e-6, "-3.8 µm"),
        (0.0, "0 mm"),
        (0.4741, "474.1 mm"),
        (-0.0004, "-400.0 µm"),
        (1.25, "1.250 m"),
        (3e-10, "0.3 nm"),
        (-4e-12, "-0.004 nm"),
        (None, "-"),
    ],
)
def test_a_length_is_never_rounded_to_zero(value, text) -> None:
    assert length(value) == text


def test_constraint_names_carry_their_frames() -> None:
    assert constraint_name("task velocity", ["tcp"]) == "task velocity [tcp]"
    assert constraint_name("keep_visible", ("camera",)) == "keep_visible [camera]"
    assert constraint_name("wall y>=0.2 [tcp]", ["tcp"]) == "wall y>=0.2 [tcp]"
    assert constraint_name("torque limits") == "torque limits"


def _summary(**kw) -> Summary:
    stats = Stats(mean=40.0, p50=38.0, p99=60.0, max=90.0)
    base = dict(
        success=False, outcome="infeasible", robust=True, cycles=10, sim_time_s=0.04,
        final_position_error_m=0.0001, cycle_us=stats, qp_us=stats, qp_infeasible_cycles=3,
        wall_min_margin_m=-3.8e-6, visibility_min_margin_px=None, frames_target_outside=0,
        joint_limit_violations=0, torque_limit_violations=0, max_push_N=0.0,
        program="reach [0.5, 0.0, 0.3] wall y >= 0.2", program_file="blocked.task",
        robot=RobotEntry(name="my arm", file="arm.xml", joints=["j1"], frames={}, defaults=[],
                         notes=[]),
        scenario="push",
        relaxed=[RelaxedRows(name="task velocity", source="", line=None, column=None,
                             cycles=3, max_slack=0.01, frames=["tcp"])],
    )  # fmt: skip
    base.update(kw)
    return Summary(**base)


def test_the_run_table_shows_a_crossing_in_micrometres_and_names_the_run() -> None:
    from rich.console import Console

    console = Console(width=120, record=True)
    console.print(outcome_table(_summary()))
    text = console.export_text()
    assert "-3.8 µm" in text and "-0.0 mm" not in text
    assert "100.0 µm" in text  # the final error
    assert "blocked.task" in text and "my arm (arm.xml)" in text and "push" in text
    assert "`task velocity [tcp]` at built-in, 3 cycles" in text


def test_the_run_table_says_when_the_arm_touched_something() -> None:
    from rich.console import Console

    def text(**kw) -> str:
        console = Console(width=120, record=True)
        console.print(outcome_table(_summary(**kw)))
        return console.export_text()

    assert "contact" not in text()
    shown = text(scene_contact_cycles=4, object_contact_cycles=9)
    assert "arm on the table/floor in 4 cycles, on an object in 9" in shown


def test_explain_wraps_between_words_at_80_columns() -> None:
    runner = CliRunner()
    res = runner.invoke(app, ["explain", "example:case_study"], env={"COLUMNS": "80"})
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    assert max(len(line) for line in lines) <= 80
    words = set(res.output.split())
    info = json.loads(runner.invoke(app, ["explain", "example:case_study", "-f", "json"]).output)
    for fam in info["families"]:
        for key in fam["parameters"]:
            assert key in words or f"{key}" in res.output.replace("\n", " "), key
            assert any(key == w or w.startswith(key) for w in words), f"`{key}` was split"
