"""What every ``rtask`` command shares: exit codes, consoles, reading and printing programs,
and the ``--robot`` options.

Exit codes (DESIGN.md): 0 ok; 1 the task ran and failed, lint found errors, or ``fmt --check``
found a file to reformat; 2 bad input (syntax, type, usage, unreadable file, found before
anything runs); 3 an internal error (one line and the path of a saved traceback); 130
interrupted (SIGINT).
"""

from __future__ import annotations

import errno
import glob
import sys
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn
from rich.text import Text

from reactive_dsl.jsonio import dumps
from reactive_dsl.language import Diagnostic, Program, Span, check

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 3
EXIT_INTERRUPTED = 130

#: Name shown for a program read from standard input.
STDIN_NAME = "<stdin>"

stdout = Console(highlight=False, soft_wrap=True)
stderr = Console(stderr=True, highlight=False, soft_wrap=True)


#: A program argument naming a bundled example: ``example:case_study``.
EXAMPLE_PREFIX = "example:"


class OutputFormat(StrEnum):
    """How diagnostics are printed."""

    text = "text"
    json = "json"
    github = "github"
    sarif = "sarif"


FilesArg = Annotated[
    list[str],
    typer.Argument(
        help="Program files, directories (their *.task files), globs (`'dir/**/*.task'`) or "
        "`example:NAME`; `-` reads standard input."
    ),
]
FormatOpt = Annotated[
    OutputFormat,
    typer.Option(
        "--format",
        "-f",
        help="Diagnostics as text, JSON, GitHub annotations (`::error file=...`) or SARIF 2.1.",
    ),
]


@dataclass
class Source:
    """A program text read from a file or stdin, or the diagnostic saying why it could not be."""

    name: str
    text: str = ""
    diagnostics: list[Diagnostic] = field(default_factory=list)
    #: The file read (None for stdin); an example's is inside the installed package.
    path: Path | None = None

    @property
    def readable(self) -> bool:
        """True when ``text`` holds the decoded program."""
        return not self.diagnostics


def examples_hint() -> str:
    """Where the bundled examples are, for an error about a missing program."""
    from reactive_dsl.resources import examples_dir

    try:
        where = examples_dir()
    except FileNotFoundError:
        return "`rtask examples` lists the bundled example programs"
    return f"`rtask examples` lists the bundled programs (in {where}); run one as `example:NAME`"


def example_path(file: str) -> Path:
    """The path of ``example:NAME`` (``NAME`` with or without ``.task``).

    Raises:
        FileNotFoundError: No bundled example has that name (the message lists them).
    """
    from reactive_dsl.resources import example_programs

    name = file.removeprefix(EXAMPLE_PREFIX).removesuffix(".task")
    programs = example_programs()
    if name not in programs:
        raise FileNotFoundError(
            f"no bundled example `{name}`; there are: {', '.join(programs) or 'none'}"
        )
    return programs[name]


def read_source(file: str) -> Source:
    """Read ``file`` (``-`` for stdin, ``example:NAME`` for a bundled example) as UTF-8;
    unreadable or undecodable input -> E112/E111."""
    name = STDIN_NAME if file == "-" else file
    path: Path | None = None
    try:
        if file.startswith(EXAMPLE_PREFIX):
            path = example_path(file)
            data = path.read_bytes()
        elif file != "-":
            path = Path(file)
            data = path.read_bytes()
        elif sys.stdin is None:  # started with standard input closed
            raise OSError(errno.EBADF, "standard input is closed")
        else:
            data = sys.stdin.buffer.read()
    except FileNotFoundError as exc:
        hint = examples_hint()
        if file.startswith(EXAMPLE_PREFIX):
            reason, hint = str(exc), "`rtask examples` lists them"
        else:
            reason = exc.strerror or "No such file or directory"
        message = f"cannot read `{file}`: {reason}"
        found = Diagnostic.make("E112", message, Span.at_offset("", 0), hint)
        return Source(name, "", [found], path)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        return Source(
            name,
            "",
            [Diagnostic.make("E112", f"cannot read `{file}`: {reason}", Span.at_offset("", 0))],
            path,
        )
    src = decode_source(name, data)
    src.path = path
    return src


def expand_files(files: list[str]) -> list[str]:
    """Program arguments as files: a directory gives its ``*.task`` files (sorted, not its
    subdirectories'), a glob its matches (``**`` recurses); others are kept as given.

    A directory without programs or a glob without a match is kept, so reading it reports why.
    """
    out: list[str] = []
    for file in files:
        if file == "-" or file.startswith(EXAMPLE_PREFIX):
            out.append(file)
        elif Path(file).is_dir():
            found = sorted(str(p) for p in Path(file).glob("*.task") if p.is_file())
            out.extend(found or [file])
        elif glob.has_magic(file) and not Path(file).exists():
            found = sorted(p for p in glob.glob(file, recursive=True) if Path(p).is_file())
            out.extend(found or [file])
        else:
            out.append(file)
    return out


def read_sources(files: list[str]) -> list[Source]:
    """:func:`read_source` of every file :func:`expand_files` finds in the arguments."""
    return [read_source(f) for f in expand_files(files)]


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


def _file_of(src: Source) -> str:
    """The file a tool should open for ``src``: the path read, else the name shown."""
    if src.path is not None and src.name.startswith(EXAMPLE_PREFIX):
        return str(src.path)
    return src.name


def print_diagnostics(results: list[tuple[Source, list[Diagnostic]]], fmt: OutputFormat) -> None:
    """Print every file's diagnostics as text (with source excerpts), one JSON object, GitHub
    workflow annotations or a SARIF 2.1.0 log."""
    if fmt is OutputFormat.json:
        # Exactly the contract's keys (DESIGN.md): tools parse this; the file order is the
        # order of the arguments.
        items = [{"file": _file_of(src), **d.to_dict()} for src, ds in results for d in ds]
        sys.stdout.write(dumps({"diagnostics": items}, indent=2) + "\n")
        return
    if fmt is OutputFormat.github:
        from reactive_dsl.cli.annotations import github_line

        for src, diagnostics in results:
            for d in diagnostics:
                sys.stdout.write(github_line(_file_of(src), d) + "\n")
        return
    if fmt is OutputFormat.sarif:
        from reactive_dsl.cli.annotations import sarif_log

        log = sarif_log([(_file_of(src), ds) for src, ds in results])
        sys.stdout.write(dumps(log, indent=2) + "\n")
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


#: Options the commands that run episodes share (run, reproduce, sweep, soak, calibrate).
ErrorsOpt = Annotated[
    str | None,
    typer.Option(
        "--errors",
        help="The world's errors: `none`, `within`, `beyond` or a TOML file "
        "(default: the scenario's [errors], none in the built-ins).",
    ),
]
ErrorScaleOpt = Annotated[
    float, typer.Option("--error-scale", help="Every error magnitude times this.")
]
SeedOpt = Annotated[
    int, typer.Option("--seed", min=0, help="Seed of the noise, the perception and the draws.")
]
WorkersOpt = Annotated[
    int | None, typer.Option("--workers", help="Ray workers (default: every core).")
]
ForceOpt = Annotated[
    bool, typer.Option("--force", help="Replace a non-empty --out folder (an earlier run's).")
]
IgnoreLintOpt = Annotated[
    bool,
    typer.Option("--ignore-lint", help="Run even if lint finds errors (not unknown names)."),
]


RobotOpt = Annotated[
    Path | None,
    typer.Option(
        "--robot",
        help="A user's MJCF (arm or scene) or URDF; frames from --tcp/--elbow/--camera or "
        "<stem>.robot.toml beside it (default: the bundled arm and scene).",
    ),
]
TcpOpt = Annotated[str | None, typer.Option("--tcp", help="TCP frame of --robot.")]
ElbowOpt = Annotated[str | None, typer.Option("--elbow", help="Elbow frame of --robot.")]
CameraOpt = Annotated[
    str | None, typer.Option("--camera", help="Eye-in-hand camera of --robot (site/body/camera).")
]


def choose(robot: Path | None, tcp: str | None, elbow: str | None, camera: str | None):
    """:func:`reactive_dsl.robot.choice.choose_robot`: the ONE model check ``lint``,
    ``explain``, ``robot`` and ``run`` share (so lint never says ok for a model run refuses).
    Raises RobotModelError on bad input."""
    from reactive_dsl.robot.choice import choose_robot

    if robot is None and (tcp or elbow or camera):
        from reactive_dsl.errors import RobotModelError

        raise RobotModelError("--tcp/--elbow/--camera name frames of a --robot file")
    return choose_robot(robot, tcp, elbow, camera)


def facts_of(choice):
    """Lint facts for the chosen robot (cached for the bundled one)."""
    from reactive_dsl.robot.facts import facts_for, scene_facts

    if choice.bundled:
        return scene_facts()
    return facts_for(choice.robot, choice.scene)


def fail(message: str, code: int = EXIT_BAD_INPUT) -> typer.Exit:
    """Print ``error: message`` on stderr and return the exit to raise."""
    stderr.print(Text(f"error: {message}", style="bold red"))
    return typer.Exit(code)


class Perception(StrEnum):
    """Where the target's position comes from."""

    camera = "camera"
    truth = "truth"


def write_report_files(
    program, cfg, result, out: Path, video: bool, shown: Path | None = None
) -> None:
    """Figures and the replay video, after the run (they never touch the controller's timing).

    ``shown`` is the folder named in the messages (the final ``--out`` when ``out`` is the
    staging folder that will be renamed to it).
    """
    from reactive_dsl.report import write_report

    columns = (TextColumn("[bold]writing {task.description}"), BarColumn())
    with Progress(*columns, console=stderr, transient=True) as bar:
        task = bar.add_task("plots", total=None)

        def progress(what: str, done: float, total: float | None) -> None:
            bar.update(task, description=what, completed=done, total=total)

        files = write_report(program, cfg, result, out, video=video, progress=progress)
    shown = out if shown is None else shown
    stdout.print(Text(f"wrote {len(files.plots)} figures to {shown / 'plots'}"))
    if files.video is not None:
        v = files.video
        video_path = shown / Path(v.path).relative_to(out)
        stdout.print(Text(f"wrote {video_path} ({v.frames} frames, {v.codec})"))
        if v.codec != "h264":
            from reactive_dsl.report.video import MP4V_NOTE

            stderr.print(Text(f"video: {MP4V_NOTE}", style="yellow"))
    elif files.video_error is not None:
        stderr.print(Text(f"video: not rendered: {files.video_error}", style="yellow"))


def rerun_available() -> bool:
    """True when rerun-sdk can be imported (``--rerun`` checks before anything runs)."""
    import importlib.util

    return importlib.util.find_spec("rerun") is not None


RERUN_MISSING = "Rerun recordings need rerun-sdk: pip install 'reactive-dsl[rerun]'"


def write_rerun_file(trace, summary: dict, path: Path) -> None:
    """Write a recorded run's trace as a Rerun recording and say so (after the run)."""
    from reactive_dsl.report.rerun import write_rerun

    info = write_rerun(trace, path, summary=summary)
    stdout.print(Text(f"wrote {info.path} ({info.cycles} cycles, {info.images} images, Rerun)"))
    if info.images_error is not None:
        stderr.print(Text(f"rerun: no camera images: {info.images_error}", style="yellow"))


def read_recorded_run(run_dir: Path) -> tuple[dict, dict]:
    """The trace and the summary (``{}`` when absent) of a folder ``rtask run --out`` wrote.

    Raises:
        typer.Exit: exit 2 when there is no readable ``trace.npz`` or the summary is not JSON.
    """
    import json

    from reactive_dsl.runtime.trace import load_trace

    trace_file = run_dir / "trace.npz"
    if not trace_file.is_file():
        raise fail(f"{run_dir}: no trace.npz (a folder written by `rtask run --out`)")
    try:
        trace = load_trace(trace_file)
    except (OSError, ValueError) as e:
        raise fail(f"{trace_file}: not a readable trace: {e}") from None
    summary_file = run_dir / "summary.json"
    if not summary_file.is_file():
        return trace, {}
    try:
        summary = json.loads(summary_file.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise fail(f"{summary_file}: not readable JSON: {e}") from None
    return trace, summary if isinstance(summary, dict) else {}
