"""The replay video: frames side by side, the target marked; a clear error without rendering."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from reactive_dsl.cli import app
from reactive_dsl.errors import RenderError
from reactive_dsl.report.video import write_video

from .conftest import CASE_STUDY

runner = CliRunner()


def _video(short_run, path: Path, **kw):
    try:
        return write_video(short_run.program, short_run.config, short_run.trace, path, **kw)
    except RenderError as e:
        pytest.skip(f"offscreen rendering unavailable on this machine (EGL): {e}")


def test_video_has_every_frame_side_by_side(short_run, tmp_path: Path) -> None:
    info = _video(short_run, tmp_path / "run.mp4", size=(320, 240))
    cap = cv2.VideoCapture(str(info.path))
    try:
        count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        frames = []
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            frames.append(frame)
    finally:
        cap.release()
    # 1 s at 25 fps, real time
    assert count == info.frames == len(frames) == 26
    # external 320 x 240 beside the 320 x 240 eye-in-hand view
    assert info.size == (640, 240) and frames[0].shape == (240, 640, 3)
    assert all(f.std() > 10 for f in frames)
    # the target's true pixel is marked with a green cross on the camera view
    k = np.searchsorted(short_run.trace["t"], 12 / 25 - 1e-9)  # the cycle frame 12 shows
    u, v = short_run.trace["feature_true"][k]
    patch = frames[12][int(v) - 6 : int(v) + 7, 320 + int(u) - 6 : 320 + int(u) + 7].astype(int)
    green = (patch[..., 1] > 150) & (patch[..., 1] > patch[..., 2] + 60)
    assert green.sum() >= 5


def test_rendering_failure_is_a_render_error(short_run, tmp_path, monkeypatch) -> None:
    import mujoco

    def broken(*args, **kwargs):
        raise RuntimeError("no EGL display")

    monkeypatch.setattr(mujoco, "Renderer", broken)
    with pytest.raises(RenderError, match="no-video"):
        write_video(short_run.program, short_run.config, short_run.trace, tmp_path / "x.mp4")


def test_empty_trace_is_a_render_error(short_run, tmp_path: Path) -> None:
    with pytest.raises(RenderError, match="no cycles"):
        write_video(short_run.program, short_run.config, {"t": np.zeros(0)}, tmp_path / "x.mp4")


def test_rtask_run_writes_plots_and_video(tmp_path: Path) -> None:
    res = runner.invoke(app, ["run", str(CASE_STUDY), "--perception", "truth", "--duration", "0.4",
                              "--out", str(tmp_path)])  # fmt: skip
    assert res.exit_code in (0, 1), res.output
    assert json.loads((tmp_path / "summary.json").read_text())["cycles"] > 0
    assert len(list((tmp_path / "plots").glob("*.png"))) == 7
    if not (tmp_path / "run.mp4").exists():
        assert "video: not rendered" in res.output
        pytest.skip("offscreen rendering unavailable on this machine (EGL)")
    cap = cv2.VideoCapture(str(tmp_path / "run.mp4"))
    assert cap.get(cv2.CAP_PROP_FRAME_COUNT) > 0
    fourcc = int(cap.get(cv2.CAP_PROP_FOURCC)).to_bytes(4, "little").decode("ascii", "replace")
    cap.release()
    # H.264 where OpenCV has the encoder; otherwise mp4v, and the run says so
    if "mp4v)" in res.output:
        assert fourcc in ("mp4v", "FMP4") and "this OpenCV build has no H.264 encoder" in res.output
    else:
        assert "h264)" in res.output and fourcc in ("avc1", "h264", "H264")


def test_the_writer_prefers_h264_and_falls_back_to_mp4v(tmp_path: Path, monkeypatch) -> None:
    from reactive_dsl.report.video import open_writer

    writer, codec = open_writer(cv2, tmp_path / "a.mp4", 25.0, (64, 48))
    writer.release()
    assert codec in ("h264", "mp4v")
    asked = []
    real_writer = cv2.VideoWriter

    class NoH264:
        def __init__(self, path, fourcc, fps, size):
            asked.append(fourcc)
            self.real = real_writer(path, fourcc, fps, size)

        def isOpened(self):
            return len(asked) > 1 and self.real.isOpened()

        def release(self):
            self.real.release()

    monkeypatch.setattr(cv2, "VideoWriter", NoH264)
    writer, codec = open_writer(cv2, tmp_path / "b.mp4", 25.0, (64, 48))
    writer.release()
    assert codec == "mp4v"
    assert asked == [cv2.VideoWriter_fourcc(*"avc1"), cv2.VideoWriter_fourcc(*"mp4v")]


def test_rtask_run_no_video(tmp_path: Path) -> None:
    res = runner.invoke(app, ["run", str(CASE_STUDY), "--perception", "truth", "--duration", "0.2",
                              "--out", str(tmp_path), "--no-video"])  # fmt: skip
    assert res.exit_code in (0, 1), res.output
    assert (tmp_path / "plots" / "qp_time.png").is_file()
    assert not (tmp_path / "run.mp4").exists()
    assert "run.mp4" not in res.output and "video:" not in res.output
