"""The paper's claim as a statistic: many randomized episodes, robust and not, same draws.

Each episode draws one push (size, direction, timing, ramp) and one seed of the world's errors;
the robust and the non-robust controller run on exactly the same draw. :func:`aggregate` turns
the runs' summaries into the ``stats.json`` numbers (rates with Wilson 95 % intervals, counts of
runs that lost the target, crossed a wall, left a joint range, saturated a servo).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

#: Ranges the pushes are drawn from: the case study's human shove, randomized.
PUSH_FORCE_N = (15.0, 60.0)
PUSH_AZIMUTH_DEG = 60.0  # around the direction towards the wall (-y), horizontal plane
PUSH_ELEVATION_DEG = 20.0
PUSH_START_S = (0.2, 1.4)
PUSH_DURATION_S = (0.4, 1.2)
PUSH_RAMP_S = (0.05, 0.2)
#: A wall crossed by more than this counts as crossed (the summary's rule).
WALL_CROSS_M = 1e-3


@dataclass(frozen=True)
class EpisodeDraw:
    """One episode's random draws (the push and the errors' seed)."""

    index: int
    seed: int
    start_s: float
    duration_s: float
    ramp_s: float
    force_N: tuple[float, float, float]  # noqa: N815

    def scenario_toml(self, body: str) -> str:
        fx, fy, fz = self.force_N
        return (
            f'name = "episode-{self.index}"\n'
            f'description = "randomized push of episode {self.index}"\n\n'
            f"[[push]]\nstart_s = {self.start_s:.4f}\nduration_s = {self.duration_s:.4f}\n"
            f'body = "{body}"\nforce_N = [{fx:.3f}, {fy:.3f}, {fz:.3f}]\n'
            f"ramp_s = {self.ramp_s:.4f}\n"
        )


def draw_episodes(n: int, seed: int) -> list[EpisodeDraw]:
    """``n`` episodes' draws from ``seed`` (the same seed gives the same episodes)."""
    out = []
    for i in range(n):
        rng = np.random.default_rng([int(seed), 15, i])
        mag = rng.uniform(*PUSH_FORCE_N)
        az = math.radians(rng.uniform(-PUSH_AZIMUTH_DEG, PUSH_AZIMUTH_DEG))
        el = math.radians(rng.uniform(-PUSH_ELEVATION_DEG, PUSH_ELEVATION_DEG))
        ce = math.cos(el)
        f = mag * np.array([math.sin(az) * ce, -math.cos(az) * ce, math.sin(el)])
        dur = rng.uniform(*PUSH_DURATION_S)
        ramp = min(rng.uniform(*PUSH_RAMP_S), 0.5 * dur)
        out.append(
            EpisodeDraw(
                index=i,
                seed=int(seed) * 100_003 + i,
                start_s=float(rng.uniform(*PUSH_START_S)),
                duration_s=float(dur),
                ramp_s=float(ramp),
                force_N=(float(f[0]), float(f[1]), float(f[2])),
            )
        )
    return out


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a proportion ``k / n`` (95 % by default)."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def record(draw: EpisodeDraw, summary: dict[str, Any]) -> dict[str, Any]:
    """The numbers of one run (a ``summary.json`` dict) that the statistic needs."""
    wm = summary["wall_min_margin_m"]
    return {
        "episode": draw.index,
        "seed": draw.seed,
        "push": asdict(draw),
        "success": bool(summary["success"]),
        "outcome": summary["outcome"],
        "frames_target_outside": int(summary["frames_target_outside"]),
        "visibility_min_margin_px": summary["visibility_min_margin_px"],
        "wall_min_margin_m": wm,
        "wall_crossed": bool(wm is not None and wm < -WALL_CROSS_M),
        "wall_relaxed_cycles": int(summary["wall_relaxed_cycles"]),
        "joint_limit_violations": int(summary["joint_limit_violations"]),
        "torque_limit_violations": int(summary["torque_limit_violations"]),
        "torque_saturated_cycles": int(summary["torque_saturated_cycles"]),
        "scene_contact_cycles": int(summary.get("scene_contact_cycles", 0)),
        "object_contact_cycles": int(summary.get("object_contact_cycles", 0)),
        "qp_relaxed_cycles": int(summary["qp_infeasible_cycles"]),
        "max_push_N": float(summary["max_push_N"]),
    }


def aggregate(records: list[dict[str, Any]]) -> dict[str, Any]:
    """``stats.json`` numbers of one controller over its episodes."""
    n = len(records)
    k = sum(r["success"] for r in records)
    lo, hi = wilson(k, n)
    margins = [r["wall_min_margin_m"] for r in records if r["wall_min_margin_m"] is not None]
    return {
        "episodes": n,
        "success_rate": k / n if n else 0.0,
        "success_ci95": [lo, hi],
        "runs_target_outside": sum(r["frames_target_outside"] > 0 for r in records),
        "cycles_target_outside": sum(r["frames_target_outside"] for r in records),
        "runs_wall_crossed": sum(r["wall_crossed"] for r in records),
        "runs_wall_relaxed": sum(r["wall_relaxed_cycles"] > 0 for r in records),
        "worst_wall_margin_m": min(margins) if margins else None,
        "runs_joint_violation": sum(r["joint_limit_violations"] > 0 for r in records),
        "runs_torque_violation": sum(r["torque_limit_violations"] > 0 for r in records),
        "runs_torque_saturated": sum(r["torque_saturated_cycles"] > 0 for r in records),
        "runs_scene_contact": sum(r["scene_contact_cycles"] > 0 for r in records),
        "runs_wall_crossed_with_contact": sum(
            r["wall_crossed"] and r["scene_contact_cycles"] > 0 for r in records
        ),
        "runs_object_contact": sum(r.get("object_contact_cycles", 0) > 0 for r in records),
        "runs_target_outside_with_object_contact": sum(
            r["frames_target_outside"] > 0 and r.get("object_contact_cycles", 0) > 0
            for r in records
        ),
        "qp_relaxed_cycles": sum(r["qp_relaxed_cycles"] for r in records),
        "outcomes": {o: sum(r["outcome"] == o for r in records) for o in
                     sorted({r["outcome"] for r in records})},
    }  # fmt: skip


def episode_configs(
    program_text: str,
    program_name: str,
    draws: list[EpisodeDraw],
    perception: str,
    duration: float | None,
    options: dict[str, Any],
    body: str = "hand",
) -> list[Any]:
    """One :class:`~reactive_dsl.runtime.episode.EpisodeConfig` per draw and controller
    (robust first), the push inline, ``options`` (e.g. ``errors``) forwarded to RunConfig."""
    from reactive_dsl.runtime.episode import EpisodeConfig

    out = []
    for d in draws:
        fx, fy, fz = d.force_N
        scenario = {
            "name": f"episode-{d.index}",
            "push": [{"start_s": d.start_s, "duration_s": d.duration_s, "body": body,
                      "force_N": [fx, fy, fz], "ramp_s": d.ramp_s}],
        }  # fmt: skip
        for robust in (True, False):
            out.append(
                EpisodeConfig(
                    program=program_text,
                    program_name=program_name,
                    scenario=scenario,
                    seed=d.seed,
                    robust=robust,
                    perception=perception,
                    duration=duration,
                    options=options,
                )
            )
    return out


def run_episodes(
    program_text: str,
    program_name: str,
    draws: list[EpisodeDraw],
    perception: str,
    duration: float | None,
    options: dict[str, Any],
    *,
    workers: int | None = None,
    use_ray: bool = True,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, list[dict[str, Any]]]:
    """Run every draw robust and not (same draw, same seed) through the shared episode runner
    (:func:`~reactive_dsl.runtime.episode.run_many`, on Ray) and return their records.

    Raises:
        ReactiveDSLError: An episode could not run (its message names the episode).
    """
    from reactive_dsl.errors import ReactiveDSLError
    from reactive_dsl.runtime.episode import run_many

    configs = episode_configs(program_text, program_name, draws, perception, duration, options)
    done = [0]

    def on_result(_: Any) -> None:
        done[0] += 1
        if progress is not None:
            progress(done[0], len(configs))

    results = run_many(configs, workers=workers, use_ray=use_ray, on_result=on_result)
    out: dict[str, list[dict[str, Any]]] = {"robust": [], "non_robust": []}
    for i, res in enumerate(results):
        d = draws[i // 2]
        if not res.ok or res.summary is None:
            raise ReactiveDSLError(f"episode {d.index} (seed {d.seed}): {res.error}")
        out["robust" if i % 2 == 0 else "non_robust"].append(record(d, res.summary))
    return out
