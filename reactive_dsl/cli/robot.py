"""``rtask robot FILE``: what the product sees in a robot file, before anything runs.

The joints with their limits and where each came from, the actuators and how they will be
driven, the frames chosen for ``tcp``/``elbow``/``camera``, the start pose, the mass, and
every default or assumption. It goes through the same model check as ``lint`` and ``run``
(:func:`reactive_dsl.cli.common.choose`), so a file it accepts is a file they accept.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich import box
from rich.table import Table
from rich.text import Text

from reactive_dsl.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_OK,
    CameraOpt,
    ElbowOpt,
    OutputFormat,
    TcpOpt,
    choose,
    stderr,
    stdout,
)
from reactive_dsl.errors import ReactiveDSLError

#: How each actuator form is driven (``plant.describe`` converts it in memory).
FORMS = {
    "servo": "axis servo as written",
    "position": "its position servo, plus the feed-forward torque",
    "intvelocity": "integrated-velocity servo run as a position servo, plus feed-forward",
    "velocity": "its velocity servo with a critically damped Kp added, plus feed-forward",
    "motor": "torque motor: axis servo supplied (tau_max at 0.15 rad, critically damped)",
    "none": "no actuator: axis servo supplied (tau_max at 0.15 rad, critically damped)",
}


def _num(v: float, unit: str = "") -> str:
    return "none" if not math.isfinite(v) else f"{v:.4g}{unit}"


def robot_cmd(
    file: Annotated[Path, typer.Argument(help="An MJCF (arm or whole scene) or URDF file.")],
    tcp: TcpOpt = None,
    elbow: ElbowOpt = None,
    camera: CameraOpt = None,
    fmt: Annotated[
        OutputFormat, typer.Option("--format", "-f", help="A table (text) or JSON.")
    ] = OutputFormat.text,
) -> None:
    """Show what rtask sees in a robot file: joints, limits and their sources, drives, frames.

    Frames and limits come from --tcp/--elbow/--camera and <stem>.robot.toml beside the file;
    exit 2 (with the reason) for a model lint and run would refuse.

    Example: `rtask robot my_arm.xml --tcp attachment_site`.
    """
    try:
        choice = choose(file, tcp, elbow, camera)
    except ReactiveDSLError as e:
        stderr.print(Text(f"error: {e}", style="bold red"))
        raise typer.Exit(EXIT_BAD_INPUT) from None
    arm = choice.arm
    info = arm.to_dict()
    info["file"] = str(file)
    if fmt is OutputFormat.json:
        sys.stdout.write(json.dumps(info, indent=2, allow_nan=False) + "\n")
        raise typer.Exit(EXIT_OK)

    stdout.print(Text(f"{arm.name} ({file}): {arm.fmt.upper()}, {arm.n} arm joints, "
                      f"{arm.mass:.2f} kg", style="bold"))  # fmt: skip
    t = Table(box=box.SIMPLE_HEAD, title="joints (limit: value, where it came from)",
              title_justify="left")  # fmt: skip
    for col in ("joint", "range (rad)", "tau_max (N m)", "dq_max (rad/s)", "ddq_max (rad/s²)",
                "home (rad)"):  # fmt: skip
        t.add_column(col)
    for i, name in enumerate(arm.joint_names):
        src = {k: v[i] for k, v in arm.sources.items()}
        rng = (
            "continuous" if arm.continuous[i] else (f"{_num(arm.q_min[i])} .. {_num(arm.q_max[i])}")
        )
        t.add_row(
            Text(name),
            Text(rng),
            Text(f"{arm.tau_max[i]:.4g}: {src['tau_max']}"),
            Text(f"{arm.dq_max[i]:.4g}: {src['dq_max']}"),
            Text(f"{arm.ddq_max[i]:.4g}: {src['ddq_max']}"),
            Text(f"{arm.q_home[i]:.4g}"),
        )
    stdout.print(t)
    dt = Table(
        box=box.SIMPLE_HEAD, title="actuators: how each joint is driven", title_justify="left"
    )
    for col in ("joint", "actuator", "form", "Kp (N m/rad)", "Kd (N m s/rad)", "driven as"):
        dt.add_column(col)
    for d in arm.drives:
        dt.add_row(Text(d.joint), Text(d.actuator or "none"), Text(d.form), f"{d.kp:.4g}",
                   f"{d.kd:.4g}", Text(FORMS.get(d.form, d.how)))  # fmt: skip
    stdout.print(dt)
    f = Table(box=box.SIMPLE_HEAD, title="frames", title_justify="left")
    for col in ("role", "frame", "chosen by"):
        f.add_column(col)
    for role, fr in arm.frames.items():
        f.add_row(role, Text(f"{fr.kind} '{fr.name}'"), Text(fr.origin))
    if "camera" not in arm.frames:
        f.add_row("camera", "none", Text("no camera frame (name one with --camera or [frames])"))
    stdout.print(f)
    stdout.print(Text(f"start pose: {arm.home_source}"))
    for note in arm.notes:
        stdout.print(Text(f"note: {note}", style="yellow"))
    if arm.defaults:
        stdout.print(Text(f"defaults used: {', '.join(arm.defaults)}", style="yellow"))
    raise typer.Exit(EXIT_OK)
