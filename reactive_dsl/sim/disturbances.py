"""Disturbances applied to the world: a scenario's timed pushes and start placements of objects.

A push is a force on a body's centre (``data.xfrc_applied``), evaluated at every physics
substep with the trapezoid ramp of :meth:`reactive_dsl.sim.scenario.Push.scale`. Placements
move free bodies (the objects) to given start positions at every reset.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from reactive_dsl.errors import ScenarioError
from reactive_dsl.sim.scenario import Scenario

FloatArray = NDArray[np.float64]


def check_push_bodies(scenario: Scenario, bodies: dict[str, int]) -> None:
    """Every push names a body of the scene (not the world).

    Raises:
        ScenarioError: One does not, with the scenario file's location of the field.
    """
    for i, p in enumerate(scenario.push):
        if p.body not in bodies or p.body == "world":
            shown = ", ".join(b for b in bodies if b and b != "world")
            raise ScenarioError(
                f"{scenario.where('push', i, 'body')}: field 'push[{i}].body': "
                f"the scene has no body '{p.body}' (bodies: {shown})"
            )


def free_body_placements(
    mj: Any, m: Any, bodies: dict[str, int], placements: dict[str, ArrayLike] | None
) -> list[tuple[int, FloatArray]]:
    """``(qpos address, xyz)`` of each placed free body, checked.

    Raises:
        ScenarioError: An unknown body, a body without a free joint, or not 3 finite numbers.
    """
    out: list[tuple[int, FloatArray]] = []
    for name, pos in (placements or {}).items():
        xyz = np.asarray(pos, dtype=float)
        if name not in bodies:
            raise ScenarioError(f"cannot place `{name}`: the scene has no such body")
        j = int(m.body_jntadr[bodies[name]])
        if j < 0 or m.jnt_type[j] != mj.mjtJoint.mjJNT_FREE:
            raise ScenarioError(f"cannot place `{name}`: it is not a free body")
        if xyz.shape != (3,) or not np.all(np.isfinite(xyz)):
            raise ScenarioError(f"placement of `{name}` must be 3 finite numbers (m)")
        out.append((int(m.jnt_qposadr[j]), xyz))
    return out


class Pushes:
    """A scenario's pushes as flat arrays, evaluated at physics-substep times."""

    def __init__(self, scenario: Scenario | None, body_id: dict[str, int]) -> None:
        pushes = scenario.push if scenario is not None else ()
        self.n = len(pushes)
        self.start = [p.start_s for p in pushes]
        self.stop = [p.start_s + p.duration_s for p in pushes]
        self.ramp = [p.ramp_s for p in pushes]
        self.body = [body_id[p.body] for p in pushes]
        self.force = np.array([p.force_N for p in pushes], dtype=np.float64).reshape(-1, 3)
        self.bodies = sorted(set(self.body))
        self.t_first = min(self.start, default=math.inf)
        self.t_last = max(self.stop, default=-math.inf)

    def scale(self, i: int, t: float) -> float:
        """Trapezoid ramp factor of push ``i`` at time ``t`` (same law as :meth:`Push.scale`)."""
        s = t - self.start[i]
        dur = self.stop[i] - self.start[i]
        if s < 0.0 or s >= dur:
            return 0.0
        r = self.ramp[i]
        if r == 0.0:
            return 1.0
        return min(1.0, s / r, (dur - s) / r)

    def active(self, t: float) -> bool:
        return self.t_first <= t < self.t_last

    def apply(self, xfrc: FloatArray, t: float) -> None:
        """Write the forces at time ``t`` into ``data.xfrc_applied`` (rows of push bodies)."""
        for b in self.bodies:
            xfrc[b, :3] = 0.0
        for i in range(self.n):
            s = self.scale(i, t)
            if s > 0.0:
                xfrc[self.body[i], :3] += s * self.force[i]

    def clear(self, xfrc: FloatArray) -> None:
        for b in self.bodies:
            xfrc[b, :3] = 0.0

    def total(self, t: float, out: FloatArray) -> FloatArray:
        """Sum of all pushes' force vectors at time ``t``, N, world frame."""
        out[:] = 0.0
        for i in range(self.n):
            s = self.scale(i, t)
            if s > 0.0:
                out += s * self.force[i]
        return out
