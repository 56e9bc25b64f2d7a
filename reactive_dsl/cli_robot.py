"""The `--robot FILE [--tcp ... --elbow ... --camera ...]` options shared by run, lint, explain."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

RobotOpt = Annotated[
    Path | None,
    typer.Option(
        "--robot",
        help="A user's MJCF (arm or scene) or URDF; frames from --tcp/--elbow/--camera or "
        "<stem>.robot.toml beside it (default: the bundled arm and scene).",
    ),
]
TcpOpt = Annotated[str | None, typer.Option("--tcp", help="TCP frame of --robot.")]
ElbowOpt = Annotated[str | None, typer.Option("--elbow", help="Elbow frame of --robot.")]
CameraOpt = Annotated[
    str | None, typer.Option("--camera", help="Eye-in-hand camera of --robot (site/body/camera).")
]


def choose(robot: Path | None, tcp: str | None, elbow: str | None, camera: str | None):
    """:func:`reactive_dsl.robot.choice.choose_robot`, raising RobotModelError on bad input."""
    from reactive_dsl.robot.choice import choose_robot

    if robot is None and (tcp or elbow or camera):
        from reactive_dsl.errors import RobotModelError

        raise RobotModelError("--tcp/--elbow/--camera name frames of a --robot file")
    return choose_robot(robot, tcp, elbow, camera)


def facts_of(choice):
    """Lint facts for the chosen robot (cached for the bundled one)."""
    from reactive_dsl.robot.facts import facts_for, scene_facts

    if choice.bundled:
        return scene_facts()
    return facts_for(choice.robot, choice.scene)
