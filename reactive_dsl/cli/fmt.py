"""``rtask fmt``: rewrite programs in canonical form."""

from __future__ import annotations

import difflib
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.text import Text

from reactive_dsl.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_OK,
    FilesArg,
    OutputFormat,
    Source,
    check_source,
    print_diagnostics,
    read_sources,
    stderr,
    stdout,
)
from reactive_dsl.language import Diagnostic, format_program


def fmt_cmd(
    files: FilesArg,
    check_only: Annotated[
        bool, typer.Option("--check", help="Write nothing; exit 1 if a file would change.")
    ] = False,
    diff: Annotated[
        bool,
        typer.Option("--diff", help="Write nothing; print a unified diff of what would change."),
    ] = False,
) -> None:
    """Rewrite programs in canonical form (in place; `-` prints the result to stdout).

    Example: `rtask fmt --check programs` (CI), `rtask fmt --diff my.task`, `rtask fmt my.task`.
    """
    bad: list[tuple[Source, list[Diagnostic]]] = []
    changed = unwritable = False
    for src in read_sources(files):
        file = src.name
        program, diagnostics = check_source(src)
        if program is None:
            bad.append((src, diagnostics))
            continue
        formatted = format_program(program)
        changed = changed or formatted != src.text
        # File names are printed as Text: a `[` in a name is not rich markup.
        if diff:
            lines = difflib.unified_diff(
                src.text.splitlines(keepends=True),
                formatted.splitlines(keepends=True),
                f"a/{src.name}",
                f"b/{src.name}",
            )
            sys.stdout.writelines(lines)
        elif check_only:
            if formatted != src.text:
                stdout.print(Text(f"would reformat {src.name}"))
        elif src.path is None:  # standard input
            sys.stdout.write(formatted)
        elif formatted != src.text and file.startswith("example:"):
            stderr.print(Text(f"{file}: not rewritten (a bundled example; copy it first)"))
        elif formatted != src.text:
            try:
                Path(file).write_text(formatted, encoding="utf-8")
            except OSError as exc:
                stderr.print(Text(f"cannot write `{file}`: {exc.strerror or type(exc).__name__}"))
                unwritable = True
                continue
            stdout.print(Text(f"reformatted {src.name}"))
    if bad:
        print_diagnostics(bad, OutputFormat.text)
    if bad or unwritable:
        raise typer.Exit(EXIT_BAD_INPUT)
    raise typer.Exit(EXIT_FAILED if (check_only or diff) and changed else EXIT_OK)
