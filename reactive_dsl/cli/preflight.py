"""One validation pass before anything runs: program, robot, scenario, duration, ``--out``.

Everything a command can find wrong with its input is found here, before a simulation
starts, and reported with exit 2 (DESIGN.md); ``file:line:col`` where there is one.
Commands that simulate (``run``, ``reproduce``) call :func:`validate_run`; ``explain`` and
``lint`` use the parts that apply to them.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from reactive_dsl.cli.common import (
    EXIT_INTERRUPTED,
    OutputFormat,
    Source,
    facts_of,
    fail,
    print_diagnostics,
    stdout,
    write_report_files,
)
from reactive_dsl.errors import ReactiveDSLError

#: Longest simulated run, s. The trace is preallocated (about 1.2 kB per 4 ms cycle with the
#: bundled arm: 180 MB for 600 s); a longer soak is many runs, not one.
MAX_DURATION_S = 600.0

#: Lint findings that make a run impossible against this robot and scene whatever
#: ``--ignore-lint`` says: the program names something the scene or robot does not have.
BLOCKING_LINT = frozenset({"L313", "L314", "L315", "L316"})


def check_duration(duration: float | None, timeout_s: float) -> float:
    """The run's simulated length, s: ``duration`` or the program's timeout + 2 s.

    Raises:
        typer.Exit: (2) not finite, not positive, or over :data:`MAX_DURATION_S`.
    """
    if duration is not None:
        if not math.isfinite(duration) or duration <= 0.0:
            raise fail(f"--duration must be a positive number of seconds, got {duration:g}")
        if duration > MAX_DURATION_S:
            raise fail(
                f"--duration {duration:g} s is longer than a run may be (at most "
                f"{MAX_DURATION_S:g} s)"
            )
        return duration
    total = timeout_s + 2.0
    if total > MAX_DURATION_S:
        raise fail(
            f"the program's timeout ({timeout_s:g} s) makes the run {total:g} s long; at most "
            f"{MAX_DURATION_S:g} s: pass a shorter --duration"
        )
    return total


def lint_blocks(src: Source, program, choice, ignore_lint: bool = False) -> None:
    """Lint ``program`` against the chosen robot and scene; errors stop the command (exit 2).

    Warnings are printed and the command goes on. With ``ignore_lint`` only the findings of
    :data:`BLOCKING_LINT` stop it (the program names something that is not there).
    """
    from reactive_dsl.lint import lint

    findings = lint(program, facts_of(choice))
    if not findings:
        return
    blocking = [d for d in findings if d.is_error and (not ignore_lint or d.code in BLOCKING_LINT)]
    print_diagnostics([(src, blocking or findings)], OutputFormat.text)
    if blocking:
        hint = "" if ignore_lint else " (--ignore-lint runs it anyway)"
        raise fail(f"{src.name}: lint found errors; nothing was run{hint}")


@dataclass
class OutDir:
    """An output folder prepared before a run: written into ``staging``, renamed to ``final``.

    Attributes:
        final: The user's ``--out``.
        staging: A fresh folder beside it; :meth:`commit` renames it to ``final``.
    """

    final: Path
    staging: Path

    def commit(self) -> None:
        """Replace ``final`` with the staged folder (an old run's files never survive)."""
        old = None
        if self.final.exists():
            old = self.final.with_name(f".{self.final.name}.old-{os.getpid()}")
            os.replace(self.final, old)
        os.replace(self.staging, self.final)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)

    def discard(self) -> None:
        """Remove the staged folder (the run wrote nothing the user asked for)."""
        shutil.rmtree(self.staging, ignore_errors=True)


@contextmanager
def writing_into(staged: OutDir | None) -> Iterator[None]:
    """A block that runs and writes into ``staged``: if it fails the staging folder goes (no
    half-written ``--out``), and an unwritable folder is exit 2 naming ``--out``."""
    try:
        yield
    except OSError as e:
        if staged is not None:
            staged.discard()
            raise fail(f"cannot write --out {staged.final}: {e.strerror or e}") from None
        raise
    except BaseException:
        if staged is not None:
            staged.discard()
        raise


def prepare_out(out: Path, force: bool) -> OutDir:
    """Check ``--out`` before anything runs and create the staging folder beside it.

    ``out`` may not exist yet (its parents are created); if it exists it must be a folder,
    empty unless ``force``. Writability is proven by creating the staging folder.

    Raises:
        typer.Exit: (2) a file, a non-empty folder without ``--force``, or not creatable.
    """
    out = Path(out)
    if out.exists() or out.is_symlink():
        if not out.is_dir():
            raise fail(f"--out {out}: exists and is not a folder")
        try:
            entries = any(out.iterdir())
        except OSError as e:
            raise fail(f"--out {out}: cannot read the folder: {e.strerror or e}") from None
        if entries and not force:
            raise fail(
                f"--out {out}: the folder is not empty (an earlier run?); choose another "
                "folder or pass --force to replace it"
            )
    parent = out.absolute().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=parent))
        umask = os.umask(0)
        os.umask(umask)
        staging.chmod(0o777 & ~umask)  # mkdtemp's folder is private; --out is not
    except OSError as e:
        raise fail(f"--out {out}: cannot create it: {e.strerror or e}") from None
    return OutDir(final=out, staging=staging)


def check_file_out(path: Path, option: str) -> None:
    """An output file (``--rerun FILE``): not a folder, and its folder exists or can be made.

    Raises:
        typer.Exit: (2) it cannot be written.
    """
    path = Path(path)
    if path.is_dir():
        raise fail(f"{option} {path}: is a folder, not a file")
    parent = path.absolute().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise fail(f"{option} {path}: cannot create its folder: {e.strerror or e}") from None
    if not os.access(parent, os.W_OK | os.X_OK):
        raise fail(f"{option} {path}: its folder is not writable")


def run_inputs_or_exit(
    src: Source,
    robot=None,
    tcp=None,
    elbow=None,
    camera=None,
    *,
    ignore_lint: bool,
    duration: float | None,
    scenario: str,
    errors: str | None,
    error_scale: float,
):
    """The validation ``run`` and ``reproduce`` share before anything runs: the program (its
    diagnostics and exit 2 if it has none), the robot, lint against both, the duration, the
    scenario and ``--errors``. Returns ``(program, robot choice)``."""
    import typer

    from reactive_dsl.cli.common import EXIT_BAD_INPUT, check_source

    program, diagnostics = check_source(src)
    if program is None:
        print_diagnostics([(src, diagnostics)], OutputFormat.text)
        raise typer.Exit(EXIT_BAD_INPUT)
    choice = robot_or_exit(robot, tcp, elbow, camera)
    lint_blocks(src, program, choice, ignore_lint)
    check_duration(duration, program.instruction.timeout_s)
    scenario_or_exit(scenario)
    errors_or_exit(errors, error_scale)
    return program, choice


def robot_or_exit(robot, tcp, elbow, camera):
    """:func:`~reactive_dsl.cli.common.choose`, with a bad robot as exit 2."""
    from reactive_dsl.cli.common import choose

    try:
        return choose(robot, tcp, elbow, camera)
    except ReactiveDSLError as e:
        raise fail(str(e)) from None


def scenario_or_exit(scenario: str):
    """The scenario, loaded and validated before the run (exit 2 with ``file:line``)."""
    from reactive_dsl.sim import load_scenario

    try:
        return load_scenario(scenario)
    except ReactiveDSLError as e:
        raise fail(str(e)) from None


def errors_or_exit(errors: str | None, scale: float = 1.0) -> None:
    """``--errors`` and ``--error-scale`` validated before the run (exit 2 with the reason)."""
    from reactive_dsl.sim.errors import check_errors_option

    try:
        check_errors_option(errors, scale)
    except ReactiveDSLError as e:
        raise fail(str(e)) from None


def write_files(program, cfg, result, folder: Path, video: bool, shown: Path) -> None:
    """Every file of one run into ``folder``; ``summary.json`` last says ``complete: true``.

    ``summary.json`` is written first with ``complete: false`` and rewritten with ``true``
    once the trace, figures and video are written. An interrupted run (or a SIGINT while
    writing) keeps ``complete: false``, is marked ``interrupted`` and skips the figures.

    Raises:
        OSError: The folder cannot be written (a full disk, a file size limit).
    """
    from reactive_dsl.runtime.run import write_outputs, write_summary

    summary = result.summary
    summary.complete = False
    try:
        write_outputs(result, folder)
        if not summary.interrupted:
            write_report_files(program, cfg, result, folder, video=video, shown=shown)
            summary.complete = True
            write_summary(summary, folder)
    except KeyboardInterrupt:
        summary.interrupted = True
        write_summary(summary, folder)
    state = "" if summary.complete else " (complete: false)"
    stdout.print(f"wrote {shown / 'summary.json'}{state} and {shown / 'trace.npz'}")


def write_run(program, cfg, result, staged: OutDir, video: bool) -> None:
    """:func:`write_files` into the staging folder, then rename it to ``--out``.

    Raises:
        typer.Exit: (2) the folder cannot be written (a full disk, a file size limit).
    """
    try:
        write_files(program, cfg, result, staged.staging, video, staged.final)
    except OSError as e:
        staged.discard()
        raise fail(f"cannot write --out {staged.final}: {e.strerror or e}") from None
    commit_or_exit(staged)


def commit_or_exit(staged: OutDir) -> None:
    """Rename the staging folder to ``--out`` (exit 2 if that fails, saying where it is)."""
    try:
        staged.commit()
    except OSError as e:
        raise fail(
            f"cannot move the run into --out {staged.final} ({e.strerror or e}); it is in "
            f"{staged.staging}"
        ) from None


__all__ = [
    "BLOCKING_LINT",
    "EXIT_INTERRUPTED",
    "MAX_DURATION_S",
    "OutDir",
    "check_duration",
    "check_file_out",
    "commit_or_exit",
    "lint_blocks",
    "prepare_out",
    "robot_or_exit",
    "scenario_or_exit",
    "write_files",
    "write_run",
]
