"""``summary.json``: the run's outcome in the keys DESIGN.md fixes (extend, never rename)."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict

#: The keys DESIGN.md fixes for ``summary.json`` (a contract other tools read: extend, never
#: rename). Written out literally, so a renamed field fails the tests.
CONTRACT_KEYS: frozenset[str] = frozenset(
    {
        "success", "outcome", "robust", "cycles", "sim_time_s", "final_position_error_m",
        "cycle_us", "qp_us", "qp_infeasible_cycles", "wall_min_margin_m",
        "visibility_min_margin_px", "frames_target_outside", "joint_limit_violations",
        "torque_limit_violations", "max_push_N",
    }
)  # fmt: skip


class Stats(BaseModel):
    """Wall-time statistics, µs."""

    mean: float
    p50: float
    p99: float
    max: float


class RelaxedRows(BaseModel):
    """A constraint the QP had to relax, with the DSL text and span that produced it."""

    name: str
    source: str
    line: int | None
    column: int | None
    cycles: int
    max_slack: float
    #: The robot frames the relaxed rows bind (``tcp`` for task bounds, the camera for
    #: ``keep_visible``, the wall's frame).
    frames: list[str] = []


class RobotFrame(BaseModel):
    """The file's frame a role was mapped to."""

    name: str
    kind: str  # "site", "body" or "camera"
    origin: str  # where the choice came from ("--tcp", ".robot.toml [frames]", "default ...")


class RobotEntry(BaseModel):
    """The robot that ran: its file, joints, frames, and which quantities are defaults."""

    name: str
    file: str
    joints: list[str]
    frames: dict[str, RobotFrame]
    defaults: list[str]  # e.g. "dq_max", "ddq_max", "home", "frames.tcp"
    notes: list[str]  # what was chosen or assumed, as the run header said it


class Summary(BaseModel):
    """Keys fixed by DESIGN.md first; the rest are extensions."""

    model_config = ConfigDict(extra="forbid")

    success: bool
    outcome: str
    robust: bool
    cycles: int
    sim_time_s: float
    final_position_error_m: float
    cycle_us: Stats
    qp_us: Stats
    qp_infeasible_cycles: int
    wall_min_margin_m: float | None
    visibility_min_margin_px: float | None
    frames_target_outside: int
    joint_limit_violations: int
    torque_limit_violations: int
    max_push_N: float  # noqa: N815 (the contract's key)
    # extensions
    message: str = ""
    #: The rtask version that wrote this summary.
    rtask_version: str = ""
    #: The program text (comments and surrounding blank lines removed as written).
    program: str = ""
    #: The file the program was read from (``rtask run``), "" when given as text.
    program_file: str = ""
    scenario: str = ""
    backend: str = ""
    perception: str = ""
    seed: int = 0
    relaxed: list[RelaxedRows] = []
    fallback_cycles: int = 0
    #: False while the output folder is being written, or when the run was interrupted;
    #: True once every file of the run is written (DESIGN.md).
    complete: bool = False
    #: The run was stopped by the user (SIGINT) before its outcome or its duration.
    interrupted: bool = False
    #: Why the controller braked, when the outcome is `fault` (runtime/safety.py codes).
    fault: str | None = None
    #: Cycles in which a servo sat at its torque limit (the plant clipped the demand).
    torque_saturated_cycles: int = 0
    #: Cycles that ended with the moving arm (links, hand, fingers) touching the fixed scene
    #: (table, floor); a free object such as the target does not count. No controller term
    #: models such a contact: its reaction enters the observer as if it were a push.
    scene_contact_cycles: int = 0
    #: Cycles that ended with the moving arm touching a free object (the target, another
    #: object). A `grasp` touches its target by design; a `reach` never should: a push that
    #: knocks the target sets it moving, which no row models.
    object_contact_cycles: int = 0
    #: The target's true projection left the image while `keep_visible` was in force, whatever
    #: the task's outcome (a short loss is bridged by the perception grace period).
    target_left_image: bool = False
    #: Some constrained body crossed its wall by more than 1 mm (the run is then no success).
    wall_crossed: bool = False
    #: Cycles in which the QP relaxed a wall row (the run is then no success).
    wall_relaxed_cycles: int = 0
    #: The world's errors in force (magnitudes and constant draws); {} for an exact world.
    errors: dict[str, Any] = {}
    #: The robot that ran (file, joints, frames, which quantities are defaults); None when a
    #: caller gave its own model without one.
    robot: RobotEntry | None = None


#: The JSON Schema of ``summary.json``, generated from :class:`Summary` and shipped beside this
#: module. Regenerate it after changing the model (a test compares the two):
#: ``python -m reactive_dsl.runtime.summary > reactive_dsl/runtime/summary.schema.json``
SCHEMA_FILE = "summary.schema.json"


def _number_or_null(node: Any) -> Any:
    """Every ``"type": "number"`` of ``node`` also admits null: the writer stores a non-finite
    number as null (strict JSON has no NaN or Infinity)."""
    if isinstance(node, dict):
        out = {k: _number_or_null(v) for k, v in node.items()}
        if out.get("type") == "number":
            out["type"] = ["number", "null"]
        return out
    if isinstance(node, list):
        return [_number_or_null(v) for v in node]
    return node


def summary_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of ``summary.json``, from the pydantic model (a float
    may be null: a non-finite number is written as null)."""
    schema = _number_or_null(Summary.model_json_schema(mode="serialization"))
    schema["description"] = (
        "summary.json, written by `rtask run --out DIR` (docs/outputs.md). Generated from "
        "reactive_dsl.runtime.summary.Summary; do not edit by hand. A number is null where "
        "its value was not finite (strict JSON)."
    )
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **schema}


def shipped_schema_path():
    """Where the package ships the schema (``reactive_dsl/runtime/summary.schema.json``)."""
    from pathlib import Path

    return Path(__file__).with_name(SCHEMA_FILE)


if __name__ == "__main__":
    import json
    import sys

    sys.stdout.write(json.dumps(summary_schema(), indent=2, ensure_ascii=False) + "\n")
