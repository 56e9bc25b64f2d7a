"""``rtask reproduce``: the paper's case study, robust and not, under a push."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table
from rich.text import Text

from reactive_dsl.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_OK,
    OutputFormat,
    Perception,
    check_source,
    print_diagnostics,
    read_source,
    stderr,
    stdout,
    write_report_files,
)
from reactive_dsl.errors import ReactiveDSLError

#: The paper's case study (programs/case_study.task), built in so `rtask reproduce` runs from
#: an installed wheel too.
CASE_STUDY_PROGRAM = (
    "reach orange keep_visible 0 px wall y >= 0.2 m for tcp, elbow compliant robust\n"
)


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

    Example: `rtask reproduce --out repro` (writes repro/robust/ and repro/non_robust/).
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
                write_report_files(program, cfg, result, out / label, video=not no_video)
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
