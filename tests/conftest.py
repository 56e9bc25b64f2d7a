"""Import the package before any test module imports MuJoCo, and validate every summary.json.

``reactive_dsl`` sets ``MUJOCO_GL=egl`` (offscreen rendering) when it is imported; MuJoCo
picks its GL backend on its own first import. A test module that imports ``mujoco`` before
``reactive_dsl`` would otherwise leave later rendering tests in the same process on GLFW.

Every summary.json a test writes through ``write_summary`` (run, reproduce, the CLI, the
episode runner in this process) is checked against the JSON Schema the package ships, as it
is written.
"""

import json
from pathlib import Path

import pytest

import reactive_dsl  # noqa: F401

#: Every summary.json the session wrote through ``write_summary`` and validated.
VALIDATED_SUMMARIES: list[Path] = []


def validate_summary(path: Path) -> None:
    """``path`` (a summary.json) is strict JSON and valid against the shipped JSON Schema."""
    import jsonschema

    from reactive_dsl.runtime.summary import shipped_schema_path

    def no_constant(name: str) -> float:
        raise ValueError(f"{path}: {name} is not JSON")

    data = json.loads(path.read_text("utf-8"), parse_constant=no_constant)
    schema = json.loads(shipped_schema_path().read_text("utf-8"))
    jsonschema.Draft202012Validator(schema).validate(data)


@pytest.fixture(autouse=True, scope="session")
def _every_written_summary_validates():
    """Wrap ``write_summary`` for the whole session (see the module docstring)."""
    from reactive_dsl.runtime import run

    real = run.write_summary

    def checked(summary, out, *args, **kwargs):
        written = real(summary, out, *args, **kwargs)
        path = Path(out) / "summary.json"
        validate_summary(path)
        VALIDATED_SUMMARIES.append(path)
        return written

    run.write_summary = checked
    try:
        yield
    finally:
        run.write_summary = real


@pytest.fixture
def summary_validation():
    """``(validate_summary, VALIDATED_SUMMARIES)`` for the schema's own tests."""
    return validate_summary, VALIDATED_SUMMARIES
