"""`rtask reproduce` (short horizon): both case-study runs complete under the push; the robust
one keeps the orange in the image and the walls hold; the non-robust one loses it from view."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from reactive_dsl.cli import app
from reactive_dsl.runtime.summary import CONTRACT_KEYS

DESIGN_KEYS = CONTRACT_KEYS


def test_reproduce_short_horizon(tmp_path: Path) -> None:
    res = CliRunner().invoke(
        app, ["reproduce", "--out", str(tmp_path), "--duration", "3", "--no-video"]
    )
    assert res.exit_code == 0, res.output
    robust = json.loads((tmp_path / "robust" / "summary.json").read_text())
    nominal = json.loads((tmp_path / "non_robust" / "summary.json").read_text())
    for s in (robust, nominal):
        assert set(s) >= DESIGN_KEYS
        assert s["max_push_N"] > 20
    assert robust["robust"] is True and nominal["robust"] is False
    assert robust["frames_target_outside"] == 0
    assert robust["wall_min_margin_m"] >= -0.001
    assert nominal["wall_min_margin_m"] >= -0.001  # walls hold in both runs (paper)
    # the paper's claim, as our simulator reproduces it (docs/reproduction.md)
    assert nominal["frames_target_outside"] > 0
    assert (tmp_path / "robust" / "plots").is_dir()
