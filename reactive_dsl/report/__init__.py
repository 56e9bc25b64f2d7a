"""Report layer: figures, the replay video and ``rtask explain`` data for a compiled program.

Everything here runs after a run (from its trace), never inside the control loop, so it cannot
change the controller's measured timings.
"""

from reactive_dsl.report.inputs import JointLimits, PlotInputs, Preview, WallLine, plot_inputs
from reactive_dsl.report.outputs import ReportFiles, write_report
from reactive_dsl.report.plots import write_plots
from reactive_dsl.report.video import VideoInfo, write_video

__all__ = [
    "JointLimits",
    "PlotInputs",
    "Preview",
    "ReportFiles",
    "VideoInfo",
    "WallLine",
    "plot_inputs",
    "write_plots",
    "write_report",
    "write_video",
]
