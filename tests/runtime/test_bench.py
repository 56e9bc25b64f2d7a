"""`rtask bench --quick` runs and writes the JSON keys the performance issue fixes (no timing
assertions: figures are benchmarks, not tests)."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from reactive_dsl.cli import app


def test_bench_quick_writes_the_contract_keys(tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    res = CliRunner().invoke(app, ["bench", "--quick", "--out", str(out)])
    assert res.exit_code == 0, res.output
    r = json.loads(out.read_text())
    for key in ("step_us", "components_us", "mink_us", "ratio_vs_mink", "realtime_factor_truth",
                "realtime_factor_camera", "scaling", "cpu"):  # fmt: skip
        assert key in r
    assert set(r["step_us"]) >= {"p50", "p99", "max"}
    assert set(r["components_us"]) == {"kinematics", "otg", "qp_data", "stage1", "stage2", "other"}
    assert all(v > 0 for v in r["step_us"].values())
    assert r["scaling"][0]["rows"] < r["scaling"][-1]["rows"]
    assert r["scaling_dof"][0]["dof"] == 7 and r["scaling_dof"][0]["p50"] > 0
    assert r["machine_jitter_us"]["p50"] > 0 and r["step_interleaved_us"]["p50"] > 0
    assert set(r["jit"]) == {"compiled", "p50", "vm_p50"} and r["jit"]["vm_p50"] > 0
    # without mink (the bench extra) the table says so and how to get it, not an empty row
    import reactive_dsl.bench

    without = {**r, "mink_us": None, "ratio_vs_mink": None}
    real = reactive_dsl.bench.run_bench
    try:
        reactive_dsl.bench.run_bench = lambda quick=False: without
        res = CliRunner().invoke(app, ["bench", "--quick"])
    finally:
        reactive_dsl.bench.run_bench = real
    assert res.exit_code == 0, res.output
    assert "not installed" in res.output
    assert "pip install 'reactive-dsl[bench]'" in res.output
