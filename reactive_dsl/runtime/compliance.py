"""``compliant``: the observer's TCP force drives the admittance filter on the reference (4.2).

The force comes from the interpreter's momentum observer (it runs for every program, because
its joint-torque estimate is also fed forward, see :mod:`reactive_dsl.runtime.interpreter`).
"""

from __future__ import annotations

import math

import numpy as np

from reactive_dsl.control.admittance import Admittance

#: Forces below this (N) are treated as estimation error. On the bundled arm the observer (at
#: 80 1/s) reads up to ~4 N at the TCP during free motion (friction and discretisation
#: mismatch); letting that through makes the admittance push along the motion (positive
#: feedback).
FORCE_DEADBAND_N = 6.0


def push_force(estimate: np.ndarray, out: np.ndarray) -> np.ndarray:
    """The part of an estimated TCP force beyond :data:`FORCE_DEADBAND_N` (a push), in ``out``.

    The magnitude is reduced by the deadband, the direction kept, so the result is continuous.
    """
    norm = math.sqrt(estimate @ estimate)
    if norm <= FORCE_DEADBAND_N:
        out[:] = 0.0
    else:
        np.multiply(estimate, (norm - FORCE_DEADBAND_N) / norm, out=out)
    return out


class Compliance:
    """Per cycle: estimate the push, shift the reference, and reset the filter after the QP."""

    def __init__(self, mass_damping: tuple[float, float], Ts: float) -> None:
        mass, damping = mass_damping
        self.admittance = Admittance(mass, damping, Ts, dim=3)
        self.force = np.zeros(3)
        self._dx_ref_plan = np.zeros(3)
        self._dx_next = np.zeros(3)

    def reset(self) -> None:
        self.admittance.reset()
        self.force[:] = 0.0

    def apply(self, force: np.ndarray, x_ref: np.ndarray, dx_ref: np.ndarray) -> None:
        """Shift ``x_ref[:3]``, ``dx_ref[:3]`` by the admittance's response to ``force`` (13)–(14).

        Args:
            force: External force at the TCP beyond the deadband (:func:`push_force`), N.
            x_ref: Planned task position one cycle ahead, modified in place.
            dx_ref: Planned task velocity one cycle ahead, modified in place.
        """
        self.force[:] = force
        self._dx_ref_plan[:] = dx_ref[:3]
        self.admittance.update(self.force, x_ref[:3], dx_ref[:3])

    def anti_windup(self, dx_next: np.ndarray) -> None:
        """``Δẋ_{k+1} = ẋ_{k+1} − ẋ^ref_{k+1}`` from the QP's predicted next task velocity."""
        self.admittance.anti_windup(dx_next[:3], self._dx_ref_plan)
