"""Everything ``rtask run --out DIR`` writes after ``summary.json`` and ``trace.npz``.

``DIR/plots/*.png`` always, ``DIR/run.mp4`` unless the video is turned off or rendering is
unavailable (then :attr:`ReportFiles.video_error` says why and the run's outcome stands).
Both are made from the saved trace after the run, so they cannot slow the controller.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from reactive_dsl.errors import RenderError
from reactive_dsl.report.inputs import plot_inputs
from reactive_dsl.report.plots import write_plots
from reactive_dsl.report.video import VideoInfo, write_video

#: Cycles between two re-planned trajectories drawn in the re-planning figure (0.1 s).
REPLAN_EVERY = 25

#: ``progress(what, done, total)``: what is being written, and how far along it is.
Progress = Callable[[str, float, float | None], None]


@dataclass
class ReportFiles:
    """What :func:`write_report` wrote, and how long it took (wall time, s)."""

    plots: list[Path] = field(default_factory=list)
    plots_s: float = 0.0
    video: VideoInfo | None = None
    video_error: str | None = None


def write_report(
    program: Any,
    config: Any,
    result: Any,
    out: Path,
    *,
    video: bool = True,
    progress: Progress | None = None,
) -> ReportFiles:
    """Figures (and the replay video) of a run whose outputs are already in ``out``.

    Args:
        program: The typed program that ran.
        config: Its :class:`~reactive_dsl.runtime.run.RunConfig`.
        result: The :class:`~reactive_dsl.runtime.run.RunResult` (controller and summary).
        out: The folder ``write_outputs`` filled (``trace.npz`` is read back from it).
        video: Also write ``run.mp4``.
        progress: Told what is being written.
    """
    from reactive_dsl.runtime.trace import load_trace

    files = ReportFiles()
    trace = load_trace(out)
    t0 = time.perf_counter()
    if progress is not None:
        progress("plots", 0.0, None)
    inputs = plot_inputs(result.interpreter.tc, trace, every=REPLAN_EVERY)
    files.plots = write_plots(trace, result.summary, out, inputs)
    files.plots_s = time.perf_counter() - t0
    if not video:
        return files

    def frames(done: int, total: int) -> None:
        if progress is not None:
            progress("video", float(done), float(total))

    try:
        files.video = write_video(program, config, trace, out / "run.mp4", progress=frames)
    except RenderError as e:
        files.video_error = str(e)
    return files
