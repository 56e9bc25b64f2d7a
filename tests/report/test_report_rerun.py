"""Rerun recordings of a run, read back with the reading API rerun-sdk 0.46 documents
(``rerun.chunk.RrdReader(path).stream().to_chunks()``; earlier versions had
``rr.dataframe.load_recording`` / ``rr.recording``)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from typer.testing import CliRunner

rr = pytest.importorskip("rerun", reason="rerun-sdk is not installed (the `rerun` extra)")

ROOT = Path(__file__).resolve().parents[2]


def _read(path: Path) -> dict[str, dict[str, np.ndarray]]:
    """Entity path -> column -> values, concatenated over the file's chunks in time order."""
    parts: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for chunk in rr.chunk.RrdReader(path).stream().to_chunks():
        if chunk.entity_path.startswith("/__"):  # the recording's own properties
            continue
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if name == "rerun.controls.RowId":
                continue
            col = batch.column(name)
            if pa.types.is_temporal(col.type):  # timelines: integer nanoseconds
                col = col.cast(pa.int64())
            parts[chunk.entity_path][name].extend(col.to_pylist())
    out: dict[str, dict[str, np.ndarray]] = {}
    for entity, cols in parts.items():
        order = None
        if "sim_time" in cols:
            order = np.argsort(cols["sim_time"], kind="stable")
        out[entity] = {
            c: (
                np.array(v, dtype=object)[order] if order is not None else np.array(v, dtype=object)
            )
            for c, v in cols.items()
        }
    return out


def _seconds(col: np.ndarray) -> np.ndarray:
    return np.array(col, dtype=float) / 1e9


def _scalars(col: np.ndarray) -> np.ndarray:
    return np.array([v[0] for v in col], dtype=float)


@pytest.fixture(scope="module")
def recording(short_run, tmp_path_factory):
    from reactive_dsl.report.rerun import write_rerun

    path = tmp_path_factory.mktemp("rerun") / "run.rrd"
    summary = json.loads((short_run.out / "summary.json").read_text())
    info = write_rerun(short_run.trace, path, summary=summary)
    return info, _read(path), short_run.trace


def test_joint_states_and_limits_are_on_the_timeline(recording) -> None:
    info, data, trace = recording
    assert info.cycles == len(trace["t"])
    names = [str(n) for n in trace["joint_names"]]
    for j, name in enumerate(names):
        q = data[f"/joints/position/{name}"]
        np.testing.assert_allclose(_seconds(q["sim_time"]), trace["t"], atol=1e-9)
        np.testing.assert_array_equal(_scalars(q["Scalars:scalars"]), trace["q"][:, j])
        assert list(q["cycle"]) == list(range(len(trace["t"])))
        hi = _scalars(data[f"/joints/position/{name}/max"]["Scalars:scalars"])
        np.testing.assert_array_equal(hi, [trace["q_max"][j]] * 2)
        tau_lo = _scalars(data[f"/joints/torque/{name}/min"]["Scalars:scalars"])
        np.testing.assert_array_equal(tau_lo, [-trace["tau_max"][j]] * 2)


def test_paths_walls_target_and_push_are_in_the_3d_world(recording) -> None:
    _, data, trace = recording
    tcp = np.array(data["/world/tcp"]["Points3D:positions"].tolist(), dtype=float)[:, 0]
    np.testing.assert_allclose(tcp, trace["tcp_true"], atol=1e-6)  # stored as float32
    (elbow_path,) = data["/world/elbow_path"]["LineStrips3D:strips"]
    assert len(elbow_path[0]) == len(trace["t"])
    (wall,) = [e for e in data if e.startswith("/world/walls/")]
    (centre,) = data[wall]["Boxes3D:centers"][0]
    assert centre[1] == pytest.approx(0.2)  # the case study's `wall y >= 0.2`
    pushed = np.linalg.norm(trace["push"], axis=1) > 1e-9
    assert pushed.sum() > 0
    arrows = data["/world/push"]
    lengths = [np.linalg.norm(v[0]) for v in arrows["Arrows3D:vectors"]]
    # every pushed cycle, plus one empty arrow when the push ends
    assert sum(1 for v in lengths if v > 0) == pushed.sum()
    assert max(lengths) == pytest.approx(np.linalg.norm(trace["push"], axis=1).max() * 0.004)
    # the arm drawn through its joints at 25 Hz: one pose every 10 cycles at 250 Hz
    assert len(data["/world/arm"]["LineStrips3D:strips"]) == -(-len(trace["t"]) // 10)
    assert "/world/target" in data and "/world/estimate" in data


def test_qp_timings_and_camera_are_logged(recording) -> None:
    _, data, trace = recording
    active = _scalars(data["/qp/active_rows"]["Scalars:scalars"])
    np.testing.assert_array_equal(active, trace["active"].sum(axis=1))
    assert active.max() > 0
    stage1 = _scalars(data["/timings/qp_stage1_us"]["Scalars:scalars"])
    np.testing.assert_allclose(stage1, trace["timings_ns"][:, 3] / 1000.0)
    slack = [e for e in data if e.startswith("/qp/slack/")]
    assert any("wall" in e for e in slack) and not any("torque" in e for e in slack)
    feature = np.array(data["/camera/target"]["Points2D:positions"].tolist(), dtype=float)[:, 0]
    finite = np.all(np.isfinite(trace["feature_true"]), axis=1)
    np.testing.assert_allclose(feature, trace["feature_true"][finite], atol=1e-3)
    (boxes,) = data["/camera/borders"]["Boxes2D:half_sizes"]
    info = recording[0]
    if info.images_error is not None:
        pytest.skip(f"offscreen rendering unavailable on this machine (EGL): {info.images_error}")
    # eye-in-hand images rendered from the replay, 5 per simulated second
    duration = trace["t"][-1] - trace["t"][0]
    assert info.images == len(np.arange(0.0, duration + 1e-9, 0.2))
    images = data["/camera/image"]
    assert len(images["Image:buffer"]) == info.images
    (fmt,) = images["Image:format"][0]
    assert (fmt["width"], fmt["height"]) == tuple(trace["image_size"])
    assert len(images["Image:buffer"][0][0]) == fmt["width"] * fmt["height"] * 3
    assert len(boxes) == 2  # the image and the keep_visible margin inside it
    summary = data["/summary"]["TextDocument:text"][0][0]
    assert '"outcome"' in summary


def _cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "reactive_dsl.cli", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        check=False,
    )


def test_export_writes_a_recording_of_a_recorded_run(short_run, tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    shutil.copytree(short_run.out, run_dir)
    out = _cli("export", str(run_dir), "--rerun", str(tmp_path / "x.rrd"))
    assert out.returncode == 0, out.stderr
    data = _read(tmp_path / "x.rrd")
    assert len(data["/joints/velocity/joint3"]["Scalars:scalars"]) == len(short_run.trace["t"])
    assert "x.rrd" in out.stdout


def test_export_says_what_is_wrong_and_exits_2(tmp_path: Path) -> None:
    out = _cli("export", str(tmp_path), "--rerun", str(tmp_path / "x.rrd"))
    assert out.returncode == 2 and "no trace.npz" in out.stderr
    assert "Traceback" not in out.stderr
    out = _cli("export", str(tmp_path))
    assert out.returncode == 2 and "--rerun" in out.stderr
    (tmp_path / "trace.npz").write_bytes(b"not a zip")
    out = _cli("export", str(tmp_path), "--rerun", str(tmp_path / "x.rrd"))
    assert out.returncode == 2 and "not a readable trace" in out.stderr


def test_without_rerun_sdk_the_options_exit_2_before_running(monkeypatch, tmp_path) -> None:
    from reactive_dsl.cli import app, export, run

    monkeypatch.setattr(run, "rerun_available", lambda: False)
    monkeypatch.setattr(export, "rerun_available", lambda: False)
    runner = CliRunner()
    res = runner.invoke(app, ["run", str(ROOT / "programs" / "minimal.task"), "--rerun", "x.rrd"])
    assert res.exit_code == 2 and "reactive-dsl[rerun]" in res.output
    res = runner.invoke(app, ["export", str(tmp_path), "--rerun", "x.rrd"])
    assert res.exit_code == 2 and "reactive-dsl[rerun]" in res.output


def test_run_writes_a_recording_after_the_run(tmp_path: Path) -> None:
    rrd = tmp_path / "live.rrd"
    out = _cli(
        "run", str(ROOT / "programs" / "reach_point.task"), "--duration", "0.4",
        "--perception", "truth", "--no-video", "--rerun", str(rrd),
    )  # fmt: skip
    assert out.returncode in (0, 1), out.stderr
    data = _read(rrd)
    assert len(data["/joints/position/joint1"]["Scalars:scalars"]) == 101  # 0.4 s at 250 Hz
    assert "/summary" in data
