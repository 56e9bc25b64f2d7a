"""The ``rtask`` command line: a typer app assembled from one module per command.

Each command lives in its own module of this package and imports only
:mod:`reactive_dsl.cli.common`; this module imports the commands and registers them, so there
is no import cycle. Exit codes are in DESIGN.md and :mod:`reactive_dsl.cli.common`.
"""

from __future__ import annotations

import os
import sys
import tempfile
import traceback
from pathlib import Path
from typing import Annotated

import typer
from rich.text import Text

from reactive_dsl import __version__
from reactive_dsl.cli import (  # one per line: each command is one module
    bench,
    calibrate,
    check,
    examples,
    explain,
    export,
    fmt,
    init,
    lint,
    lsp,
    reproduce,
    robot,
    run,
    soak,
    sweep,
    view,
)
from reactive_dsl.cli.common import (
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_OK,
    check_source,
    decode_source,
    read_source,
    stderr,
    stdout,
)

__all__ = ["app", "check_source", "decode_source", "main", "read_source"]

app = typer.Typer(
    name="rtask",
    help="Check, lint, format and run one-instruction robot task programs.",
    no_args_is_help=True,
    add_completion=True,
    pretty_exceptions_enable=False,
)


def _version(value: bool) -> None:
    if value:
        stdout.print(Text(f"rtask {__version__}"))
        raise typer.Exit(EXIT_OK)


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Print the version."),
    ] = False,
) -> None:
    """Check, lint, format and run one-instruction robot task programs."""


app.command("check")(check.check_cmd)
app.command("lint")(lint.lint_cmd)
app.command("fmt")(fmt.fmt_cmd)
app.command("run")(run.run_cmd)
app.command("explain")(explain.explain_cmd)
app.command("reproduce")(reproduce.reproduce_cmd)
app.command("calibrate")(calibrate.calibrate_cmd)
app.command("bench")(bench.bench_cmd)
app.command("examples")(examples.examples_cmd)
app.command("init")(init.init_cmd)
app.command("lsp")(lsp.lsp_cmd)
app.command("sweep")(sweep.sweep_cmd)
app.command("export")(export.export_cmd)
app.command("robot")(robot.robot_cmd)
app.command("view")(view.view_cmd)
app.command("soak")(soak.soak_cmd)


def save_traceback(exc: BaseException) -> Path | None:
    """Write ``exc``'s traceback to a new file in the system's temporary folder; its path."""
    text = "".join(traceback.format_exception(exc))
    header = f"rtask {__version__}\nargv: {sys.argv!r}\n\n"
    try:
        fd, name = tempfile.mkstemp(prefix="rtask-crash-", suffix=".txt")
        with os.fdopen(fd, "w", encoding="utf-8", errors="backslashreplace") as f:
            f.write(header + text)
    except OSError:
        return None
    return Path(name)


def main() -> None:
    """Entry point of the ``rtask`` script.

    The last resort: an exception no command handled is a bug; it becomes exit 3 with one
    line and the path of a file holding the traceback (DESIGN.md), never a traceback on the
    terminal. SIGINT outside a run's own handling exits 130.
    """
    # Program text may hold any character; a terminal that cannot show one gets an escape,
    # not a traceback.
    for stream in (sys.stdout, sys.stderr):
        if hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")
    try:
        app()  # typer exits itself: usage errors 2, a command's exit code, SIGINT 130
    except SystemExit:
        raise
    except KeyboardInterrupt:  # outside typer's own handling (while it starts up)
        stderr.print(Text("interrupted", style="yellow"))
        sys.exit(EXIT_INTERRUPTED)
    except Exception as e:
        path = save_traceback(e)
        where = f"; traceback saved to {path}" if path else ""
        what = f"{type(e).__name__}: {e}".splitlines()[0][:300]
        stderr.print(Text(f"internal error: {what}{where}", style="bold red"))
        sys.exit(EXIT_INTERNAL)
