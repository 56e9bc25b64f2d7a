"""Disturbance scenarios: timed external forces on bodies, read from TOML.

A scenario file::

    name = "push"
    [[push]]
    start_s = 2.0          # s, when the force starts ramping up
    duration_s = 1.2       # s, total time the force acts (ramps included)
    body = "hand"          # MuJoCo body it acts on, at the body's centre of mass
    force_N = [0, -40, 0]  # N, world frame, at full strength
    ramp_s = 0.2           # s, linear ramp up at the start and down at the end (default 0.1)

    [errors]               # optional: the world's errors (reactive_dsl.sim.errors)
    preset = "within"      # start from a preset (none, within, beyond) ...
    payload_kg = 0.5       # ... and override single magnitudes
    scale = 1.0            # every magnitude times this

Built-ins (``nominal``, ``push``) ship in ``reactive_dsl/sim/scenarios/``; they have no errors.
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    ValidationInfo,
    field_validator,
)

from reactive_dsl.errors import ScenarioError
from reactive_dsl.sim.errors import ErrorSpec, spec_from_table

BUILTIN_DIR = Path(__file__).resolve().parent / "scenarios"


class Push(BaseModel):
    """One timed force on one body (world frame, applied at its centre of mass)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    start_s: float = Field(ge=0.0, allow_inf_nan=False)
    duration_s: float = Field(gt=0.0, allow_inf_nan=False)
    body: str = Field(min_length=1)
    force_N: tuple[float, float, float]  # noqa: N815 (the TOML key spells the unit)
    ramp_s: float = Field(default=0.1, ge=0.0, allow_inf_nan=False)

    @field_validator("force_N", mode="before")
    @classmethod
    def _three_numbers(cls, v: Any) -> Any:
        if not isinstance(v, list | tuple) or len(v) != 3:
            raise ValueError("must be [fx, fy, fz]: three numbers, N, world frame")
        return v

    @field_validator("force_N")
    @classmethod
    def _finite(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        if not all(math.isfinite(f) for f in v):
            raise ValueError("must be finite")
        return v

    @field_validator("ramp_s")
    @classmethod
    def _ramps_fit(cls, v: float, info: ValidationInfo) -> float:
        duration = info.data.get("duration_s")
        if duration is not None and 2 * v > duration:
            raise ValueError(f"must be at most half of duration_s ({duration:g} s)")
        return v

    @property
    def peak_N(self) -> float:
        """Magnitude of the force at full strength, N."""
        return float(np.linalg.norm(self.force_N))

    def scale(self, t: float) -> float:
        """Ramp factor in [0, 1] at time ``t`` (s): trapezoid over ``[start, start + duration]``."""
        s = t - self.start_s
        if s < 0.0 or s >= self.duration_s:
            return 0.0
        if self.ramp_s == 0.0:
            return 1.0
        return min(1.0, s / self.ramp_s, (self.duration_s - s) / self.ramp_s)


class Scenario(BaseModel):
    """A named list of pushes."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = ""
    description: str = ""
    push: tuple[Push, ...] = ()
    errors: ErrorSpec | None = None

    # Where it was read from, for error messages about it (e.g. an unknown body in a scene).
    _source: str = PrivateAttr(default="<scenario>")
    _lines: dict[tuple[Any, ...], int] = PrivateAttr(default_factory=dict)

    def where(self, *loc: Any) -> str:
        """``file:line`` of the key at pydantic location ``loc`` (e.g. ``"push", 0, "body"``)."""
        line = self._lines.get(tuple(loc))
        return f"{self._source}:{line}" if line else self._source

    @property
    def max_push_N(self) -> float:
        """Largest peak force of any push, N (0 for none)."""
        return max((p.peak_N for p in self.push), default=0.0)


def builtin_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package."""
    return sorted(p.stem for p in BUILTIN_DIR.glob("*.toml"))


def load_scenario(name_or_path: str | os.PathLike[str]) -> Scenario:
    """A built-in scenario by name (``nominal``, ``push``) or a TOML file by path.

    Raises:
        ScenarioError: Unknown name, unreadable file, TOML syntax error, or a field that fails
            validation; the message gives ``file:line`` and the field.
    """
    s = str(name_or_path)
    builtin = BUILTIN_DIR / f"{s}.toml"
    path = builtin if ("/" not in s and not s.endswith(".toml") and builtin.is_file()) else Path(s)
    if not path.is_file():
        raise ScenarioError(
            f"unknown scenario '{s}': not a file and not a built-in "
            f"({', '.join(builtin_scenarios())})"
        )
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError(f"{path}: cannot read scenario: {e}") from e
    return parse_scenario(text, path, default_name=path.stem)


def parse_scenario(
    text: str, path: str | os.PathLike[str] = "<scenario>", default_name: str = ""
) -> Scenario:
    """Validate scenario TOML ``text``; ``path`` only labels error messages."""
    try:
        data: dict[str, Any] = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        # tomllib states the position only in the message: "... (at line 3, column 14)"
        m = re.search(r"\(at line (\d+), column (\d+)\)", str(e))
        where = f"{path}:{m[1]}:{m[2]}" if m else str(path)
        msg = str(e)[: m.start()].strip() if m else str(e)
        raise ScenarioError(f"{where}: invalid TOML: {msg}") from e
    data.setdefault("name", default_name)
    if "errors" in data:
        table = data["errors"]
        line = next(
            (i + 1 for i, ln in enumerate(text.splitlines()) if re.match(r"^\s*\[errors\]", ln)),
            None,
        )
        where = f"{path}:{line}" if line else str(path)
        if not isinstance(table, dict):
            raise ScenarioError(f"{where}: 'errors' must be a table ([errors])")
        data["errors"] = spec_from_table(table, f"{where}: [errors]")
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as e:
        err = e.errors()[0]
        loc = tuple(err["loc"])
        line = _line_of(text, loc)
        field = ".".join(str(x) if not isinstance(x, int) else f"[{x}]" for x in loc)
        field = field.replace(".[", "[")
        where = f"{path}:{line}" if line else str(path)
        more = f" (and {len(e.errors()) - 1} more)" if len(e.errors()) > 1 else ""
        msg = err["msg"].removeprefix("Value error, ")
        raise ScenarioError(f"{where}: field '{field or '<top>'}': {msg}{more}") from e
    scenario._source = str(path)
    lines = text.splitlines()
    for i in range(len(scenario.push)):
        for key in Push.model_fields:
            line = _line_of(text, ("push", i, key))
            if line and re.match(rf"^\s*{key}\s*=", lines[line - 1]):
                scenario._lines["push", i, key] = line
    return scenario


def _line_of(text: str, loc: tuple[Any, ...]) -> int | None:
    """1-based line of the key named by a pydantic error location (tomllib keeps no lines)."""
    lines = text.splitlines()
    header = re.compile(r"^\s*\[")
    start, end = 0, len(lines)
    keys = list(loc)
    if keys and keys[0] == "push" and len(keys) >= 2 and isinstance(keys[1], int):
        tables = [i for i, ln in enumerate(lines) if re.match(r"^\s*\[\[\s*push\s*\]\]", ln)]
        if keys[1] >= len(tables):
            return None
        start = tables[keys[1]] + 1
        end = next((i for i in range(start, len(lines)) if header.match(lines[i])), len(lines))
        keys = keys[2:]
        if not keys:
            return start  # the [[push]] header itself
    else:
        end = next((i for i in range(len(lines)) if header.match(lines[i])), len(lines))
    if not keys or not isinstance(keys[0], str):
        return start + 1 if start else None
    key = re.compile(rf"^\s*{re.escape(keys[0])}\s*=")
    for i in range(start, end):
        if key.match(lines[i]):
            return i + 1
    return start if start else None
