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
from reactive_dsl.tomlio import TomlError, parse_toml, read_toml_text

BUILTIN_DIR = Path(__file__).resolve().parent / "scenarios"
#: Largest push force accepted, N: a person pushes with well under 0.3 kN; 10 kN would break
#: any arm, and a bound keeps every number the run reports finite.
MAX_PUSH_N = 10_000.0


class Push(BaseModel):
    """One timed force on one body (world frame, applied at its centre of mass).

    Strict types: numbers are TOML integers or floats (never booleans or strings).
    """

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)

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
        if any(isinstance(f, bool) or not isinstance(f, int | float) for f in v):
            raise ValueError("must be [fx, fy, fz]: three numbers (not booleans or strings)")
        return tuple(float(f) for f in v)

    @field_validator("force_N")
    @classmethod
    def _finite(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        if not all(math.isfinite(f) for f in v):
            raise ValueError("must be finite")
        if math.hypot(*v) > MAX_PUSH_N:
            raise ValueError(
                f"a push of {math.hypot(*v):.4g} N; at most {MAX_PUSH_N:g} N (a person pushes "
                "with well under 300 N)"
            )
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

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)

    name: str = ""
    description: str = ""
    push: tuple[Push, ...] = ()
    errors: ErrorSpec | None = None

    @field_validator("push", mode="before")
    @classmethod
    def _array_of_tables(cls, v: Any) -> Any:
        if not isinstance(v, list | tuple):
            raise ValueError("must be an array of [[push]] tables")
        return tuple(v)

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
        text = read_toml_text(path)
    except TomlError as e:
        raise ScenarioError(f"cannot read scenario: {e}") from None
    return parse_scenario(text, path, default_name=path.stem)


def parse_scenario(
    text: str, path: str | os.PathLike[str] = "<scenario>", default_name: str = ""
) -> Scenario:
    """Validate scenario TOML ``text``; ``path`` only labels error messages."""
    try:
        data: dict[str, Any] = parse_toml(text, path)
    except TomlError as e:
        raise ScenarioError(str(e)) from None
    data.setdefault("name", default_name)
    index = _KeyLines(text)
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
        line = index.line_of(loc)
        field = ".".join(str(x) if not isinstance(x, int) else f"[{x}]" for x in loc)
        field = field.replace(".[", "[")
        where = f"{path}:{line}" if line else str(path)
        more = f" (and {len(e.errors()) - 1} more)" if len(e.errors()) > 1 else ""
        msg = err["msg"].removeprefix("Value error, ")
        raise ScenarioError(f"{where}: field '{field or '<top>'}': {msg}{more}") from None
    scenario._source = str(path)
    for (table, key), line in index.keys.items():
        if table is not None and table < len(scenario.push):
            scenario._lines["push", table, key] = line
    return scenario


class _KeyLines:
    """Line numbers of the keys of a scenario file, found in one pass over its lines.

    tomllib keeps no positions; a scan per looked-up key made loading quadratic in the
    number of pushes (1,000 pushes took 37 s). ``keys`` maps ``(push index or None for the
    top level, key)`` to a 1-based line; ``headers`` holds each ``[[push]]`` header's line.
    """

    _HEADER = re.compile(r"^\s*\[")
    _PUSH = re.compile(r"^\s*\[\[\s*push\s*\]\]")
    _KEY = re.compile(r"^\s*([A-Za-z0-9_-]+)\s*=")

    def __init__(self, text: str) -> None:
        self.keys: dict[tuple[int | None, str], int] = {}
        self.headers: list[int] = []
        table: int | None = None
        other_table = False
        #: Lines looked at (each exactly once: loading is linear in the file's size).
        self.lines_scanned = 0
        for i, line in enumerate(text.splitlines(), start=1):
            self.lines_scanned += 1
            if self._HEADER.match(line):
                if self._PUSH.match(line):
                    self.headers.append(i)
                    table, other_table = len(self.headers) - 1, False
                else:
                    other_table = True
                continue
            if other_table:
                continue
            m = self._KEY.match(line)
            if m:
                self.keys.setdefault((table, m[1]), i)

    def line_of(self, loc: tuple[Any, ...]) -> int | None:
        """1-based line of the key at a pydantic error location, or None."""
        keys = list(loc)
        if len(keys) >= 2 and keys[0] == "push" and isinstance(keys[1], int):
            if keys[1] >= len(self.headers):
                return None
            if len(keys) == 2 or not isinstance(keys[2], str):
                return self.headers[keys[1]]
            return self.keys.get((keys[1], keys[2]), self.headers[keys[1]])
        if keys and isinstance(keys[0], str):
            return self.keys.get((None, keys[0]))
        return None
