"""``rtask view``: replay a recorded run in MuJoCo's viewer, with the run's overlays."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.text import Text

from reactive_dsl.cli.common import EXIT_OK, fail, read_recorded_run, stdout


def view_cmd(
    run_dir: Annotated[Path, typer.Argument(help="A folder `rtask run --out` wrote.")],
    speed: Annotated[
        float, typer.Option("--speed", help="Simulated seconds per second (2 = twice as fast).")
    ] = 1.0,
    hold: Annotated[
        bool,
        typer.Option("--hold/--no-hold", help="Keep the last frame until the window is closed."),
    ] = True,
    overlays: Annotated[
        bool,
        typer.Option("--overlays/--no-overlays", help="Draw walls, goal, paths and the push."),
    ] = True,
) -> None:
    """Replay a recorded run (its trace.npz) in MuJoCo's viewer at any speed (needs a display).

    Example: `rtask run my.task --out runs/a`, then `rtask view runs/a --speed 0.5`.
    """
    from reactive_dsl.errors import ReactiveDSLError
    from reactive_dsl.language import check
    from reactive_dsl.report.viewer import display_problem, replay

    if not speed > 0 or speed == float("inf"):
        raise fail("--speed must be a positive number")
    problem = display_problem()
    if problem is not None:
        raise fail(problem)
    trace, summary = read_recorded_run(run_dir)
    source = str(summary.get("program", ""))
    program = check(source)[0] if source else None
    scene = str(trace["scene"].item()) if "scene" in trace else ""
    try:
        frames = replay(
            program, trace, scene=scene or None, speed=speed, hold=hold, overlays=overlays
        )
    except ReactiveDSLError as e:
        raise fail(str(e)) from None
    stdout.print(Text(f"replayed {frames} frames of {run_dir}"))
    raise typer.Exit(EXIT_OK)
