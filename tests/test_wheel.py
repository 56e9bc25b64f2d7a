"""The wheel is self-contained: built, installed into a fresh venv, it checks programs with its
own grammar and ships the robot assets and built-in scenarios.

The venv sees the system's site-packages so that the heavy dependencies (MuJoCo, Pinocchio,
CasADi, ...) need no download; the package itself is installed from the wheel alone
(``--no-deps``) and must be imported from the venv, never from the source tree.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PROBE = """
import json, pathlib, tomllib
import reactive_dsl
from reactive_dsl.language import parse
from reactive_dsl.resources import grammar_path
from reactive_dsl.robot import ARM_PATH, SCENE_PATH, Robot

pkg = pathlib.Path(reactive_dsl.__file__).resolve().parent
scenarios = pkg / "sim" / "scenarios"
program = parse("grasp orange keep_visible wall y>=0.2 compliant")
robot = Robot.bundled()
print(json.dumps({
    "package": str(pkg),
    "grammar": str(grammar_path().resolve()),
    "walls": [w.value_m for w in program.instruction.walls],
    "robot": repr(robot),
    "assets": [str(p.resolve()) for p in (SCENE_PATH, ARM_PATH) if p.is_file()],
    "scenarios": {
        name: bool(tomllib.loads((scenarios / name).read_text("utf-8")))
        for name in ("nominal.toml", "push.toml")
        if (scenarios / name).is_file()
    },
}))
"""


def _run(args: list[str | Path], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return subprocess.run(
        [str(a) for a in args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def _ok(proc: subprocess.CompletedProcess) -> subprocess.CompletedProcess:
    assert proc.returncode == 0, f"{proc.args}\n{proc.stdout}\n{proc.stderr}"
    return proc


def test_wheel_installs_into_a_fresh_venv_and_works(tmp_path: Path) -> None:
    dist = tmp_path / "dist"
    _ok(_run([sys.executable, "-m", "build", "--wheel", "--outdir", dist, ROOT], cwd=ROOT))
    (wheel,) = dist.glob("reactive_dsl-*.whl")

    venv = tmp_path / "venv"
    _ok(_run([sys.executable, "-m", "venv", "--system-site-packages", venv], cwd=tmp_path))
    python, rtask = venv / "bin" / "python", venv / "bin" / "rtask"
    # --ignore-installed: the source tree's editable install is visible through the system
    # site-packages and would otherwise count as "already satisfied".
    _ok(_run([python, "-m", "pip", "install", "--no-deps", "--ignore-installed", wheel], tmp_path))
    where = _run([python, "-c", "import site; print(site.getsitepackages()[0])"], tmp_path)
    site = Path(_ok(where).stdout.strip())

    # Run from outside the checkout, so nothing can come from the source tree by accident.
    facts = json.loads(_ok(_run([python, "-c", PROBE], cwd=tmp_path)).stdout)
    package = Path(facts["package"])
    assert package == site / "reactive_dsl"
    assert not package.is_relative_to(ROOT)
    assert Path(facts["grammar"]) == package / "grammar" / "task.lark"
    assert facts["walls"] == [0.2]
    assert facts["robot"]
    assert facts["assets"] == [
        str(package / "robot" / "assets" / "scene.xml"),
        str(package / "robot" / "assets" / "panda_arm.xml"),
    ]
    assert facts["scenarios"] == {"nominal.toml": True, "push.toml": True}

    # The venv's own console script, as a user runs it in a checkout.
    checked = _ok(_run([rtask, "check", "programs/case_study.task"], cwd=ROOT))
    assert checked.stdout.strip() == "programs/case_study.task: ok"
    version = _ok(_run([rtask, "--version"], cwd=tmp_path))
    assert version.stdout.strip().startswith("rtask ")
