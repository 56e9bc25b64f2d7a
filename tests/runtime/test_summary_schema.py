"""summary.json's JSON Schema: shipped in the package, equal to the one the pydantic model
generates, and strict enough to reject what the contract forbids. Every summary the test
session writes is validated against it as it is written (``tests/conftest.py``)."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest
from typer.testing import CliRunner

from reactive_dsl.cli import app
from reactive_dsl.runtime.summary import CONTRACT_KEYS, shipped_schema_path, summary_schema

REGENERATE = "python -m reactive_dsl.runtime.summary > reactive_dsl/runtime/summary.schema.json"


def test_the_shipped_schema_is_the_generated_one() -> None:
    shipped = json.loads(shipped_schema_path().read_text("utf-8"))
    assert shipped == summary_schema(), f"the schema is stale; regenerate it: {REGENERATE}"
    assert set(shipped["required"]) == CONTRACT_KEYS
    assert shipped["additionalProperties"] is False


def test_a_run_summary_validates_and_broken_ones_do_not(tmp_path: Path, summary_validation) -> None:
    validate_summary, VALIDATED_SUMMARIES = summary_validation
    before = len(VALIDATED_SUMMARIES)
    res = CliRunner().invoke(app, ["run", "example:reach_point", "--perception", "truth",
                                   "--no-video", "--out", str(tmp_path)])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert len(VALIDATED_SUMMARIES) > before  # checked as it was written
    path = tmp_path / "summary.json"
    validate_summary(path)
    good = json.loads(path.read_text("utf-8"))
    assert good["rtask_version"] and good["robot"]["joints"] and good["scenario"] == "nominal"
    schema = json.loads(shipped_schema_path().read_text("utf-8"))
    validator = jsonschema.Draft202012Validator(schema)
    broken = [
        {k: v for k, v in good.items() if k != "outcome"},  # a contract key missing
        {**good, "unknown_key": 1},  # a key the model does not have
        {**good, "cycles": "many"},  # a wrong type
        {**good, "cycle_us": {"mean": 1.0}},  # a nested object incomplete
    ]
    for summary in broken:
        assert not validator.is_valid(summary), summary
    path.write_text(json.dumps({**good, "max_push_N": float("nan")}))
    with pytest.raises(ValueError, match="not JSON"):
        validate_summary(path)


def test_docs_outputs_documents_every_summary_key_and_trace_array(tmp_path: Path) -> None:
    from reactive_dsl.runtime.summary import RelaxedRows, RobotEntry, RobotFrame, Stats, Summary
    from reactive_dsl.runtime.trace import load_trace

    doc = (Path(__file__).resolve().parents[2] / "docs" / "outputs.md").read_text("utf-8")
    for model in (Summary, RelaxedRows, RobotEntry, RobotFrame, Stats):
        for key in model.model_fields:
            assert f"`{key}`" in doc, f"docs/outputs.md does not document `{key}`"
    args = ["--perception", "truth", "--duration", "0.1", "--no-video", "--out", str(tmp_path)]
    res = CliRunner().invoke(app, ["run", "example:minimal", *args])
    assert res.exit_code in (0, 1), res.output
    for name in load_trace(tmp_path):
        assert f"`{name}`" in doc, f"docs/outputs.md does not document the trace's `{name}`"
