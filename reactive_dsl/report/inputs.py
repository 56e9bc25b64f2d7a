"""What the figures need besides the trace: robot limits, walls, image size, re-planned paths.

Plain data, so :func:`~reactive_dsl.report.plots.write_plots` can be called on a saved
``trace.npz`` alone (walls are then read from its ``wall_names``) or with everything a run
knows (:func:`plot_inputs`).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: Names of the ``trace["status"]`` codes, by code (``runtime.run.STATUS_CODE``).
STATUS_NAMES = ("optimal", "relaxed", "fallback")

_WALL_NAME = re.compile(r"^wall ([xyz])(>=|<=)([-+0-9.eE]+) \[([^\]]+)\]$")


@dataclass(frozen=True)
class WallLine:
    """A virtual wall ``sign * (p[axis] - value) >= 0`` on one robot frame.

    Attributes:
        name: The constraint's name (``"wall y>=0.2 [elbow]"``).
        axis: ``"x"``, ``"y"`` or ``"z"``.
        sign: +1 for ``>=``, -1 for ``<=``.
        value: Plane position, m.
        body: Constrained robot frame.
    """

    name: str
    axis: str
    sign: float
    value: float
    body: str

    @property
    def index(self) -> int:
        """0, 1, 2 for x, y, z."""
        return "xyz".index(self.axis)

    @classmethod
    def parse(cls, name: str) -> WallLine | None:
        """The wall a compiled constraint's name describes, or None if it is not one."""
        m = _WALL_NAME.match(str(name))
        if m is None:
            return None
        axis, op, value, body = m.groups()
        try:
            v = float(value)
        except ValueError:
            return None
        return cls(str(name), axis, 1.0 if op == ">=" else -1.0, v, body)


@dataclass(frozen=True)
class JointLimits:
    """Hard joint limits, each shape ``(n,)``: rad, rad/s, N m."""

    q_min: np.ndarray
    q_max: np.ndarray
    dq_max: np.ndarray
    tau_max: np.ndarray

    @classmethod
    def of(cls, robot: Any) -> JointLimits:
        """The limits of a :class:`~reactive_dsl.robot.Robot`."""
        return cls(
            np.asarray(robot.q_min, dtype=float),
            np.asarray(robot.q_max, dtype=float),
            np.asarray(robot.dq_max, dtype=float),
            np.asarray(robot.tau_max, dtype=float),
        )


@dataclass(frozen=True)
class Preview:
    """One re-planned trajectory (Ruckig) from cycle ``k`` to that cycle's goal.

    Attributes:
        k: Control cycle the plan was made at.
        t0: Its time, s.
        xyz: TCP positions along the plan, shape ``(samples, 3)``, m.
        duration: Planned time to the goal, s.
        next_xyz: The plan one cycle ahead (the controller's ``x_ref`` before compliance), m.
    """

    k: int
    t0: float
    xyz: np.ndarray
    duration: float
    next_xyz: np.ndarray | None = None


@dataclass(frozen=True)
class PlotInputs:
    """Everything the figures draw that the trace does not hold.

    Attributes:
        limits: Joint limits (None: joints are plotted without them).
        walls: Walls to draw (empty: read from the trace's ``wall_names``).
        image_size: Eye-in-hand image ``(width, height)``, px (None: no borders drawn).
        margin_px: ``keep_visible`` margin, px, or None.
        previews: Re-planned trajectories for the re-planning figure.
        force_deadband_N: Estimated force below which no push is assumed, N, or None.
    """

    limits: JointLimits | None = None
    walls: tuple[WallLine, ...] = ()
    image_size: tuple[int, int] | None = None
    margin_px: float | None = None
    previews: tuple[Preview, ...] = ()
    force_deadband_N: float | None = None  # noqa: N815 (unit suffix)
    joint_names: tuple[str, ...] = field(default_factory=tuple)


def walls_of(trace: Mapping[str, np.ndarray], walls: Sequence[WallLine] = ()) -> list[WallLine]:
    """``walls`` if given, else the walls named in the trace's ``wall_names``."""
    if walls:
        return list(walls)
    names = trace.get("wall_names")
    if names is None:
        return []
    return [w for w in (WallLine.parse(n) for n in np.asarray(names).tolist()) if w is not None]


def plot_inputs(
    controller: Any,
    trace: Mapping[str, np.ndarray] | None = None,
    *,
    every: int = 25,
) -> PlotInputs:
    """The inputs a compiled controller (``TaskController``) knows, with re-planned previews.

    Args:
        controller: The compiled program the trace was recorded with.
        trace: The run's trace (for the previews of the re-planning figure), or None.
        every: Draw the plan of every ``every``-th cycle.
    """
    from reactive_dsl.runtime.compliance import FORCE_DEADBAND_N

    robot = controller.robot
    walls = tuple(
        WallLine(w.name, w.axis, float(w.sign), float(w.value), w.body) for w in controller.walls
    )
    cam = getattr(robot, "camera", None)
    kv = controller.keep_visible
    previews: tuple[Preview, ...] = ()
    if trace is not None:
        from reactive_dsl.report.replan import replan_previews

        previews = tuple(
            replan_previews(
                trace, robot, controller.speed, controller.accel, Ts=controller.options.Ts,
                every=every,
            )
        )  # fmt: skip
    return PlotInputs(
        limits=JointLimits.of(robot),
        walls=walls,
        image_size=(int(cam.width), int(cam.height)) if cam is not None else None,
        margin_px=float(kv.margin_px) if kv is not None else None,
        previews=previews,
        force_deadband_N=FORCE_DEADBAND_N,
        joint_names=tuple(robot.joint_names),
    )
