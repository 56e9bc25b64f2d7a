"""The simulated world: MuJoCo plant with axis servos, eye-in-hand camera, disturbance scenarios.

``sim/`` knows nothing of the controller: it takes joint references and feed-forward torques
and returns what a real arm measures (see ``docs/robot.md``).
"""

from reactive_dsl.sim.log import default_mujoco_log, set_mujoco_log
from reactive_dsl.sim.scenario import (
    Push,
    Scenario,
    builtin_scenarios,
    load_scenario,
    parse_scenario,
)
from reactive_dsl.sim.world import CONTROL_DT, PHYSICS_DT, CameraFrame, Measured, Sim

__all__ = [
    "CONTROL_DT",
    "PHYSICS_DT",
    "CameraFrame",
    "Measured",
    "Push",
    "Scenario",
    "Sim",
    "builtin_scenarios",
    "load_scenario",
    "parse_scenario",
    "set_mujoco_log",
]

default_mujoco_log()  # never MUJOCO_LOG.TXT in the user's current folder
