"""``rtask check``: parse and type-check programs."""

from __future__ import annotations

import typer

from reactive_dsl.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_OK,
    FilesArg,
    FormatOpt,
    OutputFormat,
    check_source,
    print_diagnostics,
    read_source,
)
from reactive_dsl.language import has_errors


def check_cmd(files: FilesArg, fmt: FormatOpt = OutputFormat.text) -> None:
    """Parse and type-check programs (exit 2 on any error)."""
    results = [(src, check_source(src)[1]) for src in map(read_source, files)]
    print_diagnostics(results, fmt)
    bad = any(has_errors(diags) for _, diags in results)
    raise typer.Exit(EXIT_BAD_INPUT if bad else EXIT_OK)
