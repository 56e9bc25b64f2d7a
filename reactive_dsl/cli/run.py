"""``rtask run``: run a program in the simulator, print the outcome, write ``--out``.

Uses the embedding API (:class:`~reactive_dsl.runtime.interpreter.Interpreter`) exactly as a
user's own loop would (see ``examples/embed_loop.py``).
"""

from __future__ import annotations

import os
import re
from datetime import datetime
from pathlib import Path
from typing import Annotated

import typer
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table
from rich.text import Text

from reactive_dsl.cli.common import (
    EXIT_FAILED,
    EXIT_OK,
    RERUN_MISSING,
    CameraOpt,
    ElbowOpt,
    ErrorScaleOpt,
    ErrorsOpt,
    ForceOpt,
    IgnoreLintOpt,
    Perception,
    RobotOpt,
    SeedOpt,
    TcpOpt,
    fail,
    read_source,
    rerun_available,
    stderr,
    stdout,
    write_rerun_file,
)
from reactive_dsl.cli.preflight import (
    EXIT_INTERRUPTED,
    check_file_out,
    prepare_out,
    run_inputs_or_exit,
    write_run,
)
from reactive_dsl.display import constraint_name, length
from reactive_dsl.errors import ReactiveDSLError


def _fmt_stats(s) -> str:
    return f"mean {s.mean:.0f} / p50 {s.p50:.0f} / p99 {s.p99:.0f} / max {s.max:.0f}"


def default_out(program_name: str, now: datetime | None = None) -> Path:
    """``runs/<timestamp>-<program>/`` in the current directory, new (a suffix if taken)."""
    stamp = (now or datetime.now()).strftime("%Y%m%d-%H%M%S")
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", program_name).strip("._") or "program"
    base = Path("runs") / f"{stamp}-{stem}"
    out, k = base, 1
    while out.exists():
        k += 1
        out = base.with_name(f"{base.name}-{k}")
    return out


def outcome_table(summary) -> Table:
    """The outcome of one run as a two-column rich table."""
    t = Table(title="rtask run", show_header=False, title_justify="left")
    t.add_column("key", style="bold")
    t.add_column("value")
    style = "green" if summary.success else "red"
    t.add_row("program", Text(summary.program_file or summary.program))
    if summary.robot is not None:
        t.add_row("robot", Text(f"{summary.robot.name} ({summary.robot.file})"))
    t.add_row("scenario", Text(summary.scenario))
    t.add_row("outcome", Text(f"{summary.outcome} ({summary.message})", style=style))
    t.add_row("success", Text(str(summary.success).lower(), style=style))
    t.add_row("robust", str(summary.robust).lower())
    t.add_row("cycles / sim time", f"{summary.cycles} / {summary.sim_time_s:.2f} s")
    t.add_row("final position error", length(summary.final_position_error_m))
    wm = summary.wall_min_margin_m
    t.add_row("wall min margin", length(wm))
    vm = summary.visibility_min_margin_px
    t.add_row("visibility min margin", "-" if vm is None else f"{vm:.1f} px")
    t.add_row("frames target outside", str(summary.frames_target_outside))
    t.add_row("QP infeasible cycles", str(summary.qp_infeasible_cycles))
    t.add_row(
        "joint / torque violations",
        f"{summary.joint_limit_violations} / {summary.torque_limit_violations}",
    )
    t.add_row("torque saturated cycles", str(summary.torque_saturated_cycles))
    if summary.target_left_image:
        t.add_row("target left the image", Text("yes", style="red"))
    if summary.scene_contact_cycles or summary.object_contact_cycles:
        # shown only when it happened: no row models either contact's reaction
        t.add_row(
            "contact",
            Text(
                f"arm on the table/floor in {summary.scene_contact_cycles} cycles, "
                f"on an object in {summary.object_contact_cycles}",
                style="yellow",
            ),
        )
    if summary.wall_crossed or summary.wall_relaxed_cycles:
        t.add_row(
            "wall",
            Text(
                f"crossed by > 1 mm: {'yes' if summary.wall_crossed else 'no'}; "
                f"relaxed in {summary.wall_relaxed_cycles} cycles",
                style="red",
            ),
        )
    if summary.errors:
        e = summary.errors
        t.add_row(
            "world errors",
            f"{e['source']} x{e['scale']:g}: encoder ±{e['encoder_bias_rad'] * 1e3:g} mrad, "
            f"pixel ±{e['pixel_bias_px']:g} px, masses ±{e['mass_scale'] * 100:g} %, "
            f"friction ±{e['friction_scale'] * 100:g} %, payload {e['payload_kg']:g} kg",
        )
    t.add_row("max push", f"{summary.max_push_N:.1f} N")
    t.add_row("cycle time (µs)", _fmt_stats(summary.cycle_us))
    t.add_row("QP time (µs)", _fmt_stats(summary.qp_us))
    for r in summary.relaxed:
        where = f"{r.line}:{r.column}" if r.line is not None else "built-in"
        t.add_row(
            "relaxed",
            Text(  # Text: `[tcp]` is not rich markup
                f"`{constraint_name(r.name, r.frames)}` at {where}, {r.cycles} cycles, "
                f"max slack {r.max_slack:.3g}"
            ),
        )
    return t


def print_robot_header(arm) -> None:
    """Once, before the run: the robot, its frames, and every default or assumption used."""
    frames = ", ".join(f"{r} = {f.kind} '{f.name}'" for r, f in arm.frames.items())
    stdout.print(Text(f"robot: {arm.name} ({arm.path.name}), {arm.n} joints; {frames}"))
    for note in arm.notes:
        stdout.print(Text(f"  note: {note}", style="yellow"))
    shown = [d for d in arm.defaults if not d.startswith("frames.")]
    if shown:
        msg = ", ".join(shown)
        stdout.print(Text(f"  defaults used: {msg} (set them in [limits]/home of "
                          f"{arm.path.stem}.robot.toml)", style="yellow"))  # fmt: skip


def run_cmd(
    file: Annotated[
        str,
        typer.Argument(help="Program file, `example:NAME` (`rtask examples`) or `-` (stdin)."),
    ],
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            "-o",
            help="Write summary.json, trace.npz, plots/ and run.mp4 here "
            "(default: runs/<timestamp>-<program>/).",
        ),
    ] = None,
    scenario: Annotated[
        str, typer.Option("--scenario", help="Built-in `nominal` or `push`, or a TOML file.")
    ] = "nominal",
    no_robust: Annotated[
        bool, typer.Option("--no-robust", help="Turn robust bounds off (for comparison).")
    ] = False,
    perception: Annotated[
        Perception,
        typer.Option("--perception", help="`camera` (rendered + OpenCV) or `truth` (+ noise)."),
    ] = Perception.camera,
    seed: SeedOpt = 0,
    duration: Annotated[
        float | None, typer.Option("--duration", help="Simulated seconds (default: timeout + 2).")
    ] = None,
    backend: Annotated[str, typer.Option("--backend", help="QP backend (CasADi conic).")] = "daqp",
    robot: RobotOpt = None,
    tcp: TcpOpt = None,
    elbow: ElbowOpt = None,
    camera: CameraOpt = None,
    no_video: Annotated[bool, typer.Option("--no-video", help="Do not render a video.")] = False,
    rerun: Annotated[
        Path | None,
        typer.Option("--rerun", help="Also write the run as a Rerun recording (FILE.rrd)."),
    ] = None,
    viewer: Annotated[
        bool,
        typer.Option("--viewer", help="Show the run live in MuJoCo's viewer (needs a display)."),
    ] = False,
    errors: ErrorsOpt = None,
    error_scale: ErrorScaleOpt = 1.0,
    calibration: Annotated[
        Path | None,
        typer.Option(
            "--calibration",
            help="A `rtask calibrate` file (default: <stem>.calib.toml beside --robot, or "
            "bundled.calib.toml here for the bundled robot, when it exists).",
        ),
    ] = None,
    no_calibration: Annotated[
        bool, typer.Option("--no-calibration", help="Ignore any calibration file.")
    ] = False,
    force: ForceOpt = False,
    ignore_lint: IgnoreLintOpt = False,
) -> None:
    """Run a program in the simulator (exit 0 success, 1 the task failed, 2 bad input,
    130 interrupted).

    Example: `rtask run example:case_study --scenario push`, or
    `rtask run my.task --perception truth --no-video --out runs/try1`.
    """
    from reactive_dsl.runtime.run import RunConfig, run_program, trace_meta

    if rerun is not None and not rerun_available():
        raise fail(RERUN_MISSING)
    if viewer:
        from reactive_dsl.report.viewer import display_problem

        problem = display_problem()
        if problem is not None:
            raise fail(f"--viewer: {problem}")
        # A software-rendered viewer (Mesa llvmpipe) takes every core by default and slows the
        # controller beside it (measured: mean cycle 2.1 ms with it, 0.74 ms with one thread).
        os.environ.setdefault("LP_NUM_THREADS", "1")
        stderr.print(Text("note: cycle timings include the viewer's load on the machine"))

    # one validation pass: nothing runs until every input is known to be usable
    src = read_source(file)
    program, choice = run_inputs_or_exit(
        src, robot, tcp, elbow, camera, ignore_lint=ignore_lint, duration=duration,
        scenario=scenario, errors=errors, error_scale=error_scale,
    )  # fmt: skip
    from reactive_dsl.runtime.calibration import calibration_path, load_calibration

    if calibration is None and not no_calibration:
        found = calibration_path(None if choice.bundled else choice.path)
        calibration = found if found.is_file() else None
    try:
        if calibration is not None and not no_calibration:
            load_calibration(calibration, choice.robot.n)  # a bad file is bad input, up front
            stderr.print(Text(f"using the calibration {calibration}"))
    except ReactiveDSLError as e:
        raise fail(str(e)) from None
    if rerun is not None:
        check_file_out(rerun, "--rerun")
    if out is None:
        out = default_out(src.path.stem if src.path is not None else "stdin")
    staged = prepare_out(out, force)
    if staged is not None:
        from reactive_dsl.sim import set_mujoco_log

        set_mujoco_log(staged.staging / "mujoco.log")  # only written if MuJoCo warns
    cfg = RunConfig(
        scenario=scenario,
        robust=False if no_robust else None,
        backend=backend,
        seed=seed,
        duration=duration,
        perception=perception.value,
        scene=None if choice.bundled else str(choice.scene),
        eye_camera=choice.frames["camera"] or "camera",
        errors=errors,
        error_scale=error_scale,
        calibration=None if no_calibration or calibration is None else str(calibration),
        arm=None if choice.bundled else choice.arm,
    )
    if not choice.bundled:
        print_robot_header(choice.arm)
    try:
        with Progress(
            TextColumn("[bold]running"),
            BarColumn(),
            TextColumn("{task.fields[t]:.2f} s simulated"),
            TimeElapsedColumn(),
            console=stderr,
            transient=True,
        ) as bar:
            task = bar.add_task("run", total=None, t=0.0)

            def progress(t: float, total: float) -> None:
                bar.update(task, completed=t, total=total, t=t)

            live = None
            if viewer:
                from reactive_dsl.report.viewer import LiveViewer

                live = LiveViewer(program)
            try:
                result = run_program(
                    program,
                    cfg,
                    robot=choice.robot,
                    progress=progress,
                    on_cycle=live.on_cycle if live else None,
                )
            finally:
                if live is not None:
                    live.close()
    except ReactiveDSLError as e:
        if staged is not None:
            staged.discard()
        raise fail(str(e)) from None
    except BaseException:
        if staged is not None:
            staged.discard()
        raise
    summary = result.summary
    summary.program_file = "" if src.path is None else src.name
    stdout.print(outcome_table(summary))
    if staged is not None:
        write_run(program, cfg, result, staged, video=not no_video)
    stdout.print(Text(f"outputs in {out}", style="bold"))
    if rerun is not None:
        trace = {name: result.trace[name] for name in result.trace.cols} | trace_meta(result)
        try:
            write_rerun_file(trace, summary.model_dump(), rerun)
        except OSError as e:
            raise fail(f"cannot write --rerun {rerun}: {e.strerror or e}") from None
    if summary.interrupted:
        stderr.print(Text("interrupted: the summary covers what ran", style="yellow"))
        raise typer.Exit(EXIT_INTERRUPTED)
    raise typer.Exit(EXIT_OK if summary.success else EXIT_FAILED)
