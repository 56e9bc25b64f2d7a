"""The ``rtask`` command line: a typer app assembled from one module per command.

Each command lives in its own module of this package and imports only
:mod:`reactive_dsl.cli.common`; this module imports the commands and registers them, so there
is no import cycle. Exit codes are in DESIGN.md and :mod:`reactive_dsl.cli.common`.
"""

from __future__ import annotations

import sys
from typing import Annotated

import typer
from rich.text import Text

from reactive_dsl import __version__
from reactive_dsl.cli import (  # one per line: each command is one module
    bench,
    check,
    examples,
    explain,
    export,
    fmt,
    init,
    lint,
    lsp,
    reproduce,
    run,
    sweep,
)
from reactive_dsl.cli.common import (
    EXIT_OK,
    check_source,
    decode_source,
    read_source,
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
app.command("bench")(bench.bench_cmd)
app.command("examples")(examples.examples_cmd)
app.command("init")(init.init_cmd)
app.command("lsp")(lsp.lsp_cmd)
app.command("sweep")(sweep.sweep_cmd)
app.command("export")(export.export_cmd)


def main() -> None:
    """Entry point of the ``rtask`` script."""
    # Program text may hold any character; a terminal that cannot show one gets an escape,
    # not a traceback.
    for stream in (sys.stdout, sys.stderr):
        if hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")
    app()
