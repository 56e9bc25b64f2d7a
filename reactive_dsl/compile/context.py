"""Symbols shared by every constraint/objective family while a program is compiled."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import casadi as ca

from reactive_dsl.compile.layout import ParamLayout
from reactive_dsl.errors import CompileError, RobotModelError


class FrameSymbols(NamedTuple):
    """Per-cycle kinematics of one robot frame as SX parameters (world-aligned, SI)."""

    pos: ca.SX  # (3, 1) m
    rot: ca.SX  # (3, 3) world-from-frame
    jac: ca.SX  # (6, n) rows [linear; angular]
    dJdq: ca.SX  # noqa: N815 (6, 1) classical drift acceleration at u = 0


@dataclass
class CompileContext:
    """What a family may read: the robot, the sampling time and the parameter symbols.

    The robot's stacked per-frame arrays (``pos``, ``rot``, ``jac``, ``dJdq``) are declared as
    whole blocks so the runtime copies them with four slice assignments per cycle.
    """

    robot: Any
    Ts: float
    layout: ParamLayout = field(default_factory=ParamLayout)

    def __post_init__(self) -> None:
        n = self.robot.n
        nf = len(self.robot.frames)
        self.n = n
        self.u = ca.SX.sym("u", n)
        lay = self.layout
        self.q = lay.add("q", n)
        self.dq = lay.add("dq", n)
        self.M = lay.add("M", n, n)
        self.h = lay.add("h", n)
        self.tau_f = lay.add("tau_f", n)
        self._pos = lay.add("frame_pos", nf, 3)
        self._rot = lay.add("frame_rot", nf * 3, 3)
        self._jac = lay.add("frame_jac", nf * 6, n)
        self._dJdq = lay.add("frame_dJdq", nf, 6)

    def frame(self, name: str) -> FrameSymbols:
        """Symbols of the robot frame ``name``; raises CompileError if the robot lacks it."""
        try:
            i = self.robot.frame_index(name)
        except (KeyError, ValueError, LookupError, RobotModelError) as e:
            known = ", ".join(self.robot.frames)
            raise CompileError(f"the robot has no frame `{name}` (it has: {known})") from e
        return FrameSymbols(
            pos=self._pos[i, :].T,
            rot=self._rot[3 * i : 3 * i + 3, :],
            jac=self._jac[6 * i : 6 * i + 6, :],
            dJdq=self._dJdq[i, :].T,
        )
