"""One validation pass before anything runs, the output folder, SIGINT and the last resort.

Every bad input is exit 2 *before* the simulation (the outcome table is never printed); an
unexpected exception is exit 3 with one line and a saved traceback; SIGINT is exit 130 with
the summary of what ran.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from reactive_dsl.cli import app, main
from reactive_dsl.robot.bundled import SCENE_PATH

ROOT = Path(__file__).resolve().parents[2]
REACH = str(ROOT / "programs" / "reach_point.task")
FAST = ("--perception", "truth", "--no-video", "--duration", "0.4")
runner = CliRunner()


def _run(*args: str, input: str | None = None):
    return runner.invoke(app, ["run", *args], input=input)


def _no_traceback(res) -> None:
    assert "Traceback" not in res.output
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception


def _ran(res) -> bool:
    return "rtask run" in res.output  # the outcome table


# ---------------------------------------------------------------- program, robot, scenario
def test_unknown_object_is_exit_2_before_running() -> None:
    res = _run("-", *FAST, input="reach banana\n")
    assert res.exit_code == 2 and "<stdin>:1:7: error[L313]" in res.output
    assert not _ran(res)
    _no_traceback(res)


def test_grasp_of_a_body_that_is_not_an_object_is_exit_2() -> None:
    res = _run("-", *FAST, input="grasp link3\n")
    assert res.exit_code == 2 and "L313" in res.output and not _ran(res)


def test_grasp_of_a_free_body_without_a_sphere_is_exit_2(tmp_path: Path) -> None:
    """A scene of our own: the bundled arm and orange plus a free box (no sphere geom)."""
    for f in SCENE_PATH.parent.iterdir():
        shutil.copy(f, tmp_path / f.name)
    scene = tmp_path / "scene.xml"
    text = scene.read_text()
    crate = (
        '<body name="crate" pos="0.45 0.45 0.03"><freejoint name="crate"/>'
        '<geom type="box" size="0.03 0.03 0.03" mass="0.3"/></body>\n    '
    )
    scene.write_text(text.replace('<body name="orange"', crate + '<body name="orange"', 1))
    res = _run("-", *FAST, "--robot", str(scene), input="grasp crate\n")
    assert res.exit_code == 2 and "error[L316]" in res.output, res.output
    assert "`crate` has no sphere geom" in res.output and not _ran(res)
    res = runner.invoke(app, ["explain", "-", "--robot", str(scene)], input="grasp crate\n")
    assert res.exit_code == 2 and "L316" in res.output


def test_other_lint_errors_stop_the_run_unless_ignored(tmp_path: Path) -> None:
    behind = "reach [0.5, 0.0, 0.3] wall y >= 0.2\n"
    res = _run("-", *FAST, input=behind)
    assert res.exit_code == 2 and "L309" in res.output and "--ignore-lint" in res.output
    res = _run("-", *FAST, "--ignore-lint", input=behind)
    assert res.exit_code == 1 and _ran(res)
    # names that are not there stop it even then
    res = _run("-", *FAST, "--ignore-lint", input="reach banana\n")
    assert res.exit_code == 2 and not _ran(res)


@pytest.mark.parametrize("value", ["inf", "1e308", "nan", "-1", "0", "601"])
def test_bad_duration_is_exit_2(value: str) -> None:
    res = _run(REACH, "--perception", "truth", "--no-video", "--duration", value)
    assert res.exit_code == 2 and "--duration" in res.output, res.output
    assert not _ran(res)
    _no_traceback(res)


def test_a_timeout_too_long_to_simulate_is_exit_2() -> None:
    res = _run("-", "--perception", "truth", input="reach orange timeout 1000 s\n")
    assert res.exit_code == 2 and "timeout" in res.output and not _ran(res)
    res = runner.invoke(app, ["reproduce", "--duration", "inf"])
    assert res.exit_code == 2 and "--duration" in res.output


def test_bad_scenario_is_exit_2_with_its_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('[[push]]\nstart_s = 0.1\nduration_s = 0.5\nbody = "hand"\nforce_N = [1, 2]\n')
    res = _run(REACH, *FAST, "--scenario", str(bad), "--out", str(tmp_path / "o"))
    assert res.exit_code == 2 and f"{bad}:5" in res.output and not _ran(res)
    assert not (tmp_path / "o").exists()
    res = _run(REACH, *FAST, "--scenario", "no-such-scenario")
    assert res.exit_code == 2 and "unknown scenario" in res.output


# ---------------------------------------------------------------- --out
def test_out_that_is_a_file_or_not_creatable_is_exit_2_before_running(tmp_path: Path) -> None:
    afile = tmp_path / "README.md"
    afile.write_text("not a folder\n")
    res = _run(REACH, *FAST, "--out", str(afile))
    assert res.exit_code == 2 and "not a folder" in res.output and not _ran(res)
    assert afile.read_text() == "not a folder\n"
    res = _run(REACH, *FAST, "--out", str(afile / "sub"))
    assert res.exit_code == 2 and "cannot create" in res.output and not _ran(res)
    res = _run(REACH, *FAST, "--out", "/proc/rtask-x")
    assert res.exit_code == 2 and not _ran(res)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_out_in_a_read_only_folder_is_exit_2(tmp_path: Path) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    res = _run(REACH, *FAST, "--out", str(ro / "out"))
    assert res.exit_code == 2 and not _ran(res)


def test_a_second_run_into_the_same_out_is_refused_unless_forced(tmp_path: Path) -> None:
    out = tmp_path / "out"
    res = _run(REACH, *FAST, "--out", str(out))
    assert res.exit_code == 1, res.output  # ran (0.4 s: not yet reached)
    (out / "run.mp4").write_bytes(b"an older run's video")  # as a run with video leaves
    (out / "notes.txt").write_text("stale")
    res = _run(REACH, *FAST, "--out", str(out))
    assert res.exit_code == 2 and "--force" in res.output and not _ran(res)
    assert (out / "run.mp4").exists()  # refused: nothing touched
    res = _run(REACH, *FAST, "--out", str(out), "--force")
    assert res.exit_code == 1, res.output
    assert not (out / "run.mp4").exists() and not (out / "notes.txt").exists()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is True and summary["interrupted"] is False
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no staging left behind


def test_a_full_disk_is_exit_2_and_leaves_nothing(tmp_path: Path, monkeypatch) -> None:
    from reactive_dsl.runtime import run as run_module

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(run_module, "write_json", full)
    res = _run(REACH, *FAST, "--out", str(tmp_path / "out"))
    assert res.exit_code == 2 and "No space left on device" in res.output, res.output
    _no_traceback(res)
    assert list(tmp_path.iterdir()) == []


def test_mujoco_log_never_lands_in_the_current_folder(tmp_path: Path, monkeypatch) -> None:
    import mujoco

    import reactive_dsl.sim  # noqa: F401 (configures the log)

    monkeypatch.chdir(tmp_path)
    m = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body><freejoint/><geom size="0.1"/></body></worldbody></mujoco>'
    )
    d = mujoco.MjData(m)
    d.qpos[:] = float("nan")
    mujoco.mj_step(m, d)  # a warning MuJoCo logs
    assert d.warning[mujoco.mjtWarning.mjWARN_BADQPOS].number == 1
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


# ---------------------------------------------------------------- SIGINT
def test_interrupt_writes_the_summary_of_what_ran_and_exits_130(
    tmp_path: Path, monkeypatch
) -> None:
    from reactive_dsl.runtime.interpreter import Interpreter

    step = Interpreter.step
    calls = {"n": 0}

    def interrupted_step(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 60:
            raise KeyboardInterrupt  # what SIGINT's default handler raises
        return step(self, *args, **kwargs)

    monkeypatch.setattr(Interpreter, "step", interrupted_step)
    out = tmp_path / "out"
    res = _run(REACH, "--perception", "truth", "--out", str(out))
    assert res.exit_code == 130, res.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["complete"] is False
    assert summary["outcome"] == "interrupted" and summary["cycles"] == 59
    assert (out / "trace.npz").exists() and not (out / "plots").exists()


@pytest.mark.slow  # a real process and signal: ~2 min under load (the in-process one is fast)
def test_sigint_to_a_real_run(tmp_path: Path) -> None:
    out = tmp_path / "out"
    program = tmp_path / "long.task"
    program.write_text("track [0.4, 0.35, 0.3] timeout 100 s\n")  # runs its 100 s, no outcome
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "reactive_dsl.cli", "run", str(program), "--perception", "truth",
         "--no-video", "--duration", "120", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=tmp_path,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".out.partial-*")) and time.monotonic() < deadline:
        time.sleep(0.2)  # the staging folder exists once every input was validated
    # into the simulation: compiling (from the cache) and building the simulator take about a
    # second, several under load; a SIGINT before the loop is exit 130 with nothing written
    time.sleep(10.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err.decode()
    assert b"Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["complete"] is False
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


# ---------------------------------------------------------------- the last resort
def test_an_unexpected_exception_is_exit_3_with_a_saved_traceback(monkeypatch, capsys) -> None:
    from reactive_dsl.cli import check as check_module

    def broken(src):
        raise RuntimeError("a defect\nsecond line")

    monkeypatch.setattr(check_module, "check_source", broken)
    monkeypatch.setattr(sys, "argv", ["rtask", "check", REACH])
    with pytest.raises(SystemExit) as e:
        main()
    assert e.value.code == 3
    err = capsys.readouterr().err
    assert "Traceback" not in err
    line = err.strip()
    assert "\n" not in line and line.startswith("internal error: RuntimeError: a defect")
    path = Path(line.rsplit("traceback saved to ", 1)[1])
    saved = path.read_text()
    assert "Traceback" in saved and "a defect" in saved and "'check'" in saved
    path.unlink()


def test_usage_errors_stay_exit_2(monkeypatch) -> None:
    monkeypatch.setattr(sys, "argv", ["rtask", "run", "--no-such-option", REACH])
    with pytest.raises(SystemExit) as e:
        main()
    assert e.value.code == 2


@pytest.mark.parametrize(
    "args",
    [
        ["run", REACH, "--seed", "-1"],
        ["run", REACH, "--backend", "bogus", "--no-video"],
        ["run", REACH, "--perception", "x"],
        ["run", REACH, "--robot", "/nonexistent.xml"],
        ["run", REACH, "--tcp", "x"],
        ["run", REACH, "--errors", "/nonexistent.toml"],
        ["run", REACH, "--error-scale", "nan"],
        ["run", "/nonexistent.task"],
        ["reproduce", "--seed", "-3"],
        ["reproduce", "--program", "/nonexistent.task"],
        ["reproduce", "--episodes", "0", "--out", "x"],
        ["explain", REACH, "--cycle", "3"],
        ["explain", REACH, "--trace", "/nonexistent", "--cycle", "1"],
        ["lint", REACH, "--robot", "/etc/passwd"],
        ["soak", "-5", "--out", "x"],
        ["soak", "2", "--out", "/proc/x"],
        ["soak", "2", "--out", "x", "--errors", "bogus"],
    ],
)
def test_hostile_options_are_exit_2(args: list[str], tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(app, args)
    assert res.exit_code == 2, (args, res.output)
    _no_traceback(res)


def test_a_failed_write_leaves_no_half_written_out(tmp_path: Path) -> None:
    """What run, reproduce and soak wrap their writing in: a full disk is exit 2 naming
    --out, any other failure is re-raised; either way the staging folder is gone."""
    import typer

    from reactive_dsl.cli.preflight import prepare_out, writing_into

    staged = prepare_out(tmp_path / "out", force=False)
    with pytest.raises(typer.Exit) as info, writing_into(staged):
        (staged.staging / "summary.json").write_text("{")
        raise OSError(errno.ENOSPC, "No space left on device")
    assert info.value.exit_code == 2 and not staged.staging.exists()
    staged = prepare_out(tmp_path / "out", force=False)
    with pytest.raises(KeyboardInterrupt), writing_into(staged):
        raise KeyboardInterrupt
    assert not staged.staging.exists()
    staged = prepare_out(tmp_path / "out", force=False)
    with writing_into(staged):
        (staged.staging / "summary.json").write_text("{}")
    assert (staged.staging / "summary.json").exists()  # kept for the commit
