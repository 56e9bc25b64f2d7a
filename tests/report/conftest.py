"""One short run of the case study (with a push towards the wall) shared by the report tests."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
CASE_STUDY = ROOT / "programs" / "case_study.task"
# 40 N towards the wall early in the run, so a 1 s run sees the push, the wall and the estimate
EARLY_PUSH = """
name = "early_push"
description = "40 N on the hand towards the wall, t = 0.3 .. 0.8 s"

[[push]]
start_s = 0.3
duration_s = 0.5
body = "hand"
force_N = [0.0, -40.0, 0.0]
ramp_s = 0.1
"""


@dataclass
class ShortRun:
    program: Any
    config: Any
    result: Any
    out: Path
    trace: dict


@pytest.fixture(scope="session")
def short_run(tmp_path_factory: pytest.TempPathFactory) -> ShortRun:
    """The case study for 1 s with ground-truth perception, its outputs written (no report)."""
    from reactive_dsl.language import check
    from reactive_dsl.runtime.run import RunConfig, run_program, write_outputs
    from reactive_dsl.runtime.trace import load_trace

    tmp = tmp_path_factory.mktemp("short_run")
    scenario = tmp / "early_push.toml"
    scenario.write_text(EARLY_PUSH)
    program, diagnostics = check(CASE_STUDY.read_text(), str(CASE_STUDY))
    assert program is not None, diagnostics
    config = RunConfig(scenario=str(scenario), perception="truth", duration=1.0)
    result = run_program(program, config)
    out = tmp / "out"
    write_outputs(result, out)
    return ShortRun(program, config, result, out, load_trace(out))
