"""Drive the arm from your own 250 Hz loop through the embedding API.

The simulator stands in for a real arm here: replace ``sim.reset()`` / ``sim.step(...)`` by your
robot's driver (read joint positions, velocities and motor torques; send position/velocity
references and a feed-forward torque to the axis controllers) and the loop stays the same.

Run:  python examples/embed_loop.py
"""

from __future__ import annotations

import numpy as np

from reactive_dsl.language import parse
from reactive_dsl.robot import Robot
from reactive_dsl.runtime import Interpreter, Measurements
from reactive_dsl.sim import Sim


def main() -> int:
    program = parse("reach [0.45, 0.3, 0.3] wall y >= 0.25 speed <= 0.25 m/s tolerance 3 mm")
    robot = Robot.bundled()  # the controller's model (Pinocchio), same MJCF as the plant
    ctrl = Interpreter(program, robot)
    sim = Sim()  # your robot would go here
    meas = sim.reset()
    extra = Measurements()
    for _ in range(int(8.0 / sim.dt)):
        extra.tau = meas.tau  # motor torques feed the sensorless force estimate
        cmd = ctrl.step(meas.q, meas.dq, extra, meas.t)
        if cmd.status.done:
            break
        meas = sim.step(cmd.q_ref, cmd.dq_ref, cmd.tau_ff, cmd.gripper)
    st = ctrl.status
    tcp = sim.site_position("tcp")
    print(f"outcome: {st.outcome} ({st.message}); TCP at {np.round(tcp, 4)} after {meas.t:.2f} s")
    return 0 if st.outcome == "reached" else 1


if __name__ == "__main__":
    raise SystemExit(main())
