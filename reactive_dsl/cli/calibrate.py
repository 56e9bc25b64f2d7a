"""``rtask calibrate``: friction by least squares and robust boxes from measured residuals."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table
from rich.text import Text

from reactive_dsl.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_OK,
    CameraOpt,
    ElbowOpt,
    ErrorScaleOpt,
    ErrorsOpt,
    OutputFormat,
    RobotOpt,
    SeedOpt,
    TcpOpt,
    check_source,
    choose,
    print_diagnostics,
    read_source,
    stderr,
    stdout,
)
from reactive_dsl.errors import ReactiveDSLError

#: The robust quantities measured by default: the case study's (walls for TCP and elbow, the
#: target's image point), as `rtask reproduce` runs it.
DEFAULT_PROGRAM = "reach orange keep_visible 0 px wall y >= 0.2 m for tcp, elbow compliant robust\n"


def calibrate_cmd(
    robot: RobotOpt = None,
    tcp: TcpOpt = None,
    elbow: ElbowOpt = None,
    camera: CameraOpt = None,
    scenario: Annotated[
        str | None,
        typer.Option(
            "--scenario",
            help="Scenario of the residual runs (default: randomized pushes, as reproduce "
            "--episodes draws them); its [errors] apply unless --errors is given.",
        ),
    ] = None,
    errors: ErrorsOpt = None,
    error_scale: ErrorScaleOpt = 1.0,
    program_file: Annotated[
        str | None,
        typer.Option("--program", help="Program whose robust quantities are measured."),
    ] = None,
    episodes: Annotated[int, typer.Option("--episodes", help="Residual runs.")] = 6,
    seed: SeedOpt = 0,
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Calibration file (default: <stem>.calib.toml)."),
    ] = None,
) -> None:
    """Identify joint friction (excitation + least squares) and size the robust boxes.

    Writes ``<stem>.calib.toml`` beside the robot file (``bundled.calib.toml`` in the current
    folder for the bundled robot); ``rtask run`` then uses its friction model, and its boxes
    for a ``robust`` written without numbers.

    Example: `rtask calibrate --episodes 6 --seed 0` (writes bundled.calib.toml here).
    """
    from dataclasses import replace

    from reactive_dsl.language import check
    from reactive_dsl.runtime.calibration import (
        Calibration,
        apply_friction,
        boxes_from_runs,
        calibration_path,
        excitation,
        write_calibration,
    )
    from reactive_dsl.runtime.episodes import draw_episodes
    from reactive_dsl.runtime.run import RunConfig, error_spec, make_sim, run_program
    from reactive_dsl.sim import load_scenario, parse_scenario
    from reactive_dsl.sim.errors import check_errors_option

    if episodes < 1:
        raise _bad("--episodes must be at least 1")
    if program_file is None:
        program, diags = check(DEFAULT_PROGRAM, "case_study.task")
    else:
        src = read_source(program_file)
        program, diags = check_source(src)
        if program is None:
            print_diagnostics([(src, diags)], OutputFormat.text)
            raise typer.Exit(EXIT_BAD_INPUT)
    try:
        check_errors_option(errors, error_scale)
        choice = choose(robot, tcp, elbow, camera)
        if choice.scene is None:
            raise _bad(f"{choice.path} is a URDF: calibration simulates an MJCF scene")
        base = RunConfig(
            scenario=scenario or "nominal", robust=True, seed=seed, perception="truth",
            errors=errors, error_scale=error_scale,
            scene=None if choice.bundled else str(choice.scene),
            eye_camera=choice.frames.get("camera") or "camera",
        )  # fmt: skip
        scen = load_scenario(base.scenario)
        with stderr.status("excitation: identifying joint friction..."):
            sim = make_sim(base, scen)
            sim.set_scenario(None)  # the world's errors, no push
            fit = excitation(choice.robot, sim)
        apply_friction(choice.robot, fit)
        runs = []
        draws = draw_episodes(episodes, seed)
        for i, d in enumerate(draws):
            if scenario is None:
                sc = parse_scenario(d.scenario_toml("hand"), f"episode {i}")
                cfg = replace(base, seed=d.seed)
                sim = make_sim(cfg, sc)
                sim.set_errors(error_spec(cfg, scen), d.seed)  # --errors or the scenario's
            else:
                cfg = replace(base, seed=seed + i)
                sim = None
            with stderr.status(f"residual run {i + 1}/{episodes}..."):
                res = run_program(program, cfg, robot=choice.robot, sim=sim)
            runs.append((res.trace, res.interpreter.robot, res.interpreter.tc.walls))
        boxes, measured = boxes_from_runs(runs, base_ts(runs))
    except ReactiveDSLError as e:
        raise _bad(str(e)) from None
    cal = Calibration(
        robot=str(choice.path), friction=fit, boxes=boxes, measured=measured,
        source={"errors": errors or "scenario", "error_scale": error_scale,
                "scenario": scenario or "randomized pushes", "episodes": episodes, "seed": seed,
                "program": program.source.strip()},
    )  # fmt: skip
    path = out or calibration_path(None if choice.bundled else choice.path)
    write_calibration(cal, path)
    stdout.print(calibration_table(cal))
    stdout.print(Text(f"wrote {path}"))
    raise typer.Exit(EXIT_OK)


def base_ts(runs) -> float:
    t = runs[0][0]["t"]
    return float(t[1] - t[0])


def _bad(message: str) -> typer.Exit:
    stderr.print(Text(f"error: {message}", style="bold red"))
    return typer.Exit(EXIT_BAD_INPUT)


def calibration_table(cal) -> Table:
    t = Table(title="rtask calibrate", title_justify="left")
    t.add_column("joint")
    t.add_column("viscous (N m s/rad)")
    t.add_column("Coulomb (N m)")
    t.add_column("fit RMS (N m)")
    f = cal.friction
    for j in range(len(f.viscous)):
        t.add_row(str(j + 1), f"{f.viscous[j]:.3f}", f"{f.coulomb[j]:.3f}",
                  f"{f.rms_residual_Nm[j]:.3f}")  # fmt: skip
    for k, v in cal.boxes.items():
        t.add_row(k, f"{v:.4g}", "", "")
    return t
