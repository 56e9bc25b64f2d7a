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
    Source,
    check_source,
    fail,
    print_diagnostics,
    read_source,
    stderr,
    stdout,
)
from reactive_dsl.cli.preflight import (
    EXIT_INTERRUPTED,
    check_duration,
    commit_or_exit,
    lint_blocks,
    prepare_out,
    robot_or_exit,
    scenario_or_exit,
    write_files,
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
    force: Annotated[
        bool, typer.Option("--force", help="Replace a non-empty --out folder.")
    ] = False,
    ignore_lint: Annotated[
        bool, typer.Option("--ignore-lint", help="Run a --program even if lint finds errors.")
    ] = False,
) -> None:
    """The paper's case study twice, robust and not, under a push: a side-by-side table.

    Exit 0 when the robust run keeps the target in the image and the walls hold, 1 otherwise.
    """
    from reactive_dsl.language import check
    from reactive_dsl.runtime.run import RunConfig, run_program

    if file is None:
        src = Source("case_study.task", CASE_STUDY_PROGRAM)
        program, diagnostics = check(CASE_STUDY_PROGRAM, src.name)
    else:
        src = read_source(file)
        program, diagnostics = check_source(src)
    if program is None:
        print_diagnostics([(src, diagnostics)], OutputFormat.text)
        raise typer.Exit(EXIT_BAD_INPUT)
    choice = robot_or_exit(None, None, None, None)
    lint_blocks(src, program, choice, ignore_lint)
    check_duration(duration, program.instruction.timeout_s)
    scenario_or_exit(scenario)
    staged = prepare_out(out, force) if out is not None else None
    runs = {}
    try:
        for label, robust in (("robust", True), ("nominal", False)):
            cfg = RunConfig(
                scenario=scenario, robust=robust, seed=seed, duration=duration,
                perception=perception.value,
            )  # fmt: skip
            with stderr.status(f"running {src.name} ({label}, scenario {scenario})..."):
                result = run_program(program, cfg)
            runs[label] = result
            if staged is not None:
                folder = staged.staging / label
                write_files(program, cfg, result, folder, not no_video, staged.final / label)
            if result.summary.interrupted:
                break
    except ReactiveDSLError as e:
        if staged is not None:
            staged.discard()
        raise fail(str(e)) from None
    except OSError as e:
        if staged is not None:
            staged.discard()
        raise fail(f"cannot write --out {out}: {e.strerror or e}") from None
    except BaseException:
        if staged is not None:
            staged.discard()
        raise
    if staged is not None:
        commit_or_exit(staged)
    if any(r.summary.interrupted for r in runs.values()):
        stderr.print(Text("interrupted: the summaries cover what ran", style="yellow"))
        raise typer.Exit(EXIT_INTERRUPTED)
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
