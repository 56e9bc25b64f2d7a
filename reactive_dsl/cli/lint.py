"""``rtask lint``: check programs, then lint them against the robot and scene."""

from __future__ import annotations

import typer
from rich.text import Text

from reactive_dsl.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_OK,
    CameraOpt,
    ElbowOpt,
    FilesArg,
    FormatOpt,
    OutputFormat,
    RobotOpt,
    Source,
    TcpOpt,
    check_source,
    choose,
    facts_of,
    print_diagnostics,
    read_sources,
    stderr,
)
from reactive_dsl.language import Diagnostic, has_errors
from reactive_dsl.lint import lint as run_lint


def lint_cmd(
    files: FilesArg,
    fmt: FormatOpt = OutputFormat.text,
    robot: RobotOpt = None,
    tcp: TcpOpt = None,
    elbow: ElbowOpt = None,
    camera: CameraOpt = None,
) -> None:
    """Check programs, then lint them against the robot and scene (exit 1 on lint errors).

    The robot is the bundled arm in its scene unless --robot names another.

    Example: `rtask lint example:case_study`, `rtask lint programs/ --format sarif > lint.sarif`.
    """
    from reactive_dsl.errors import RobotModelError

    try:
        facts = facts_of(choose(robot, tcp, elbow, camera))
    except RobotModelError as e:
        stderr.print(Text(f"error: {e}", style="bold red"))
        raise typer.Exit(EXIT_BAD_INPUT) from None
    results: list[tuple[Source, list[Diagnostic]]] = []
    bad_input = failed = False
    for src in read_sources(files):
        program, diagnostics = check_source(src)
        if program is None:
            bad_input = True
        else:
            diagnostics = diagnostics + run_lint(program, facts)
            failed = failed or has_errors(diagnostics)
        results.append((src, diagnostics))
    print_diagnostics(results, fmt)
    raise typer.Exit(EXIT_BAD_INPUT if bad_input else EXIT_FAILED if failed else EXIT_OK)
