"""``rtask check``: parse and type-check programs; ``--fix`` applies the did-you-mean hints."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.text import Text

from reactive_dsl.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_OK,
    FilesArg,
    FormatOpt,
    OutputFormat,
    Source,
    check_source,
    decode_source,
    print_diagnostics,
    read_sources,
    stderr,
)
from reactive_dsl.language import Diagnostic, has_errors

#: Rounds of ``--fix``: a parse stops at its first error, so each round may reveal the next.
MAX_FIX_ROUNDS = 20


def apply_suggestions(text: str, diagnostics: list[Diagnostic]) -> tuple[str, int]:
    """``text`` with every did-you-mean replacement applied (non-overlapping, right to left);
    returns the new text and how many were applied."""
    fixes = sorted(
        {(d.span.start, d.span.end, d.suggestion) for d in diagnostics if d.suggestion},
        reverse=True,
    )
    applied, limit = 0, len(text) + 1
    for start, end, new in fixes:
        if end <= limit and text[start:end] != new:
            text = text[:start] + new + text[end:]
            applied += 1
            limit = start
    return text, applied


def _progress(diagnostics: list[Diagnostic]) -> tuple[float, int]:
    """How far a text checks: its first error's offset (inf when none), fewer errors better."""
    errors = [d for d in diagnostics if d.is_error]
    first = min((d.span.start for d in errors), default=float("inf"))
    return first, -len(errors)


def fix_source(src: Source) -> tuple[Source, list[Diagnostic], int]:
    """Apply suggestions until none is left; the final source, its diagnostics, the count."""
    total = 0
    _, diagnostics = check_source(src)
    for _ in range(MAX_FIX_ROUNDS):
        text, applied = apply_suggestions(src.text, diagnostics)
        if not applied:
            break
        fixed = decode_source(src.name, text.encode("utf-8"))
        fixed.path = src.path
        _, new_diagnostics = check_source(fixed)
        if _progress(new_diagnostics) <= _progress(diagnostics):
            break  # a fix that does not get further is not applied
        src, diagnostics, total = fixed, new_diagnostics, total + applied
    return src, diagnostics, total


def check_cmd(
    files: FilesArg,
    fmt: FormatOpt = OutputFormat.text,
    fix: Annotated[
        bool,
        typer.Option("--fix", help="Apply the did-you-mean fixes in place, then report."),
    ] = False,
) -> None:
    """Parse and type-check programs (exit 2 on any error).

    Example: `rtask check programs/ --format github`, `rtask check --fix my.task`.
    """
    results = []
    for src in read_sources(files):
        if not fix or not src.readable or src.path is None or src.name.startswith("example:"):
            results.append((src, check_source(src)[1]))
            continue
        fixed, diagnostics, count = fix_source(src)
        if count:
            try:
                Path(src.path).write_text(fixed.text, encoding="utf-8")
            except OSError as exc:
                reason = exc.strerror or type(exc).__name__
                stderr.print(Text(f"cannot write `{src.name}`: {reason}"))
                raise typer.Exit(EXIT_BAD_INPUT) from None
            stderr.print(Text(f"fixed {count} in {src.name}", style="green"))
        results.append((fixed, diagnostics))
    print_diagnostics(results, fmt)
    bad = any(has_errors(diags) for _, diags in results)
    raise typer.Exit(EXIT_BAD_INPUT if bad else EXIT_OK)
