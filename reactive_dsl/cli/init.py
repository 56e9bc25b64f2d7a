"""``rtask init``: a starter program and scenario in the current directory, never overwriting."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.text import Text

from reactive_dsl.cli.common import EXIT_BAD_INPUT, EXIT_OK, example_path, fail, stdout

STARTER_TASK = """\
# A starter program: reach the orange of the bundled scene, keep it in the eye-in-hand
# camera's view, never let the TCP or the elbow cross the plane y = 0.2 m, and yield to a
# push. Edit it, then: rtask check {task} && rtask lint {task} && rtask run {task}
# (language reference: docs/language.md; more programs: rtask examples)
reach orange keep_visible wall y >= 0.2 m compliant
"""

STARTER_SCENARIO = """\
# A disturbance scenario for `rtask run {task} --scenario {scenario}`: timed pushes on a
# body of the scene, in newtons (world frame). Built-in scenarios: `nominal` and `push`.
name = "my_push"
description = "30 N on the hand towards the wall y = 0.2, from t = 1.0 s for 0.5 s."

[[push]]
start_s = 1.0
duration_s = 0.5
body = "hand"
force_N = [0.0, -30.0, 0.0]
ramp_s = 0.1
"""


def init_cmd(
    name: Annotated[str, typer.Argument(help="Stem of the files to write.")] = "task",
    from_example: Annotated[
        str | None,
        typer.Option("--from", help="Start from a bundled example (`rtask examples`)."),
    ] = None,
) -> None:
    """Write a starter NAME.task and NAME.scenario.toml here (an existing file is kept).

    Example: `rtask init`, then `rtask run task.task --scenario task.scenario.toml`;
    `rtask init corridor --from corridor` copies an example.
    """
    task, scenario = Path(f"{name}.task"), Path(f"{name}.scenario.toml")
    if from_example is not None:
        try:
            program = example_path(from_example).read_text("utf-8")
        except FileNotFoundError as exc:
            raise fail(str(exc), EXIT_BAD_INPUT) from None
    else:
        program = STARTER_TASK.format(task=task)
    files = {task: program, scenario: STARTER_SCENARIO.format(task=task, scenario=scenario)}
    wrote = kept = 0
    for path, text in files.items():
        try:
            with path.open("x", encoding="utf-8") as f:  # "x": never overwrite
                f.write(text)
        except FileExistsError:
            stdout.print(Text(f"kept {path} (it exists)"))
            kept += 1
            continue
        except OSError as exc:
            raise fail(f"cannot write {path}: {exc.strerror or type(exc).__name__}") from None
        stdout.print(Text(f"wrote {path}"))
        wrote += 1
    stdout.print(Text(f"next: rtask check {task} && rtask run {task} --scenario {scenario}"))
    raise typer.Exit(EXIT_OK)
