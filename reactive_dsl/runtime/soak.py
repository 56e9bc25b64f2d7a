"""``rtask soak``: many randomized, lint-clean episodes, and the figures that must stay zero.

:func:`random_episodes` draws ``n`` episodes from one seed: programs of every action
(``reach`` a point or the object, ``grasp``, ``track``) with random walls, speed, compliance
and robustness, random start configurations, pushes up to :data:`MAX_PUSH_N` on any moving
link of the arm, and the ``within`` error model (the world's errors inside the bounds the
robust constraints assume). A draw is kept only if it checks and lints clean against the
robot and scene (``is_clean``, given by the caller: this layer does not import ``lint/``) and
its walls hold at its own start pose (lint checks them at ``home`` only).

The episodes run through the shared episode runner (:mod:`reactive_dsl.runtime.episode`);
:func:`soak_metrics` turns the results into ``soak.json`` (``docs/reliability.md``).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from reactive_dsl.runtime.episode import EpisodeConfig, EpisodeResult

#: Largest push drawn, N (a firm human shove).
MAX_PUSH_N = 80.0
#: Largest wall crossing that is not a violation, m (DESIGN.md: wall > 1 mm).
WALL_TOLERANCE_M = 1e-3
#: Every drawn program's timeout, s; an episode simulates it plus 2 s.
TIMEOUT_S = 8.0
#: Start configurations: home plus a uniform offset of at most this per joint, rad.
START_SPREAD_RAD = 0.25
#: Distance a drawn wall keeps from the start and the goal of the frames it binds, m.
WALL_CLEARANCE_M = 0.04
#: Draws tried per episode before giving up on a lint-clean one.
MAX_DRAWS = 200
ACTIONS = ("reach_point", "reach_object", "grasp", "track")


def push_bodies(scene: str | Path) -> list[str]:
    """Moving bodies of the arm that carries the ``tcp`` site in an MJCF scene (push targets)."""
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(scene))
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tcp")
    b = int(m.site_bodyid[site])
    chain = []
    while b != 0:
        chain.append(b)
        b = int(m.body_parentid[b])
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in reversed(chain)]
    moving = [n for n, b in zip(names, reversed(chain), strict=True) if _moves(m, b)]
    return moving


def _moves(m, body: int) -> bool:
    while body != 0:
        if m.body_jntnum[body] > 0:
            return True
        body = int(m.body_parentid[body])
    return False


class EpisodeDrawer:
    """Draws lint-clean random episodes for the bundled robot and scene."""

    def __init__(
        self,
        is_clean: Callable[[str], bool],
        perception: str = "truth",
        errors: str | None = "within",
    ) -> None:
        from reactive_dsl.robot import SCENE_PATH, Robot
        from reactive_dsl.robot.facts import scene_facts

        self.robot = Robot.bundled()
        self.facts = scene_facts()
        self.bodies = push_bodies(SCENE_PATH)
        self.perception = perception
        self.errors = errors
        self.is_clean = is_clean
        self._i_tcp = self.robot.frame_index("tcp")
        self._i_elbow = self.robot.frame_index("elbow")

    def _start(self, rng: np.random.Generator) -> np.ndarray:
        r = self.robot
        q = r.q_home + rng.uniform(-START_SPREAD_RAD, START_SPREAD_RAD, r.n)
        return np.clip(q, r.q_min + 0.05, r.q_max - 0.05)

    def _frames_at(self, q: np.ndarray) -> dict[str, np.ndarray]:
        r = self.robot
        r.update(q, np.zeros(r.n))
        return {"tcp": r.pos[self._i_tcp].copy(), "elbow": r.pos[self._i_elbow].copy()}

    def _program(self, rng: np.random.Generator, start: dict[str, np.ndarray]) -> str:
        action = ACTIONS[int(rng.integers(len(ACTIONS)))]
        name = "orange" if rng.random() < 0.5 else "object"
        obj = self.facts.target_position(name)
        above = obj + np.array([0.0, 0.0, 0.1])  # the pre-grasp / approach point
        if action == "reach_point":
            goal = rng.uniform([0.25, 0.05, 0.1], [0.6, 0.7, 0.55]).round(3)
            head, goal_tcp = f"reach [{goal[0]}, {goal[1]}, {goal[2]}]", goal
        elif action == "reach_object":
            head, goal_tcp = f"reach {name}", above
        elif action == "grasp":
            head, goal_tcp = f"grasp {name}", above
        else:
            head, goal_tcp = f"track {name}", above
        mods = []
        for _ in range(int(rng.integers(0, 3))):
            wall = self._wall(rng, start, goal_tcp, grasp_z=obj[2] if action == "grasp" else None)
            if wall:
                mods.append(wall)
        if action != "reach_point" and rng.random() < 0.4:
            mods.append("keep_visible")
        if rng.random() < 0.5:
            mods.append("compliant")
        if rng.random() < 0.4 and mods:
            mods.append("robust")
        if rng.random() < 0.4:
            mods.append(f"speed <= {rng.uniform(0.1, 0.5):.2f} m/s")
        track = action == "track"
        mods.append(f"timeout {4.0 if track else TIMEOUT_S:g} s")
        order = rng.permutation(len(mods))
        return " ".join([head, *(mods[i] for i in order)])

    def _wall(self, rng, start, goal_tcp, grasp_z) -> str | None:
        axis = int(rng.integers(3))
        frames = ["tcp", "elbow"] if rng.random() < 0.6 else [["tcp", "elbow"][rng.integers(2)]]
        points = [start[f][axis] for f in frames]
        if "tcp" in frames:
            points.append(goal_tcp[axis])
            if grasp_z is not None and axis == 2:
                points.append(grasp_z)
        lo, hi = min(points), max(points)
        if rng.random() < 0.5:  # the allowed side is above: the wall below everything
            value, op = lo - rng.uniform(WALL_CLEARANCE_M, 0.3), ">="
        else:
            value, op = hi + rng.uniform(WALL_CLEARANCE_M, 0.3), "<="
        if axis == 2 and op == ">=" and value < -0.2:
            return None
        names = ", ".join(frames)
        return f"wall {'xyz'[axis]} {op} {value:.3f} for {names}"

    def _push(self, rng: np.random.Generator) -> dict[str, Any]:
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        force = (direction * rng.uniform(5.0, MAX_PUSH_N)).round(1)
        start = float(rng.uniform(0.2, 4.0))
        duration = float(rng.uniform(0.2, 1.5))
        return {
            "start_s": round(start, 3),
            "duration_s": round(duration, 3),
            "body": self.bodies[int(rng.integers(len(self.bodies)))],
            "force_N": [float(f) for f in force],
            "ramp_s": round(min(0.1, duration / 2), 3),
        }

    def draw(self, rng: np.random.Generator, index: int) -> EpisodeConfig:
        """One lint-clean episode (a program, a start, pushes, errors, a seed)."""
        for _ in range(MAX_DRAWS):
            q0 = self._start(rng)
            start = self._frames_at(q0)
            if start["tcp"][2] < 0.1:
                continue
            text = self._program(rng, start)
            if not self.is_clean(text):
                continue
            pushes = [self._push(rng) for _ in range(int(rng.integers(0, 3)))]
            options: dict[str, Any] = {"q0": [float(v) for v in q0]}
            if self.errors is not None:
                options["errors"] = self.errors
            return EpisodeConfig(
                program=text,
                program_name=f"soak-{index:05d}",
                scenario={"name": f"soak-{index:05d}", "push": pushes},
                seed=int(rng.integers(2**31)),
                perception=self.perception,
                duration=(4.0 if text.startswith("track") else TIMEOUT_S) + 2.0,
                options=options,
            )
        raise RuntimeError(f"no lint-clean episode in {MAX_DRAWS} draws")  # pragma: no cover


def random_episodes(
    n: int,
    seed: int,
    is_clean: Callable[[str], bool],
    perception: str = "truth",
    errors: str | None = "within",
) -> list[EpisodeConfig]:
    """``n`` random episodes whose programs pass ``is_clean``, the same for the same ``seed``."""
    drawer = EpisodeDrawer(is_clean, perception, errors)
    rng = np.random.default_rng(seed)
    return [drawer.draw(rng, i) for i in range(n)]


def _hard(summary: dict[str, Any]) -> dict[str, int]:
    wall = summary.get("wall_min_margin_m")
    return {
        "joint": int(summary.get("joint_limit_violations") or 0),
        "torque": int(summary.get("torque_limit_violations") or 0),
        "wall": int(wall is not None and wall < -WALL_TOLERANCE_M),
    }


def soak_metrics(results: Sequence[EpisodeResult]) -> dict[str, Any]:
    """The figures of ``soak.json`` from episode results.

    ``hard_violations`` sums, over the episodes that reported success, the cycles beyond a
    joint (position or velocity) or torque limit and the episodes whose wall margin went
    below −1 mm: a success must never hide one. ``nan_commands`` counts episodes whose
    controller computed a non-finite command (the guard's ``command_not_finite`` fault, or a
    simulator that refused a non-finite reference); ``tracebacks`` counts internal errors.
    """
    outcomes: Counter[str] = Counter()
    hard = Counter({"joint": 0, "torque": 0, "wall": 0})
    hard_all = Counter({"joint": 0, "torque": 0, "wall": 0})
    nan_commands = tracebacks = infeasible = successes = 0
    faults: Counter[str] = Counter()
    errors: list[dict[str, str]] = []
    for r in results:
        if r.summary is None:
            msg = r.error or "no summary"
            outcomes["error"] += 1
            if "non-finite" in msg:
                nan_commands += 1
            if msg.startswith("internal error"):
                tracebacks += 1
            errors.append({"episode": r.config.program_name, "error": msg})
            continue
        s = r.summary
        outcomes[str(s.get("outcome"))] += 1
        infeasible += int(s.get("qp_infeasible_cycles") or 0)
        if s.get("fault"):
            faults[str(s["fault"])] += 1
            nan_commands += s["fault"] == "command_not_finite"
        h = _hard(s)
        hard_all.update(h)
        if s.get("success"):
            successes += 1
            hard.update(h)
    return {
        "episodes": len(results),
        "successes": successes,
        "hard_violations": sum(hard.values()),
        "hard_violations_by_kind": dict(hard),
        "hard_violations_all_episodes": dict(hard_all),
        "nan_commands": nan_commands,
        "tracebacks": tracebacks,
        "infeasible_cycles": infeasible,
        "outcomes": dict(sorted(outcomes.items())),
        "faults": dict(sorted(faults.items())),
        "errors": errors[:20],
    }


def soak_passed(metrics: dict[str, Any]) -> bool:
    """Exit 0 only when these three are zero."""
    return (
        metrics["hard_violations"] == 0
        and metrics["nan_commands"] == 0
        and metrics["tracebacks"] == 0
    )
