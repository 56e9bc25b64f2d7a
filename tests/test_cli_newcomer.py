"""What a newcomer and the tools around them see: bundled examples, `rtask init`, default run
directories, did-you-mean fixes, directories and globs, CI annotation formats, `fmt --diff`."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from reactive_dsl import __version__
from reactive_dsl.cli import app
from reactive_dsl.resources import example_programs
from reactive_dsl.sim import load_scenario

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


def run(*args: str | Path, stdin: str | None = None) -> tuple[int, str]:
    result = runner.invoke(app, [str(a) for a in args], input=stdin)
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result.exit_code, result.output


def test_examples_lists_every_bundled_program() -> None:
    code, out = run("examples")
    assert code == 0
    names = sorted(p.stem for p in (ROOT / "programs").glob("*.task"))
    assert sorted(example_programs()) == names
    for name in names:
        assert name in out
    assert "reach orange keep_visible 0 px wall y >= 0.2 m" in out  # the program, not a path


@pytest.mark.parametrize("command", ["check", "lint", "explain"])
def test_example_names_are_programs(command: str) -> None:
    code, out = run(command, "example:case_study")
    assert code == 0, out


def test_unknown_example_and_missing_file_say_where_the_examples_are(tmp_path: Path) -> None:
    code, out = run("check", "example:nope")
    assert code == 2
    assert "no bundled example `nope`; there are: case_study," in out
    code, out = run("run", tmp_path / "missing.task")
    assert code == 2
    assert "`rtask examples` lists the bundled programs (in " in out
    assert "example:NAME" in out


def test_init_writes_a_starter_program_and_scenario_and_never_overwrites(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    code, out = run("init")
    assert code == 0, out
    task, scenario = tmp_path / "task.task", tmp_path / "task.scenario.toml"
    assert run("check", task)[0] == 0
    assert run("lint", task)[0] == 0
    assert run("fmt", "--check", task)[0] == 0  # the starter is in canonical form
    assert load_scenario(str(scenario)).push  # a scenario `rtask run --scenario` accepts
    task.write_text("reach orange\n")
    code, out = run("init")
    assert code == 0 and "kept task.task (it exists)" in out
    assert task.read_text() == "reach orange\n"
    code, out = run("init", "corridor", "--from", "corridor")
    assert code == 0
    assert (tmp_path / "corridor.task").read_text() == example_programs()["corridor"].read_text()
    assert run("init", "x", "--from", "nope")[0] == 2


def test_run_without_out_writes_a_run_directory_and_the_table_names_the_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    args = ("--perception", "truth", "--no-video", "--duration", "0.6")
    code, out = run("run", "example:reach_point", *args)
    assert code == 1, out  # 0.6 s is too short to arrive: the task failed (timeout)
    (made,) = (tmp_path / "runs").iterdir()
    assert re.fullmatch(r"\d{8}-\d{6}-reach_point", made.name)
    assert f"outputs in runs/{made.name}" in out.replace("\\", "/")
    summary = json.loads((made / "summary.json").read_text())
    assert summary["rtask_version"] == __version__
    assert summary["program_file"] == "example:reach_point"
    assert "\nreach [0.5, -0.1, 0.4] speed <= 0.2 m/s" in summary["program"]
    assert summary["robot"]["file"] == "scene.xml" and summary["robot"]["name"]
    assert len(summary["robot"]["joints"]) == 7 and "tcp" in summary["robot"]["frames"]
    assert summary["scenario"] == "nominal"
    robot = f"{summary['robot']['name']} (scene.xml)"
    for row in ("program", "example:reach_point", "robot", robot, "scenario"):
        assert row in out
    # a second run in the same second gets its own directory
    assert run("run", "example:reach_point", *args)[0] == 1
    assert len(list((tmp_path / "runs").iterdir())) == 2


def test_check_fix_applies_the_did_you_mean_hints(tmp_path: Path) -> None:
    path = tmp_path / "typos.task"
    path.write_text("# keep me\nreech orange keep_visibel wall y>=0.2 complaint tolerance 5 mmm\n")
    code, out = run("check", "--fix", path)
    assert code == 0, out
    fixed = "# keep me\nreach orange keep_visible wall y>=0.2 compliant tolerance 5 mm\n"
    assert path.read_text() == fixed
    assert "fixed 4 in" in out
    # nothing to fix: the file is left alone, errors without a suggestion still fail
    path.write_text("reach orange wall q >= 0.2 speed <= 3 s\n")
    before = path.read_text()
    assert run("check", "--fix", path)[0] == 2
    assert path.read_text() == before


def test_directories_and_globs_expand_to_programs(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    (tmp_path / "a.task").write_text("reach orange\n")
    (tmp_path / "b.task").write_text("reach orange\n")
    (tmp_path / "sub" / "c.task").write_text("reech orange\n")
    code, out = run("check", tmp_path)
    assert code == 0 and out.count(": ok") == 2  # a directory: its own *.task files
    code, out = run("check", f"{tmp_path}/**/*.task")
    assert code == 2 and out.count(": ok") == 2 and "c.task:1:1: error[E103]" in out
    code, out = run("fmt", "--check", ROOT / "programs")
    assert code == 0, out  # every bundled program is in canonical form
    code, out = run("lint", "-f", "json", tmp_path)
    assert code == 0 and json.loads(out) == {"diagnostics": []}


def test_json_github_and_sarif_name_the_file(tmp_path: Path) -> None:
    path = tmp_path / "bad, file.task"
    path.write_text("reach orange\n  keep_visable\n")
    code, out = run("check", "-f", "json", path)
    (d,) = json.loads(out)["diagnostics"]
    assert code == 2 and d["file"] == str(path) and (d["line"], d["column"]) == (2, 3)
    code, out = run("check", "-f", "github", path)
    escaped = str(path).replace(",", "%2C").replace(":", "%3A")
    assert code == 2
    assert out == (
        f"::error file={escaped},line=2,col=3,endLine=2,endColumn=15,title=E104 "
        "unknown-modifier::E104: unknown modifier `keep_visable` (hint: did you mean "
        "`keep_visible`?)\n"
    )
    code, out = run("lint", "-f", "sarif", path, ROOT / "programs" / "minimal.task")
    log = json.loads(out)
    assert code == 2 and log["version"] == "2.1.0"
    (sarif_run,) = log["runs"]
    assert sarif_run["tool"]["driver"]["rules"][0]["id"] == "E104"
    (result,) = sarif_run["results"]
    loc = result["locations"][0]["physicalLocation"]
    assert loc["artifactLocation"]["uri"] == path.as_posix()
    assert loc["region"] == {"startLine": 2, "startColumn": 3, "endLine": 2, "endColumn": 15}
    assert result["level"] == "error" and result["ruleId"] == "E104"
    code, out = run("check", "-f", "json", "example:minimal")
    assert code == 0 and json.loads(out) == {"diagnostics": []}


def test_fmt_diff_prints_a_unified_diff_and_writes_nothing(tmp_path: Path) -> None:
    path = tmp_path / "messy.task"
    path.write_text("reach   orange  wall y>=0.2\n")
    code, out = run("fmt", "--diff", path)
    assert code == 1
    assert f"--- a/{path}" in out and f"+++ b/{path}" in out
    assert "-reach   orange  wall y>=0.2\n+reach orange wall y >= 0.2 m\n" in out
    assert path.read_text() == "reach   orange  wall y>=0.2\n"
    run("fmt", path)
    assert run("fmt", "--diff", path) == (0, "")


def test_every_command_help_has_an_example() -> None:
    names = [c.name for c in app.registered_commands]
    assert {"check", "lint", "fmt", "run", "examples", "init"} <= set(names)
    for name in names:
        code, out = run(name, "--help")
        assert code == 0 and "Example" in out, f"`rtask {name} --help` has no example"


def test_a_bare_length_too_large_for_metres_suggests_the_unit() -> None:
    from reactive_dsl.cli.check import apply_suggestions
    from reactive_dsl.language import parse
    from reactive_dsl.lint import lint

    text = "reach [50, 30, 0.45] wall y<=20 wall z <= 90"
    found = [d for d in lint(parse(text)) if d.code == "L318"]
    assert [(d.span.column, d.hint) for d in found] == [
        (8, "did you mean `50 cm`?"),
        (12, "did you mean `30 cm`?"),
        (30, "did you mean `20 cm`?"),
        (43, "did you mean `90 cm`?"),
    ]
    assert (
        found[2].message == "wall y value `20` is 20 m (a bare length is in metres): beyond any arm"
    )
    fixed, applied = apply_suggestions(text, found)
    assert (fixed, applied) == ("reach [50 cm, 30 cm, 0.45] wall y<=20 cm wall z <= 90 cm", 4)
    assert [d for d in lint(parse(fixed)) if d.code == "L318"] == []
    code, out = run("lint", "-", stdin="reach orange wall y<=45\n")
    assert code == 1 and "did you mean `45 cm`?" in out


@pytest.mark.parametrize("source", ["truth", "camera"])
def test_a_lost_target_blames_the_camera_only_when_a_camera_perceives(source: str) -> None:
    import numpy as np

    from reactive_dsl.language import parse
    from reactive_dsl.robot import Robot
    from reactive_dsl.runtime import Interpreter, Measurements

    robot = Robot.bundled()
    q, dq = robot.q_home.copy(), np.zeros(robot.n)
    never = Interpreter(parse("reach orange"), robot)
    m = Measurements(target_lost=True, target_source=source)
    assert never.step(q, dq, m, 0.0).status.outcome == "lost_target"
    seen = Interpreter(parse("reach orange"), robot)
    m = Measurements(target_position=np.array([0.4, 0.4, 0.1]), target_valid=True)
    m.target_source = source
    seen.step(q, dq, m, 0.0)
    m.target_valid, m.target_lost = False, True
    assert seen.step(q, dq, m, 0.004).status.outcome == "lost_target"
    messages = never.status.message + " / " + seen.status.message
    if source == "truth":
        assert "camera" not in messages, messages
        assert "`orange` was never inside the image" in never.status.message
        assert "`orange` left the image" in seen.status.message
    else:
        assert messages == "`orange` was never seen by the camera / `orange` was lost by the camera"


def test_pre_commit_hooks_name_real_commands_on_task_files(tmp_path: Path) -> None:
    yaml = pytest.importorskip("yaml")
    hooks = yaml.safe_load((ROOT / ".pre-commit-hooks.yaml").read_text("utf-8"))
    assert {h["id"] for h in hooks} == {"rtask-fmt", "rtask-check", "rtask-lint"}
    good, bad = tmp_path / "good.task", tmp_path / "bad.task"
    good.write_text("reach orange\n")
    bad.write_text("reach orange wall y <= 20\n")  # checks, fmt-clean, but lint L318
    for hook in hooks:
        program, command = hook["entry"].split()
        assert program == "rtask" and hook["language"] == "python"
        assert re.search(hook["files"], "programs/x.task")
        assert not re.search(hook["files"], "x.task.bak")
        assert run(command, good)[0] == 0
    assert run("lint", bad)[0] == 1


def test_shell_completion_is_on() -> None:
    code, out = run("--help")
    assert code == 0 and "--install-completion" in out and "--show-completion" in out
