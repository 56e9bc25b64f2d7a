"""``rtask export``: turn a recorded run (``--out DIR`` of ``rtask run``) into other formats."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from reactive_dsl.cli.common import (
    EXIT_OK,
    RERUN_MISSING,
    fail,
    read_recorded_run,
    rerun_available,
    write_rerun_file,
)


def export_cmd(
    run_dir: Annotated[Path, typer.Argument(help="A folder `rtask run --out` wrote.")],
    rerun: Annotated[
        Path | None, typer.Option("--rerun", help="Write a Rerun recording (FILE.rrd).")
    ] = None,
) -> None:
    """Export a recorded run (its trace.npz and summary.json), e.g. as a Rerun recording.

    Example: `rtask run my.task --out runs/a`, then `rtask export runs/a --rerun a.rrd`.
    """
    from reactive_dsl.errors import ReactiveDSLError

    if rerun is None:
        raise fail("nothing to export: give --rerun FILE.rrd")
    if not rerun_available():
        raise fail(RERUN_MISSING)
    trace, summary = read_recorded_run(run_dir)
    try:
        write_rerun_file(trace, summary, rerun)
    except ReactiveDSLError as e:
        raise fail(str(e)) from None
    except OSError as e:
        raise fail(f"cannot write {rerun}: {e.strerror or e}") from None
    raise typer.Exit(EXIT_OK)
