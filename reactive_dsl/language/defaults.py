"""Documented defaults: the value a parameter takes when the program leaves it out.

Every number here is in SI units (pixels for image quantities). The paper's case study
(Zanchettin & Rocco 2017, section 6) fixes compliance (eq. 13–14: M = I, D = 20 I) and the
robust error bounds (section 6.2: 8 px, 4 px/s, 1 mm, 1 mm/s); the task bounds are the
defaults the trajectory generator (eq. 2) uses when no `speed`/`accel` modifier is given.
"""

from __future__ import annotations

from reactive_dsl.language.units import SI_SYMBOL, Dimension

#: Cartesian speed bound of the TCP when no `speed` modifier is given, m/s.
SPEED_MAX_M_S = 0.3
#: Cartesian acceleration bound of the TCP when no `accel` modifier is given, m/s².
ACCEL_MAX_M_S2 = 1.5
#: Time after which the task stops with outcome `timeout`, s.
TIMEOUT_S = 20.0
#: Distance TCP-to-target at which `reach` counts as reached, m.
TOLERANCE_M = 0.005
#: Smallest distance of the target's projection to the image border under `keep_visible`, px.
KEEP_VISIBLE_MARGIN_PX = 20.0
#: Apparent Cartesian mass of the admittance under `compliant` (eq. 13, M = m I), kg.
COMPLIANT_MASS_KG = 1.0
#: Apparent Cartesian damping under `compliant` (eq. 13, D = d I), N s/m.
COMPLIANT_DAMPING_NS_PER_M = 20.0
#: Bound on the image-feature measurement error under `robust` (section 6.2), px.
ROBUST_FEATURE_PX = 8.0
#: Bound on the image-feature velocity error under `robust`, px/s.
ROBUST_FEATURE_PX_S = 4.0
#: Bound on the position error of a wall-constrained body under `robust`, m.
ROBUST_WALL_M = 0.001
#: Bound on the velocity error of a wall-constrained body under `robust`, m/s.
ROBUST_WALL_M_S = 0.001
#: Frames a `wall` constrains when it has no `for` list.
WALL_BODIES: tuple[str, ...] = ("tcp", "elbow")

#: Unit of a bare number, by the dimension its parameter expects: always the SI (or pixel) unit
#: the package computes in.
BARE_UNIT: dict[Dimension, str] = dict(SI_SYMBOL)

#: `reach`/`grasp` of a scene object first go this far above its centre (m): the pre-grasp
#: pose, with the gripper pointing down and the eye-in-hand camera looking at the object.
APPROACH_HEIGHT_M = 0.10
