"""The ``rtask`` command line: one function per command on one typer ``app``.

Exit codes (DESIGN.md): 0 ok; 1 the task ran and failed, lint found errors, or ``fmt --check``
found a file to reformat; 2 bad input (syntax, type, usage, unreadable file).
"""

from __future__ import annotations

import errno
import json
import sys
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.text import Text

from reactive_dsl import __version__
from reactive_dsl.cli_robot import CameraOpt, ElbowOpt, RobotOpt, TcpOpt, choose, facts_of
from reactive_dsl.language import Diagnostic, Program, Span, check, format_program, has_errors
from reactive_dsl.lint import lint as run_lint

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2

#: Name shown for a program read from standard input.
STDIN_NAME = "<stdin>"

app = typer.Typer(
    name="rtask",
    help="Check, lint, format and run one-instruction robot task programs.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

stdout = Console(highlight=False, soft_wrap=True)
stderr = Console(stderr=True, highlight=False, soft_wrap=True)


class OutputFormat(StrEnum):
    """How diagnostics are printed."""

    text = "text"
    json = "json"


FilesArg = Annotated[list[str], typer.Argument(help="Program files; `-` reads standard input.")]
FormatOpt = Annotated[
    OutputFormat, typer.Option("--format", "-f", help="Diagnostics as text or JSON.")
]


@dataclass
class Source:
    """A program text read from a file or stdin, or the diagnostic saying why it could not be."""

    name: str
    text: str = ""
    diagnostics: list[Diagnostic] = field(default_factory=list)

    @property
    def readable(self) -> bool:
        """True when ``text`` holds the decoded program."""
        return not self.diagnostics


def read_source(file: str) -> Source:
    """Read ``file`` (``-`` for stdin) as UTF-8; unreadable or undecodable input -> E112/E111."""
    name = STDIN_NAME if file == "-" else file
    try:
        if file != "-":
            data = Path(file).read_bytes()
        elif sys.stdin is None:  # started with standard input closed
            raise OSError(errno.EBADF, "standard input is closed")
        else:
            data = sys.stdin.buffer.read()
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        return Source(
            name,
            "",
            [Diagnostic.make("E112", f"cannot read `{file}`: {reason}", Span.at_offset("", 0))],
        )
    return decode_source(name, data)


def decode_source(name: str, data: bytes) -> Source:
    """Decode program bytes as UTF-8 (a byte-order mark is dropped); invalid UTF-8 -> E111."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        prefix = data[: exc.start].decode("utf-8", errors="replace")
        text = prefix + "\n"
        return Source(
            name,
            text,
            [
                Diagnostic.make(
                    "E111",
                    f"byte 0x{data[exc.start]:02x} at offset {exc.start} is not valid UTF-8",
                    Span.at_offset(text, len(prefix), len(prefix) + 1),
                    "save the file as UTF-8 text",
                )
            ],
        )
    return Source(name, text.removeprefix("\ufeff"))


def print_diagnostics(results: list[tuple[Source, list[Diagnostic]]], fmt: OutputFormat) -> None:
    """Print every file's diagnostics as text (with source excerpts) or as one JSON object."""
    if fmt is OutputFormat.json:
        # Exactly the contract's keys (DESIGN.md): tools parse this; the file order is the
        # order of the arguments.
        items = [d.to_dict() for _, diagnostics in results for d in diagnostics]
        sys.stdout.write(json.dumps({"diagnostics": items}, indent=2) + "\n")
        return
    errors = warnings = 0
    for src, diagnostics in results:
        for d in diagnostics:
            errors += d.is_error
            warnings += not d.is_error
            header, _, rest = d.render(src.text, src.name).partition("\n")
            style = "bold red" if d.is_error else "bold yellow"
            stdout.print(Text(header, style=style))
            if rest:
                stdout.print(Text(rest))
        if not diagnostics:
            stdout.print(Text(f"{src.name}: ok", style="green"))
    if errors or warnings:
        stdout.print(Text(f"{errors} error(s), {warnings} warning(s)"))


def check_source(src: Source) -> tuple[Program | None, list[Diagnostic]]:
    """What ``rtask check`` computes for one source: the program, or why there is none."""
    if not src.readable:
        return None, src.diagnostics
    return check(src.text, src.name)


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


@app.command("check")
def check_cmd(files: FilesArg, fmt: FormatOpt = OutputFormat.text) -> None:
    """Parse and type-check programs (exit 2 on any error)."""
    results = [(src, check_source(src)[1]) for src in map(read_source, files)]
    print_diagnostics(results, fmt)
    bad = any(has_errors(diags) for _, diags in results)
    raise typer.Exit(EXIT_BAD_INPUT if bad else EXIT_OK)


@app.command("lint")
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
    """
    from reactive_dsl.errors import RobotModelError

    try:
        facts = facts_of(choose(robot, tcp, elbow, camera))
    except RobotModelError as e:
        stderr.print(Text(f"error: {e}", style="bold red"))
        raise typer.Exit(EXIT_BAD_INPUT) from None
    results: list[tuple[Source, list[Diagnostic]]] = []
    bad_input = failed = False
    for src in map(read_source, files):
        program, diagnostics = check_source(src)
        if program is None:
            bad_input = True
        else:
            diagnostics = diagnostics + run_lint(program, facts)
            failed = failed or has_errors(diagnostics)
        results.append((src, diagnostics))
    print_diagnostics(results, fmt)
    raise typer.Exit(EXIT_BAD_INPUT if bad_input else EXIT_FAILED if failed else EXIT_OK)


@app.command("fmt")
def fmt_cmd(
    files: FilesArg,
    check_only: Annotated[
        bool, typer.Option("--check", help="Write nothing; exit 1 if a file would change.")
    ] = False,
) -> None:
    """Rewrite programs in canonical form (in place; `-` prints the result to stdout)."""
    bad: list[tuple[Source, list[Diagnostic]]] = []
    changed = unwritable = False
    for file in files:
        src = read_source(file)
        program, diagnostics = check_source(src)
        if program is None:
            bad.append((src, diagnostics))
            continue
        formatted = format_program(program)
        changed = changed or formatted != src.text
        # File names are printed as Text: a `[` in a name is not rich markup.
        if check_only:
            if formatted != src.text:
                stdout.print(Text(f"would reformat {src.name}"))
        elif file == "-":
            sys.stdout.write(formatted)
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
    raise typer.Exit(EXIT_FAILED if check_only and changed else EXIT_OK)


def main() -> None:
    """Entry point of the ``rtask`` script."""
    # Program text may hold any character; a terminal that cannot show one gets an escape,
    # not a traceback.
    for stream in (sys.stdout, sys.stderr):
        if hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")
    app()


# Commands defined in their own modules register themselves on ``app`` (import last: they
# import this module's helpers).
from reactive_dsl import cli_explain as _cli_explain  # noqa: E402, F401
from reactive_dsl import cli_run as _cli_run  # noqa: E402, F401

if __name__ == "__main__":
    # `python -m reactive_dsl.cli`: run the package module's app, on which the commands of
    # other modules registered (this file runs here as a second module, `__main__`).
    from reactive_dsl.cli import main as _main

    _main()
