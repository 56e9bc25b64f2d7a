"""Figures of a run: every PNG is written and shows something, with or without walls and target."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from reactive_dsl.report import plot_inputs, write_plots
from reactive_dsl.report.inputs import WallLine
from reactive_dsl.report.plots import FIGURES
from reactive_dsl.report.replan import replan_previews


def _assert_not_blank(path: Path) -> None:
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    assert img is not None, f"{path.name} is not a readable PNG"
    assert img.shape[0] > 200 and img.shape[1] > 300, path.name
    # a drawn figure has ink: far from a uniform image, and many grey levels (lines, text)
    assert img.std() > 10.0, f"{path.name} looks blank (std {img.std():.1f})"
    assert len(np.unique(img)) > 30, path.name


def test_every_figure_of_the_case_study_is_drawn(short_run, tmp_path: Path) -> None:
    tc = short_run.result.interpreter.tc
    inputs = plot_inputs(tc, short_run.trace, every=25)
    files = write_plots(short_run.trace, short_run.result.summary, tmp_path, inputs)
    assert [f.name for f in files] == list(FIGURES)
    assert all(f.parent == tmp_path / "plots" for f in files)
    for f in files:
        _assert_not_blank(f)
    # the inputs a run knows: both walls, the camera size, the margin, plans to draw
    assert [w.body for w in inputs.walls] == ["tcp", "elbow"]
    margin = short_run.program.instruction.keep_visible.margin_px
    assert inputs.image_size == (320, 240) and inputs.margin_px == margin
    assert len(inputs.previews) >= 5


def test_replanned_previews_are_the_plans_the_controller_followed(short_run) -> None:
    trace = short_run.trace
    tc = short_run.result.interpreter.tc
    previews = replan_previews(trace, tc.robot, tc.speed, tc.accel, every=5)
    assert previews
    pushed_from = np.flatnonzero(np.linalg.norm(trace["push"], axis=1) > 0)[0]
    checked = 0
    for p in previews:
        # every plan starts at the measured TCP and ends at that cycle's goal
        np.testing.assert_allclose(p.xyz[0], trace["x"][p.k, :3], atol=1e-9)
        np.testing.assert_allclose(p.xyz[-1], trace["goal"][p.k], atol=1e-6)
        if p.k < pushed_from:  # before a push the admittance leaves the plan as it is
            np.testing.assert_allclose(p.next_xyz, trace["x_ref"][p.k, :3], atol=1e-9)
            checked += 1
    assert checked >= 3


def test_figures_without_wall_or_target(short_run, tmp_path: Path) -> None:
    trace = dict(short_run.trace)
    n = len(trace["t"])
    trace["wall_margin"] = np.zeros((n, 0))
    trace["wall_names"] = np.array([], dtype=str)
    trace["feature_true"] = np.full((n, 2), np.nan)
    trace["feature_margin"] = np.full(n, np.nan)
    trace["object_true"] = np.zeros((n, 3))
    trace["push"] = np.zeros((n, 3))
    files = write_plots(trace, None, tmp_path)
    assert len(files) == len(FIGURES)
    for f in files:
        _assert_not_blank(f)


def test_figures_of_an_empty_trace(tmp_path: Path) -> None:
    files = write_plots({}, {}, tmp_path)
    assert {f.name for f in files} == set(FIGURES)
    assert all(f.stat().st_size > 1000 for f in files)


def test_walls_are_read_back_from_the_trace_names() -> None:
    w = WallLine.parse("wall y>=0.2 [elbow]")
    assert w == WallLine("wall y>=0.2 [elbow]", "y", 1.0, 0.2, "elbow")
    assert WallLine.parse("wall z<=-0.05 [tcp]").sign == -1.0
    assert WallLine.parse("keep_visible") is None


def test_status_names_follow_the_runtime_codes() -> None:
    from reactive_dsl.report.inputs import STATUS_NAMES
    from reactive_dsl.runtime.run import STATUS_CODE

    assert {name: i for i, name in enumerate(STATUS_NAMES)} == STATUS_CODE


def test_joint_lines_never_share_the_limit_lines_colour(short_run, tmp_path, monkeypatch) -> None:
    from matplotlib.colors import to_rgba

    from reactive_dsl.report import plots

    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figures.append(fig) or path)
    inputs = plot_inputs(short_run.result.interpreter.tc, short_run.trace, every=25)
    plots.plot_joints(short_run.trace, short_run.result.summary.model_dump(), tmp_path, inputs)
    (fig,) = figures
    for ax in fig.axes:
        limits = [ln for ln in ax.lines if ln.get_linestyle() == "--"]
        joints = [ln for ln in ax.lines if ln.get_linestyle() != "--"]
        if not limits:
            continue
        assert len(limits) == 2 and len(joints) == 7
        limit = {to_rgba(ln.get_color()) for ln in limits}
        colours = {to_rgba(ln.get_color()) for ln in joints}
        assert not limit & colours and len(colours) == 7


def test_a_run_without_robust_bounds_is_not_titled_robust(short_run) -> None:
    from reactive_dsl.report.plots import as_run

    text = short_run.result.summary.program
    assert as_run(text, True).endswith("compliant robust")
    off = as_run(text, False)
    assert " robust " not in f" {off.split('(')[0]} " and off.endswith(
        "(run with robust bounds off)"
    )
