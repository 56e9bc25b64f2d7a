"""A sweep: a grid of episodes, the table they are recorded in, and its aggregate.

A grid axis is ``name=start:stop:count`` (``count`` evenly spaced values, both ends included)
or ``name=a,b,c``. Axes are

- the push: ``push_N`` (peak force, N), ``push_dir_deg`` (azimuth in the horizontal plane,
  degrees from +x towards +y: -90 pushes towards -y), ``push_start_s``, ``push_duration_s``,
  ``push_body``; they edit the first push of the base scenario;
- any :class:`~reactive_dsl.runtime.run.RunConfig` field (``truth_noise_px``,
  ``camera_latency_s``, and whatever fields the run grows, e.g. an error model's scale);
- any ``{name}`` placeholder in the program text (``wall y >= {wall_y} m``).

Every grid point runs once per seed and per robust flag. Episodes are recorded as rows of
``episodes.parquet`` (a directory of Parquet parts, written as results arrive, read as one
table by :func:`read_episodes` or any Parquet reader), and aggregated per grid point and
robust flag by :func:`aggregate` into what ``sweep.json`` holds.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import os
import re
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from reactive_dsl.errors import ReactiveDSLError
from reactive_dsl.runtime.episode import EpisodeConfig, EpisodeResult, run_config_fields
from reactive_dsl.runtime.run import RunConfig

PUSH_AXES = ("push_N", "push_dir_deg", "push_start_s", "push_duration_s", "push_body")
#: The push the push axes start from when the base scenario has none (the built-in `push`).
DEFAULT_PUSH = {
    "start_s": 0.5,
    "duration_s": 1.0,
    "body": "hand",
    "force_N": (0.0, -40.0, 0.0),
    "ramp_s": 0.2,
}
PLACEHOLDER = re.compile(r"\{([A-Za-z_][A-Za-z0-9_]*)\}")
WILSON_Z = 1.959963984540054  # two-sided 95 %
#: A wall counts as crossed below this margin (the same 1 mm ``success`` allows).
WALL_CROSSED_M = -1e-3
EPISODES_FILE = "episodes.parquet"


class SweepError(ReactiveDSLError):
    """A grid or sweep specification is invalid (bad input, exit code 2)."""


@dataclass(frozen=True)
class Axis:
    """One grid axis: a name and its values (floats, or strings for ``push_body``)."""

    name: str
    values: tuple[Any, ...]


def _number(text: str, spec: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise SweepError(f"--grid {spec}: `{text}` is not a number") from None
    if not math.isfinite(v):
        raise SweepError(f"--grid {spec}: `{text}` is not a finite number")
    return v


def _tidy(v: float) -> float:
    """``v`` rounded to 12 significant digits (0.30000000000000004 -> 0.3)."""
    return float(f"{v:.12g}")


def parse_axis(spec: str) -> Axis:
    """``name=start:stop:count`` or ``name=a,b,c`` -> :class:`Axis`.

    Raises:
        SweepError: Not of either form, a count below 1, or a push value that is not a
            number (``push_body`` takes names; a placeholder or a text option, words).
    """
    name, eq, rhs = spec.partition("=")
    name, rhs = name.strip(), rhs.strip()
    if not eq or not name or not rhs:
        raise SweepError(f"--grid {spec}: expected name=start:stop:count or name=a,b,c")
    if ":" in rhs:
        parts = rhs.split(":")
        if len(parts) != 3:
            raise SweepError(f"--grid {spec}: a range is start:stop:count")
        start, stop = _number(parts[0], spec), _number(parts[1], spec)
        try:
            count = int(parts[2])
        except ValueError:
            raise SweepError(f"--grid {spec}: the count `{parts[2]}` is not an integer") from None
        if count < 1:
            raise SweepError(f"--grid {spec}: the count must be at least 1")
        if count == 1:
            values: tuple[Any, ...] = (_tidy(start),)
        else:
            step = (stop - start) / (count - 1)
            values = tuple(_tidy(start + i * step) for i in range(count))
        return Axis(name, values)
    items = [v.strip() for v in rhs.split(",")]
    if any(not v for v in items):
        raise SweepError(f"--grid {spec}: an empty value in the list")
    if name == "push_body":
        return Axis(name, tuple(items))
    # push axes are numbers; a run option takes its default's kind; a placeholder may be a
    # word (`wall {axis} >= 0.2`)
    default = _run_config_default(name)
    if name not in PUSH_AXES and (
        isinstance(default, str) or (default is None and not _numeric(items))
    ):
        return Axis(name, tuple(items))
    return Axis(name, tuple(_tidy(_number(v, spec)) for v in items))


def _numeric(items: Sequence[str]) -> bool:
    try:
        [float(v) for v in items]
    except ValueError:
        return False
    return True


def _run_config_default(name: str) -> Any:
    for f in dataclasses.fields(RunConfig):
        if f.name == name and f.default is not dataclasses.MISSING:
            return f.default
    return None


def placeholders(text: str) -> list[str]:
    """Names of the ``{name}`` placeholders in a program text, in order of appearance."""
    seen: dict[str, None] = {}
    for m in PLACEHOLDER.finditer(text):
        seen.setdefault(m[1], None)
    return list(seen)


def fill(text: str, values: dict[str, Any]) -> str:
    """The program text with each ``{name}`` replaced by its value."""

    def sub(m: re.Match[str]) -> str:
        v = values[m[1]]
        return f"{v:.10g}" if isinstance(v, float) else str(v)

    return PLACEHOLDER.sub(sub, text)


def valid_axes(program_text: str) -> list[str]:
    """Every axis name a sweep of this program accepts."""
    return [*PUSH_AXES, *run_config_fields(), *placeholders(program_text)]


@dataclass
class SweepSpec:
    """What a sweep runs: the program, the grid, seeds, robust flags and the episode base.

    Attributes:
        program: The program text (may hold ``{name}`` placeholders).
        program_name: Its file name, for diagnostics.
        axes: The grid axes, in the order given.
        seeds: Seeds each grid point runs with.
        robust: Robust flags each grid point runs with (``True``, ``False`` or both).
        scenario: The base scenario (the fields of :class:`~reactive_dsl.sim.Scenario`).
        base: Other :class:`EpisodeConfig` fields every episode shares (robot, frames,
            perception, duration, options).
    """

    program: str
    program_name: str
    axes: list[Axis]
    seeds: list[int]
    robust: list[bool]
    scenario: dict[str, Any]
    base: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        valid = valid_axes(self.program)
        names = [a.name for a in self.axes]
        for name in names:
            if name not in valid:
                raise SweepError(f"unknown grid axis `{name}`; valid axes: {', '.join(valid)}")
            if name in self.base.get("options", {}):
                raise SweepError(f"`{name}` is both a grid axis and a fixed option")
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise SweepError(f"grid axis `{sorted(dup)[0]}` is given twice")
        missing = [p for p in placeholders(self.program) if p not in names]
        if missing:
            raise SweepError(
                f"{self.program_name}: placeholder `{{{missing[0]}}}` has no grid axis "
                f"(add --grid {missing[0]}=...)"
            )
        if any(a.name in PUSH_AXES for a in self.axes) and not self.scenario.get("push"):
            self.scenario = {**self.scenario, "push": [DEFAULT_PUSH]}
        if not self.seeds:
            raise SweepError("--seeds must be at least 1")

    def points(self) -> list[dict[str, Any]]:
        """The grid points (one dict of axis values each), first axis slowest."""
        names = [a.name for a in self.axes]
        return [dict(zip(names, vs, strict=True)) for vs in itertools.product(
            *(a.values for a in self.axes))]  # fmt: skip

    def scenario_at(self, point: dict[str, Any]) -> dict[str, Any]:
        """The base scenario with the point's push axes applied to its first push."""
        push_vals = {k: v for k, v in point.items() if k in PUSH_AXES}
        if not push_vals:
            return self.scenario
        pushes = [dict(p) for p in self.scenario["push"]]
        p = pushes[0]
        force = [float(f) for f in p["force_N"]]
        peak = math.sqrt(sum(f * f for f in force))
        n = float(push_vals.get("push_N", peak))
        if "push_dir_deg" in push_vals:
            a = math.radians(float(push_vals["push_dir_deg"]))
            force = [n * math.cos(a), n * math.sin(a), 0.0]
        elif peak > 0.0:
            force = [f * n / peak for f in force]
        else:
            force = [n, 0.0, 0.0]
        p["force_N"] = [_tidy(round(f, 9)) + 0.0 for f in force]  # no 1e-15 N from cos(90°)
        if "push_start_s" in push_vals:
            p["start_s"] = float(push_vals["push_start_s"])
        if "push_duration_s" in push_vals:
            p["duration_s"] = float(push_vals["push_duration_s"])
        if "push_body" in push_vals:
            p["body"] = str(push_vals["push_body"])
        # a short push keeps its ramps within it
        p["ramp_s"] = min(float(p.get("ramp_s", 0.1)), float(p["duration_s"]) / 2.0)
        name = self.scenario.get("name", "sweep")
        return {**self.scenario, "name": name, "push": pushes}

    def episodes(self) -> list[tuple[int, EpisodeConfig]]:
        """Every episode with the index of its grid point: points x robust flags x seeds."""
        out = []
        base = dict(self.base)
        base_options = dict(base.pop("options", {}))
        for i, point in enumerate(self.points()):
            text = fill(self.program, point)
            options = dict(base_options)
            options.update({k: v for k, v in point.items() if k in run_config_fields()})
            scenario = self.scenario_at(point)
            for robust in self.robust:
                for seed in self.seeds:
                    cfg = EpisodeConfig(
                        program=text,
                        program_name=self.program_name,
                        scenario=scenario,
                        seed=seed,
                        robust=robust,
                        options=options,
                        **base,
                    )
                    out.append((i, cfg))
        return out


# ------------------------------------------------------------------------- the table
def flatten(prefix: str, value: Any, out: dict[str, Any]) -> None:
    """Nested dicts as ``a_b`` columns; lists as JSON text (one scalar per column)."""
    if isinstance(value, dict):
        for k, v in value.items():
            flatten(f"{prefix}_{k}" if prefix else str(k), v, out)
    elif isinstance(value, list | tuple):
        out[prefix] = json.dumps(value, allow_nan=False)
    else:
        out[prefix] = value


def episode_row(result: EpisodeResult, point: int, axes: dict[str, Any]) -> dict[str, Any]:
    """One row of ``episodes.parquet``: the episode's config and every summary metric."""
    c = result.config
    row: dict[str, Any] = {
        "key": result.key,
        "point": point,
        **axes,
        "robust": c.robust,
        "seed": c.seed,
        "error": result.error,
        "attempts": result.attempts,
        "setup_s": result.setup_s,
        "run_s": result.run_s,
        "worker": result.worker,
        "config": c.model_dump_json(),
    }
    if result.summary is not None:
        flatten("", result.summary, row)  # the summary's value wins (it is what ran)
    return row


class EpisodeTable:
    """``DIR/episodes.parquet``: a directory of Parquet parts, one per flush.

    A part is written under a hidden name and renamed, so a reader (and a resumed sweep)
    never sees half a part. :meth:`compact` rewrites the parts as one.
    """

    def __init__(self, out: Path) -> None:
        self.path = Path(out) / EPISODES_FILE
        self._rows: list[dict[str, Any]] = []
        self._last = time.monotonic()

    def keys(self) -> set[str]:
        """Keys of the episodes already recorded."""
        table = read_episodes(self.path, columns=["key"])
        return set() if table is None else set(table.column("key").to_pylist())

    def add(self, row: dict[str, Any], every_s: float = 5.0, every_n: int = 64) -> None:
        """Buffer a row; write a part when ``every_n`` rows or ``every_s`` seconds piled up."""
        self._rows.append(row)
        if len(self._rows) >= every_n or time.monotonic() - self._last >= every_s:
            self.flush()

    def flush(self) -> None:
        """Write the buffered rows as a new part."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        self._last = time.monotonic()
        if not self._rows:
            return
        self.path.mkdir(parents=True, exist_ok=True)
        table = pa.Table.from_pylist(self._rows)
        name = f"part-{time.time_ns():020d}-{os.getpid()}.parquet"
        tmp = self.path / f".{name}.tmp"
        pq.write_table(table, tmp)
        tmp.replace(self.path / name)
        self._rows.clear()

    def compact(self) -> None:
        """Rewrite every part as one (same rows)."""
        import pyarrow.parquet as pq

        self.flush()
        parts = _parts(self.path)
        if len(parts) <= 1:
            return
        table = read_episodes(self.path)
        name = f"part-{time.time_ns():020d}-{os.getpid()}.parquet"
        tmp = self.path / f".{name}.tmp"
        pq.write_table(table, tmp)
        tmp.replace(self.path / name)
        for p in parts:
            p.unlink()


def _parts(path: Path) -> list[Path]:
    if not path.is_dir():
        return []
    return sorted(p for p in path.glob("*.parquet") if not p.name.startswith((".", "_")))


def read_episodes(path: Path, columns: list[str] | None = None) -> Any:
    """All rows of an ``episodes.parquet`` directory as one ``pyarrow.Table`` (None if none).

    Parts whose columns differ (a column that was all null in one part) are unified.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    tables = []
    for p in _parts(Path(path)):
        t = pq.read_table(p)
        if columns is not None:
            t = t.select([c for c in columns if c in t.column_names])
        tables.append(t)
    if not tables:
        return None
    return pa.concat_tables(tables, promote_options="permissive")


# ------------------------------------------------------------------------- the aggregate
def wilson(successes: int, n: int, z: float = WILSON_Z) -> tuple[float, float] | None:
    """Wilson score interval of a success rate (95 % by default); None for no trial."""
    from reactive_dsl.runtime.episodes import wilson as wilson_interval

    if n == 0:
        return None
    lo, hi = wilson_interval(successes, n, z)
    p = successes / n
    return min(lo, p), max(hi, p)  # holds p itself (rounding left 1 - 1e-16 above p = 1)


def _min(values: Iterable[Any]) -> float | None:
    vs = [v for v in values if v is not None]
    return min(vs) if vs else None


COUNTS = (
    "frames_target_outside",
    "joint_limit_violations",
    "torque_limit_violations",
    "qp_infeasible_cycles",
)


def aggregate_group(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Success rate (Wilson 95 % CI), worst margins and violation counts of some episodes."""
    ran = [r for r in rows if r.get("error") is None]
    k = sum(1 for r in ran if r.get("success"))
    ci = wilson(k, len(ran))
    outcomes: dict[str, int] = {}
    for r in ran:
        outcomes[r["outcome"]] = outcomes.get(r["outcome"], 0) + 1
    wall = [r.get("wall_min_margin_m") for r in ran]
    return {
        "episodes": len(rows),
        "errors": len(rows) - len(ran),
        "successes": k,
        "success_rate": k / len(ran) if ran else None,
        "success_ci95": list(ci) if ci else None,
        "worst_wall_margin_m": _min(wall),
        "worst_visibility_margin_px": _min(r.get("visibility_min_margin_px") for r in ran),
        "episodes_wall_crossed": sum(1 for w in wall if w is not None and w < WALL_CROSSED_M),
        "episodes_target_outside": sum(1 for r in ran if (r.get("frames_target_outside") or 0)),
        "violations": {c: int(sum(r.get(c) or 0 for r in ran)) for c in COUNTS},
        "outcomes": dict(sorted(outcomes.items())),
    }


def aggregate(
    spec: SweepSpec, episodes: list[tuple[int, EpisodeConfig]], rows: list[dict[str, Any]]
) -> dict[str, Any]:
    """``sweep.json``: the sweep's spec and, per grid point and robust flag, its aggregate;
    ``by_axis``: the same per value of each axis and robust flag, over the other axes.

    Only rows of this sweep's episodes count (a resumed directory may hold others).
    """
    by_key = {r["key"]: r for r in rows}
    points = spec.points()
    groups: dict[tuple[int, bool], list[dict[str, Any]]] = {}
    for i, cfg in episodes:
        row = by_key.get(cfg.key())
        if row is not None:
            groups.setdefault((i, bool(cfg.robust)), []).append(row)
    out_points = []
    by_axis: dict[str, list[dict[str, Any]]] = {}
    for a in spec.axes:
        marg = by_axis[a.name] = []
        for value in a.values:
            for robust in spec.robust:
                g = [
                    row
                    for (i, r), rs in groups.items()
                    if r == robust and points[i][a.name] == value
                    for row in rs
                ]
                marg.append({"value": value, "robust": robust, **aggregate_group(g)})
    for i, point in enumerate(points):
        for robust in spec.robust:
            g = groups.get((i, robust), [])
            out_points.append({"point": i, "axes": point, "robust": robust, **aggregate_group(g)})
    done = sum(len(g) for g in groups.values())
    return {
        "program": spec.program,
        "program_name": spec.program_name,
        "axes": {a.name: list(a.values) for a in spec.axes},
        "seeds": spec.seeds,
        "robust": spec.robust,
        "scenario": spec.scenario,
        "base": spec.base,
        "episodes": len(episodes),
        "recorded": done,
        "complete": done == len(episodes),
        "points": out_points,
        "by_axis": by_axis,
    }
