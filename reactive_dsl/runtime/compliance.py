"""``compliant``: the observer's TCP force drives the admittance filter on the reference (4.2).

The force comes from the interpreter's momentum observer (it runs for every program, because
its joint-torque estimate is also fed forward, see :mod:`reactive_dsl.runtime.interpreter`).
The formula here is SX: the interpreter compiles them into its per-cycle functions
(:mod:`reactive_dsl.runtime.cycle`).
"""

from __future__ import annotations

import casadi as ca

#: Forces below this (N) are treated as estimation error. On the bundled arm the observer (at
#: 80 1/s) reads up to ~4 N at the TCP during free motion (friction and discretisation
#: mismatch); letting that through makes the admittance push along the motion (positive
#: feedback).
FORCE_DEADBAND_N = 6.0


def push_force(estimate: ca.SX) -> ca.SX:
    """The part of an estimated TCP force beyond :data:`FORCE_DEADBAND_N` (a push), as SX.

    The magnitude is reduced by the deadband, the direction kept, so the result is continuous.
    """
    norm = ca.norm_2(estimate)
    return ca.if_else(
        norm > FORCE_DEADBAND_N,
        estimate * ((norm - FORCE_DEADBAND_N) / ca.fmax(norm, FORCE_DEADBAND_N)),
        ca.SX.zeros(3, 1),
    )
