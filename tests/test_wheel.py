"""The wheel is self-contained: built, installed with its real dependencies into a fresh venv
(no system site-packages, so nothing can come from this machine's other installations), it
checks and runs programs from outside the checkout with its own grammar, robot assets and
built-in scenarios.

The dependencies are resolved with the checkout's ``constraints.txt`` (the versions CI tests),
so this takes a download (or pip's cache) of each: about a minute and a half here.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONSTRAINTS = ROOT / "constraints.txt"

PROBE = """
import json, pathlib, tomllib
import reactive_dsl
from reactive_dsl.language import parse
from reactive_dsl.resources import grammar_path
from reactive_dsl.robot import ARM_PATH, SCENE_PATH, Robot
from reactive_dsl.runtime.summary import shipped_schema_path

pkg = pathlib.Path(reactive_dsl.__file__).resolve().parent
scenarios = pkg / "sim" / "scenarios"
program = parse("grasp orange keep_visible wall y>=0.2 compliant")
robot = Robot.bundled()
print(json.dumps({
    "package": str(pkg),
    "grammar": str(grammar_path().resolve()),
    "walls": [w.value_m for w in program.instruction.walls],
    "robot": repr(robot),
    "schema": str(shipped_schema_path().resolve()) if shipped_schema_path().is_file() else None,
    "assets": [str(p.resolve()) for p in (SCENE_PATH, ARM_PATH) if p.is_file()],
    "scenarios": {
        name: bool(tomllib.loads((scenarios / name).read_text("utf-8")))
        for name in ("nominal.toml", "push.toml")
        if (scenarios / name).is_file()
    },
}))
"""


def _run(
    args: list[str | Path], cwd: Path, env: dict[str, str] | None = None, timeout: float = 900
) -> subprocess.CompletedProcess:
    base = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return subprocess.run(
        [str(a) for a in args],
        cwd=cwd,
        env={**base, **(env or {})},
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
    # the base interpreter, never this venv's packages: a venv made from a venv's python
    # is based on the base installation, and without --system-site-packages sees none of it
    _ok(_run([sys.executable, "-m", "venv", venv], cwd=tmp_path))
    python, rtask = venv / "bin" / "python", venv / "bin" / "rtask"
    constraints = ["-c", CONSTRAINTS] if CONSTRAINTS.is_file() else []
    _ok(_run([python, "-m", "pip", "install", "-q", *constraints, wheel], tmp_path))
    where = _run([python, "-c", "import site; print(site.getsitepackages()[0])"], tmp_path)
    site = Path(_ok(where).stdout.strip())
    # the venv sees neither the checkout nor this interpreter's installed packages
    paths = _ok(_run([python, "-c", "import json, sys; print(json.dumps(sys.path))"], tmp_path))
    seen = {Path(p).resolve() for p in json.loads(paths.stdout) if p}
    assert ROOT not in seen
    assert not seen & {Path(p).resolve() for p in sys.path if p.endswith("site-packages")}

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
    assert facts["schema"] == str(package / "runtime" / "summary.schema.json")

    # The venv's own console script, as a user runs it: the bundled examples (shipped inside
    # the package), a starter program, and a short simulated run of an example.
    work = tmp_path / "work"
    work.mkdir()
    env = {"RTASK_CACHE_DIR": str(tmp_path / "cache"), "MPLCONFIGDIR": str(tmp_path / "mpl")}
    version = _ok(_run([rtask, "--version"], cwd=work, env=env))
    assert version.stdout.strip().startswith("rtask ")
    listed = _ok(_run([rtask, "examples"], cwd=work, env=env)).stdout
    assert str(package / "examples") in listed and "case_study" in listed
    checked = _ok(_run([rtask, "check", "example:case_study"], cwd=work, env=env))
    assert checked.stdout.strip() == "example:case_study: ok"
    _ok(_run([rtask, "init"], cwd=work, env=env))
    _ok(_run([rtask, "lint", "task.task"], cwd=work, env=env))
    args = ["--perception", "truth", "--no-video", "--scenario", "push", "--out", "out"]
    _ok(_run([rtask, "run", "example:reach_point", *args], cwd=work, env=env))
    summary = json.loads((work / "out" / "summary.json").read_text("utf-8"))
    assert summary["outcome"] == "reached", summary["message"]
    assert (work / "out" / "trace.npz").is_file()
    assert any((work / "out" / "plots").iterdir())
