"""Fuzz the files around the language: scenario TOML, ``.robot.toml``, robot MJCF.

Every mutant is read the way ``rtask`` reads it and must give a usable object or the stage's
own error naming the file (see ``fuzzing.py``); 0 tracebacks. The default run is bounded
(a few seconds); ``pytest -m slow`` runs many more.
"""

from __future__ import annotations

import random
import shutil
import traceback
from pathlib import Path

import pytest
from typer.testing import CliRunner

from reactive_dsl.cli import app

from . import fuzzing

ROOT = Path(__file__).resolve().parents[2]


def _fuzz(tmp: Path, kind: str, seeds: range) -> tuple[dict[str, int], list[str]]:
    counts = {"ok": 0, "error": 0}
    failures: list[str] = []
    (tmp / "clean").mkdir()
    model = fuzzing.model_folder(tmp / "clean")
    for seed in seeds:
        rng = random.Random(seed)
        what = ""
        try:
            if kind == "scenario":
                data = fuzzing.scenario_mutant(rng)
                what = repr(data[:100])
                path = tmp / f"s{seed}.toml"
                path.write_bytes(data)
                counts[fuzzing.check_scenario(path)] += 1
            elif kind == "sidecar":
                data = fuzzing.sidecar_mutant(rng)
                what = repr(data[:100])
                counts[fuzzing.check_sidecar(model.parent, data)] += 1
            else:
                folder = tmp / f"m{seed}"
                shutil.copytree(model.parent, folder)
                (folder / "scene.robot.toml").unlink(missing_ok=True)
                what = fuzzing.mjcf_mutant(rng, folder)
                counts[fuzzing.check_robot(folder / "scene.xml")] += 1
                shutil.rmtree(folder)
        except Exception:
            failures.append(f"{kind} seed {seed}: {what}\n{traceback.format_exc()}")
    return counts, failures


@pytest.mark.parametrize(("kind", "count"), [("scenario", 600), ("sidecar", 400), ("mjcf", 25)])
def test_mutated_files_never_crash(tmp_path: Path, kind: str, count: int) -> None:
    counts, failures = _fuzz(tmp_path, kind, range(count))
    assert failures == [], "\n".join(failures[:3])
    # the mutations reach past the first check: some mutants are still valid files
    assert counts["ok"] > 0 and counts["error"] > 0, counts


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "count"), [("scenario", 20000), ("sidecar", 5000), ("mjcf", 600)])
def test_many_mutated_files_never_crash(tmp_path: Path, kind: str, count: int) -> None:
    _, failures = _fuzz(tmp_path, kind, range(10_000, 10_000 + count))
    assert failures == [], "\n".join(failures[:3])


def test_the_cli_turns_bad_files_into_exit_2(tmp_path: Path) -> None:
    """A few mutants through `rtask run` / `rtask lint`: exit 2 or a normal exit, no traceback."""
    runner = CliRunner()
    model = fuzzing.model_folder(tmp_path)
    program = str(ROOT / "programs" / "minimal.task")
    for seed in range(12):
        rng = random.Random(seed)
        data = fuzzing.scenario_mutant(rng)
        (tmp_path / "s.toml").write_bytes(data)
        args = ["run", program, "--scenario", str(tmp_path / "s.toml"), "--duration", "0.05",
                "--perception", "truth", "--no-video"]  # fmt: skip
        res = runner.invoke(app, args)
        assert res.exit_code in (0, 1, 2), (data[:80], res.output)
        assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
        (tmp_path / "scene.robot.toml").write_bytes(fuzzing.sidecar_mutant(rng))
        res = runner.invoke(app, ["lint", program, "--robot", str(model)])
        assert res.exit_code in (0, 1, 2), res.output
        assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
