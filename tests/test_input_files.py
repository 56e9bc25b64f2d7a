"""Files a user hands us: MJCF includes confined, TOML bounded, strict types, strict JSON.

Every case is exit 2 with a clear message from the CLI, never a traceback.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from reactive_dsl.cli import app
from reactive_dsl.errors import RobotModelError, ScenarioError
from reactive_dsl.jsonio import dumps, write_json
from reactive_dsl.resources import check_model_files
from reactive_dsl.robot.bundled import SCENE_PATH
from reactive_dsl.sim import scenario as scenario_module
from reactive_dsl.sim.scenario import MAX_PUSH_N, parse_scenario

ROOT = Path(__file__).resolve().parents[1]
MINIMAL = str(ROOT / "programs" / "minimal.task")
runner = CliRunner()


def _strict_loads(text: str):
    def bad(name: str):
        raise ValueError(f"non-strict JSON constant {name}")

    return json.loads(text, parse_constant=bad)


@pytest.fixture
def scene_dir(tmp_path: Path) -> Path:
    """A copy of the bundled scene (scene.xml includes panda_arm.xml) in a folder of its own."""
    d = tmp_path / "model"
    d.mkdir()
    for f in SCENE_PATH.parent.iterdir():
        shutil.copy(f, d / f.name)
    return d


def _lint(robot: Path):
    return runner.invoke(app, ["lint", MINIMAL, "--robot", str(robot)])


# ---------------------------------------------------------------- MJCF
def test_include_inside_the_folder_is_followed(scene_dir: Path) -> None:
    sub = scene_dir / "parts"
    sub.mkdir()
    shutil.move(scene_dir / "panda_arm.xml", sub / "panda_arm.xml")
    scene = scene_dir / "scene.xml"
    scene.write_text(
        scene.read_text().replace('file="panda_arm.xml"', 'file="parts/panda_arm.xml"')
    )
    check_model_files(scene)
    assert _lint(scene).exit_code == 0


def test_include_escaping_through_dotdot_is_refused(scene_dir: Path, tmp_path: Path) -> None:
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    shutil.move(scene_dir / "panda_arm.xml", outside / "panda_arm.xml")
    scene = scene_dir / "scene.xml"
    scene.write_text(
        scene.read_text().replace('file="panda_arm.xml"', 'file="../elsewhere/panda_arm.xml"')
    )
    with pytest.raises(RobotModelError, match="outside the model's folder"):
        check_model_files(scene)
    res = _lint(scene)
    assert res.exit_code == 2 and "outside the model's folder" in res.output
    assert "Traceback" not in res.output


def test_absolute_include_is_refused_before_it_is_opened(scene_dir: Path) -> None:
    scene = scene_dir / "scene.xml"
    text = scene.read_text()
    scene.write_text(text.replace('file="panda_arm.xml"', 'file="/etc/passwd"'))
    res = _lint(scene)
    assert res.exit_code == 2 and "`/etc/passwd` is outside the model's folder" in res.output
    # inside the folder but written as an absolute path: refused too (paths are relative)
    scene.write_text(text.replace('file="panda_arm.xml"', f'file="{scene_dir / "panda_arm.xml"}"'))
    assert _lint(scene).exit_code == 2


def test_include_through_a_symlink_out_of_the_folder_is_refused(
    scene_dir: Path, tmp_path: Path
) -> None:
    outside = tmp_path / "real_arm.xml"
    shutil.move(scene_dir / "panda_arm.xml", outside)
    (scene_dir / "panda_arm.xml").symlink_to(outside)
    with pytest.raises(RobotModelError, match="outside"):
        check_model_files(scene_dir / "scene.xml")


def test_asset_files_and_nested_includes_are_confined(scene_dir: Path) -> None:
    arm = scene_dir / "panda_arm.xml"
    text = arm.read_text()
    arm.write_text(text.replace("<mujoco", '<mujoco><!-- x -->', 1).replace(
        "<worldbody>", '<asset><mesh name="m" file="../../etc/shadow.stl"/></asset><worldbody>', 1
    ))  # fmt: skip
    with pytest.raises(RobotModelError, match=r"panda_arm.xml:\d+: <mesh file=\.\.\.>"):
        check_model_files(scene_dir / "scene.xml")


def test_include_cycles_missing_files_and_bad_xml(scene_dir: Path) -> None:
    scene = scene_dir / "scene.xml"
    (scene_dir / "a.xml").write_text('<mujocoinclude><include file="b.xml"/></mujocoinclude>')
    (scene_dir / "b.xml").write_text('<mujocoinclude><include file="a.xml"/></mujocoinclude>')
    scene.write_text(scene.read_text().replace('file="panda_arm.xml"', 'file="a.xml"'))
    with pytest.raises(RobotModelError, match="cycle"):
        check_model_files(scene)
    scene.write_text(scene.read_text().replace('file="a.xml"', 'file="missing.xml"'))
    with pytest.raises(RobotModelError, match="not found"):
        check_model_files(scene)
    # commented out: not followed (MuJoCo ignores it too); `--` in a comment is accepted
    scene.write_text(scene.read_text().replace(
        'file="missing.xml"/>', 'file="panda_arm.xml"/><!-- --robot <include file="/etc/x"/> -->'
    ))  # fmt: skip
    check_model_files(scene)


def test_joint_range_nan_inf_is_a_clear_error(scene_dir: Path) -> None:
    arm = scene_dir / "panda_arm.xml"
    text = arm.read_text()
    arm.write_text(
        text.replace('name="joint1" range="-2.8973 2.8973"', 'name="joint1" range="nan inf"')
    )
    res = _lint(scene_dir / "scene.xml")
    assert res.exit_code == 2, res.output
    assert "joint 'joint1' has a non-finite range (nan inf)" in res.output
    res = runner.invoke(app, ["run", MINIMAL, "--robot", str(scene_dir / "scene.xml")])
    assert res.exit_code == 2 and "range" in res.output


# ---------------------------------------------------------------- TOML
def _sidecar(scene_dir: Path, data: bytes) -> Path:
    (scene_dir / "scene.robot.toml").write_bytes(data)
    return scene_dir / "scene.xml"


def test_robot_toml_not_utf8_deep_or_wrong_types_is_exit_2(scene_dir: Path) -> None:
    cases = {
        b'[frames]\ntcp = "t\xffcp"\n': ":2:9: byte 0xff is not valid UTF-8",
        b"[frames]\ntcp = " + b"[" * 3000 + b"]" * 3000 + b"\n": "nested too deeply",
        b"[frames]\ntcp = " + b"[" * 40 + b"]" * 40 + b"\n": "nested deeper than 16",
        b"[frames]\ntcp = 3\n": "frames.tcp",
        b"[frames]\ntcp = true\n": "frames.tcp",
        b"[frames\n": "invalid TOML",
    }
    for data, message in cases.items():
        res = _lint(_sidecar(scene_dir, data))
        assert res.exit_code == 2 and message in res.output, (data[:30], res.output)
        assert "Traceback" not in res.output


def test_scenario_toml_depth_size_and_encoding(tmp_path: Path) -> None:
    deep = tmp_path / "deep.toml"
    deep.write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(b'name = "caf\xe9"\n')
    for path, message in ((deep, "nested too deeply"), (bad, "latin1.toml:1:12: byte 0xe9")):
        res = runner.invoke(app, ["run", MINIMAL, "--scenario", str(path), "--no-video"])
        assert res.exit_code == 2 and message in res.output, res.output


@pytest.mark.parametrize(
    ("line", "field"),
    [
        ("force_N = [true, false, true]", "force_N"),
        ('force_N = ["1", 2, 3]', "force_N"),
        ('force_N = [1, 2, 3]\nramp_s = "0.1"', "ramp_s"),
        ("force_N = [1, 2, 3]\nramp_s = false", "ramp_s"),
        ("force_N = [1e308, 1e308, 0]", "force_N"),
        (f"force_N = [{MAX_PUSH_N + 1}, 0, 0]", "force_N"),
    ],
)
def test_scenario_types_are_strict(line: str, field: str) -> None:
    text = f'[[push]]\nstart_s = 0.3\nduration_s = 1.0\nbody = "hand"\n{line}\n'
    with pytest.raises(ScenarioError, match=rf"s.toml:\d+: field 'push\[0\].{field}'"):
        parse_scenario(text, "s.toml")


def test_string_and_bool_times_are_refused() -> None:
    for value in ('"0.3"', "true"):
        text = (
            f'[[push]]\nstart_s = {value}\nduration_s = 1.0\nbody = "hand"\nforce_N = [1, 2, 3]\n'
        )
        with pytest.raises(ScenarioError, match=r"s.toml:2: field 'push\[0\].start_s'"):
            parse_scenario(text, "s.toml")
    ok = parse_scenario(
        '[[push]]\nstart_s = 1\nduration_s = 1\nbody = "hand"\nforce_N = [0, 1, 0]\n'
    )
    assert ok.push[0].start_s == 1.0 and ok.push[0].force_N == (0.0, 1.0, 0.0)  # ints are numbers


def _pushes(n: int) -> str:
    return "".join(
        f'[[push]]\nstart_s = {0.01 * i:.2f}\nduration_s = 0.5\nbody = "hand"\n'
        f"force_N = [0, {i % 50}, 0]\n"
        for i in range(n)
    )


def test_scenario_loading_reads_each_line_once(monkeypatch) -> None:
    """Linear in size, counted (timings are in benchmarks/bench_scenario.py)."""
    made = []
    real = scenario_module._KeyLines

    class Counting(real):
        def __init__(self, text: str) -> None:
            super().__init__(text)
            made.append(self.lines_scanned)

    monkeypatch.setattr(scenario_module, "_KeyLines", Counting)
    for n in (100, 1000):
        s = parse_scenario(_pushes(n), "many.toml")
        assert len(s.push) == n
        assert s.where("push", n - 1, "body") == f"many.toml:{5 * (n - 1) + 4}"
    assert made == [500, 5000]  # one pass each: 10 x the pushes, 10 x the lines
    # an error in the last push is located without rescanning
    text = (
        _pushes(999) + '[[push]]\nstart_s = -1\nduration_s = 0.5\nbody = "h"\nforce_N = [0, 1, 0]\n'
    )
    with pytest.raises(ScenarioError, match=r"many.toml:4997: field 'push\[999\].start_s'"):
        parse_scenario(text, "many.toml")


# ---------------------------------------------------------------- strict JSON
def test_the_json_writer_never_writes_nan_or_infinity(tmp_path: Path) -> None:
    value = {
        "a": math.inf, "b": [math.nan, 1.0, -math.inf], "c": np.float64(np.inf),
        "d": np.array([1.0, np.nan]), "e": {"f": np.int64(3), "g": np.bool_(True)},
    }  # fmt: skip
    got = _strict_loads(dumps(value))
    assert got == {"a": None, "b": [None, 1.0, None], "c": None, "d": [1.0, None],
                   "e": {"f": 3, "g": True}}  # fmt: skip
    write_json(tmp_path / "x.json", value)
    assert _strict_loads((tmp_path / "x.json").read_text()) == got
    assert [p.name for p in tmp_path.iterdir()] == ["x.json"]


def test_summary_json_is_strict_even_with_non_finite_values(tmp_path: Path) -> None:
    from reactive_dsl.runtime.run import write_summary
    from reactive_dsl.runtime.summary import Stats, Summary

    stats = Stats(mean=math.nan, p50=0.0, p99=0.0, max=math.inf)
    summary = Summary(
        success=False, outcome="fault", robust=False, cycles=0, sim_time_s=0.0,
        final_position_error_m=math.nan, cycle_us=stats, qp_us=stats, qp_infeasible_cycles=0,
        wall_min_margin_m=-math.inf, visibility_min_margin_px=None, frames_target_outside=0,
        joint_limit_violations=0, torque_limit_violations=0, max_push_N=math.inf,
    )  # fmt: skip
    write_summary(summary, tmp_path)
    got = _strict_loads((tmp_path / "summary.json").read_text())
    assert got["max_push_N"] is None and got["final_position_error_m"] is None


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        # a NaN quaternion made MuJoCo's mj_forward segfault (found by tests/files fuzzing)
        ('<body name="link4" pos="0.0825 0 0" quat="0.70710678 0.70710678 0 0">',
         '<body name="link4" pos="0.0825 0 0" quat="0.70710678 0.70710678 0 nan">',
         "body 'link4' has a non-finite quat"),
        ('forcerange="-87 87"', 'forcerange="-87 0"', "torque limit of 0 N m"),
    ],
)  # fmt: skip
def test_non_finite_or_zero_model_numbers_are_errors(scene_dir: Path, old, new, message) -> None:
    arm = scene_dir / "panda_arm.xml"
    text = arm.read_text()
    assert old in text
    arm.write_text(text.replace(old, new, 1))
    res = _lint(scene_dir / "scene.xml")
    assert res.exit_code == 2 and message in res.output, res.output


def test_a_model_mujoco_warns_about_leaves_no_log_in_the_current_folder(
    scene_dir: Path, tmp_path: Path
) -> None:
    import os
    import subprocess
    import sys

    arm = scene_dir / "panda_arm.xml"
    arm.write_text(arm.read_text().replace('range="-2.8973 2.8973"', 'range="nan inf"', 1))
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run(
        [sys.executable, "-m", "reactive_dsl.cli", "lint", MINIMAL, "--robot",
         str(scene_dir / "scene.xml")],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert "NaN" in proc.stdout + proc.stderr  # MuJoCo did warn
    assert list(cwd.iterdir()) == []  # but wrote no MUJOCO_LOG.TXT here
