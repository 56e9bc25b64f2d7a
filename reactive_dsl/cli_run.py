"""``rtask run``: run a program in the bundled MuJoCo scene, print the outcome, write ``--out``.

Registered on :data:`reactive_dsl.cli.app` when :mod:`reactive_dsl.cli` is imported. Uses the
embedding API (:class:`~reactive_dsl.runtime.interpreter.Interpreter`) exactly as a user's own
loop would (see ``examples/embed_loop.py``).
"""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table
from rich.text import Text

from reactive_dsl.cli import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_OK,
    OutputFormat,
    app,
    check_source,
    print_diagnostics,
    read_source,
    stderr,
    stdout,
)
from reactive_dsl.cli_robot import CameraOpt, ElbowOpt, RobotOpt, TcpOpt, choose
from reactive_dsl.errors import ReactiveDSLError


class Perception(StrEnum):
    """Where the target's position comes from."""

    camera = "camera"
    truth = "truth"


def _fmt_stats(s) -> str:
    return f"mean {s.mean:.0f} / p50 {s.p50:.0f} / p99 {s.p99:.0f} / max {s.max:.0f}"


def outcome_table(summary) -> Table:
    """The outcome of one run as a two-column rich table."""
    t = Table(title="rtask run", show_header=False, title_justify="left")
    t.add_column("key", style="bold")
    t.add_column("value")
    style = "green" if summary.success else "red"
    t.add_row("outcome", Text(f"{summary.outcome} ({summary.message})", style=style))
    t.add_row("success", Text(str(summary.success).lower(), style=style))
    t.add_row("robust", str(summary.robust).lower())
    t.add_row("cycles / sim time", f"{summary.cycles} / {summary.sim_time_s:.2f} s")
    t.add_row("final position error", f"{summary.final_position_error_m * 1000:.1f} mm")
    wm = summary.wall_min_margin_m
    t.add_row("wall min margin", "-" if wm is None else f"{wm * 1000:.1f} mm")
    vm = summary.visibility_min_margin_px
    t.add_row("visibility min margin", "-" if vm is None else f"{vm:.1f} px")
    t.add_row("frames target outside", str(summary.frames_target_outside))
    t.add_row("QP infeasible cycles", str(summary.qp_infeasible_cycles))
    t.add_row(
        "joint / torque violations",
        f"{summary.joint_limit_violations} / {summary.torque_limit_violations}",
    )
    t.add_row("max push", f"{summary.max_push_N:.1f} N")
    t.add_row("cycle time (µs)", _fmt_stats(summary.cycle_us))
    t.add_row("QP time (µs)", _fmt_stats(summary.qp_us))
    for r in summary.relaxed:
        where = f"{r.line}:{r.column}" if r.line is not None else "built-in"
        t.add_row(
            "relaxed", f"`{r.name}` at {where}, {r.cycles} cycles, max slack {r.max_slack:.3g}"
        )
    return t


def _write_report(program, cfg, result, out: Path, video: bool) -> None:
    """Figures and the replay video, after the run (they never touch the controller's timing)."""
    from reactive_dsl.report import write_report

    columns = (TextColumn("[bold]writing {task.description}"), BarColumn())
    with Progress(*columns, console=stderr, transient=True) as bar:
        task = bar.add_task("plots", total=None)

        def progress(what: str, done: float, total: float | None) -> None:
            bar.update(task, description=what, completed=done, total=total)

        files = write_report(program, cfg, result, out, video=video, progress=progress)
    stdout.print(Text(f"wrote {len(files.plots)} figures to {out / 'plots'}"))
    if files.video is not None:
        stdout.print(Text(f"wrote {files.video.path} ({files.video.frames} frames)"))
    elif files.video_error is not None:
        stderr.print(Text(f"video: not rendered: {files.video_error}", style="yellow"))


@app.command("run")
def run_cmd(
    file: Annotated[str, typer.Argument(help="Program file; `-` reads standard input.")],
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Write summary.json, trace.npz, plots/ and run.mp4 here."),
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
    seed: Annotated[int, typer.Option("--seed", help="Seed of noise and perception.")] = 0,
    duration: Annotated[
        float | None, typer.Option("--duration", help="Simulated seconds (default: timeout + 2).")
    ] = None,
    backend: Annotated[str, typer.Option("--backend", help="QP backend (CasADi conic).")] = "daqp",
    robot: RobotOpt = None,
    tcp: TcpOpt = None,
    elbow: ElbowOpt = None,
    camera: CameraOpt = None,
    no_video: Annotated[bool, typer.Option("--no-video", help="Do not render a video.")] = False,
) -> None:
    """Run a program in the simulator (exit 0 success, 1 the task failed, 2 bad input)."""
    from reactive_dsl.runtime.run import RunConfig, run_program, write_outputs

    src = read_source(file)
    program, diagnostics = check_source(src)
    if program is None:
        print_diagnostics([(src, diagnostics)], OutputFormat.text)
        raise typer.Exit(EXIT_BAD_INPUT)
    try:
        choice = choose(robot, tcp, elbow, camera)
    except ReactiveDSLError as e:
        stderr.print(Text(f"error: {e}", style="bold red"))
        raise typer.Exit(EXIT_BAD_INPUT) from None
    if choice.scene is None:
        stderr.print(
            Text(
                f"error: {choice.path} is a URDF: `rtask run` simulates an MJCF scene (lint and "
                "explain take a URDF; a real arm runs it through the embedding API)",
                style="bold red",
            )
        )
        raise typer.Exit(EXIT_BAD_INPUT)
    if duration is not None and not duration > 0:
        stderr.print(Text("error: --duration must be positive", style="bold red"))
        raise typer.Exit(EXIT_BAD_INPUT)
    cfg = RunConfig(
        scenario=scenario,
        robust=False if no_robust else None,
        backend=backend,
        seed=seed,
        duration=duration,
        perception=perception.value,
        scene=None if choice.bundled else str(choice.scene),
        eye_camera=choice.frames["camera"] or "camera",
    )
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

            result = run_program(program, cfg, robot=choice.robot, progress=progress)
    except ReactiveDSLError as e:
        stderr.print(Text(f"error: {e}", style="bold red"))
        raise typer.Exit(EXIT_BAD_INPUT) from None
    summary = result.summary
    stdout.print(outcome_table(summary))
    if out is not None:
        write_outputs(result, out)
        stdout.print(Text(f"wrote {out / 'summary.json'} and {out / 'trace.npz'}"))
        _write_report(program, cfg, result, out, video=not no_video)
    raise typer.Exit(EXIT_OK if summary.success else EXIT_FAILED)


@app.command("bench")
def bench_cmd(
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Write the figures as JSON here.")
    ] = None,
    quick: Annotated[bool, typer.Option("--quick", help="Fewer cycles (a smoke run).")] = False,
) -> None:
    """Time the controller step, its parts, mink beside it, scaling and real-time factors."""
    import json

    from reactive_dsl.bench import run_bench

    with stderr.status("benchmarking (seconds; the first run also compiles, ~30 s)..."):
        r = run_bench(quick=quick)
    t = Table(title=f"rtask bench ({r['cpu']}, Python {r['python']})", title_justify="left")
    t.add_column("measure", style="bold")
    t.add_column("p50 µs", justify="right")
    t.add_column("p99 µs", justify="right")
    t.add_column("max µs", justify="right")
    s = r["step_us"]
    t.add_row(f"Interpreter.step ({r['rows']} rows)", f"{s['p50']:.1f}", f"{s['p99']:.1f}",
              f"{s['max']:.1f}")  # fmt: skip
    for name, v in r["components_us"].items():
        t.add_row(f"  {name}", f"{v:.1f}", "", "")
    si = r["step_interleaved_us"]
    t.add_row("step, interleaved with mink", f"{si['p50']:.1f}", f"{si['p99']:.1f}",
              f"{si['max']:.1f}")  # fmt: skip
    if r["mink_us"] is not None:
        mk = r["mink_us"]
        t.add_row("mink (update + solve_ik)", f"{mk['p50']:.1f}", f"{mk['p99']:.1f}",
                  f"{mk['max']:.1f}")  # fmt: skip
        t.add_row("ratio ours / mink (p50)", f"{r['ratio_vs_mink']:.2f}", "", "")
    fw = r["machine_jitter_us"]
    t.add_row("fixed workload (machine jitter)", f"{fw['p50']:.1f}", f"{fw['p99']:.1f}",
              f"{fw['max']:.1f}")  # fmt: skip
    j = r["jit"]
    t.add_row(f"step compiled ({'yes' if j['compiled'] else 'no'}) / virtual machine",
              f"{j['p50']:.1f} / {j['vm_p50']:.1f}", "", "")  # fmt: skip
    for sc in r["scaling"]:
        t.add_row(f"step, {sc['walls']} walls ({sc['rows']} rows; QP {sc['qp_p50']:.1f})",
                  f"{sc['p50']:.1f}", "", "")  # fmt: skip
    for sc in r["scaling_dof"]:
        t.add_row(f"step, {sc['dof']}-joint chain ({sc['rows']} rows)", f"{sc['p50']:.1f}", "", "")
    for name, b in r["backends"].items():
        if "error" in b:
            t.add_row(f"backend {name}", "error", "", b["error"][:40])
        else:
            t.add_row(f"backend {name} (non-optimal {b['not_optimal_cycles']})",
                      f"{b['p50']:.1f}", "", "")  # fmt: skip
    rtf = f"{r['realtime_factor_truth']:.1f}x / {r['realtime_factor_camera']:.1f}x"
    t.add_row("real-time factor, truth / camera", rtf, "", "")
    t.add_row("bytes allocated per step", f"{r['alloc_bytes_per_step']:.0f}", "", "")
    stdout.print(t)
    if out is not None:
        out.write_text(json.dumps(r, indent=2) + "\n")
        stdout.print(Text(f"wrote {out}"))
    raise typer.Exit(EXIT_OK)


#: The paper's case study (programs/case_study.task), built in so `rtask reproduce` runs from
#: an installed wheel too.
CASE_STUDY_PROGRAM = (
    "reach orange keep_visible 0 px wall y >= 0.2 m for tcp, elbow compliant robust\n"
)


@app.command("reproduce")
def reproduce_cmd(
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Write both runs here (robust/ and nominal/)."),
    ] = None,
    file: Annotated[
        str | None, typer.Option("--program", help="Another program (default: the case study).")
    ] = None,
    scenario: Annotated[str, typer.Option("--scenario", help="Disturbance scenario.")] = "push",
    perception: Annotated[
        Perception, typer.Option("--perception", help="`camera` or `truth`.")
    ] = Perception.camera,
    duration: Annotated[
        float | None, typer.Option("--duration", help="Simulated seconds per run.")
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="Seed of noise and perception.")] = 0,
    no_video: Annotated[bool, typer.Option("--no-video", help="Do not render videos.")] = False,
) -> None:
    """The paper's case study twice, robust and not, under a push: a side-by-side table.

    Exit 0 when the robust run keeps the target in the image and the walls hold, 1 otherwise.
    """
    from reactive_dsl.language import check
    from reactive_dsl.runtime.run import RunConfig, run_program, write_outputs

    if file is None:
        program, diagnostics = check(CASE_STUDY_PROGRAM, "case_study.task")
        src_name = "case_study.task"
    else:
        src = read_source(file)
        program, diagnostics = check_source(src)
        src_name = src.name
        if program is None:
            print_diagnostics([(src, diagnostics)], OutputFormat.text)
            raise typer.Exit(EXIT_BAD_INPUT)
    if duration is not None and not duration > 0:
        stderr.print(Text("error: --duration must be positive", style="bold red"))
        raise typer.Exit(EXIT_BAD_INPUT)
    runs = {}
    try:
        for label, robust in (("robust", True), ("nominal", False)):
            cfg = RunConfig(
                scenario=scenario, robust=robust, seed=seed, duration=duration,
                perception=perception.value,
            )  # fmt: skip
            with stderr.status(f"running {src_name} ({label}, scenario {scenario})..."):
                result = run_program(program, cfg)
            runs[label] = result
            if out is not None:
                write_outputs(result, out / label)
                _write_report(program, cfg, result, out / label, video=not no_video)
    except ReactiveDSLError as e:
        stderr.print(Text(f"error: {e}", style="bold red"))
        raise typer.Exit(EXIT_BAD_INPUT) from None
    stdout.print(comparison_table(runs["robust"].summary, runs["nominal"].summary, scenario))
    r = runs["robust"].summary
    held = r.frames_target_outside == 0 and (
        r.wall_min_margin_m is None or r.wall_min_margin_m >= -0.001
    )
    raise typer.Exit(EXIT_OK if held else EXIT_FAILED)


def comparison_table(robust, nominal, scenario: str) -> Table:
    """The robust and the nominal run side by side, with the paper's figures."""
    t = Table(title=f"case study under `{scenario}`", title_justify="left")
    t.add_column("", style="bold")
    t.add_column("robust")
    t.add_column("not robust")
    t.add_column("paper (section 6)")

    def mm(v: float | None) -> str:
        return "-" if v is None else f"{v * 1000:.1f} mm"

    def px(v: float | None) -> str:
        return "-" if v is None else f"{v:.1f} px"

    rows = [
        ("outcome", robust.outcome, nominal.outcome, "robust: reached; not: object lost"),
        ("cycles target outside image", str(robust.frames_target_outside),
         str(nominal.frames_target_outside), "robust: 0; not: > 0"),
        ("smallest visibility margin", px(robust.visibility_min_margin_px),
         px(nominal.visibility_min_margin_px), ""),
        ("smallest wall margin", mm(robust.wall_min_margin_m), mm(nominal.wall_min_margin_m),
         "walls hold in both"),
        ("final position error", mm(robust.final_position_error_m),
         mm(nominal.final_position_error_m), ""),
        ("largest push", f"{robust.max_push_N:.0f} N", f"{nominal.max_push_N:.0f} N",
         "a human push"),
        ("QP time mean / max", f"{robust.qp_us.mean:.0f} / {robust.qp_us.max:.0f} µs",
         f"{nominal.qp_us.mean:.0f} / {nominal.qp_us.max:.0f} µs", "360 / < 700 µs"),
        ("cycle time p50 / max", f"{robust.cycle_us.p50:.0f} / {robust.cycle_us.max:.0f} µs",
         f"{nominal.cycle_us.p50:.0f} / {nominal.cycle_us.max:.0f} µs", "-"),
        ("QP infeasible cycles", str(robust.qp_infeasible_cycles),
         str(nominal.qp_infeasible_cycles), ""),
    ]  # fmt: skip
    for row in rows:
        t.add_row(*row)
    return t
