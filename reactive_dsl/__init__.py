"""reactive_dsl: one declarative instruction drives a torque-limited arm reactively.

    grasp orange keep_visible wall y>=0.2 compliant

The text is parsed into a typed :class:`~reactive_dsl.language.Program`, compiled with a robot
model into a CasADi QP over joint accelerations (built once, re-solved every 4 ms), and run by
the :class:`~reactive_dsl.runtime.Interpreter` against MuJoCo or the user's own robot.
"""

import os as _os

# Offscreen rendering works headless with EGL; set it before anything imports mujoco, and
# leave a user's own choice alone.
_os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"

from reactive_dsl.errors import ReactiveDSLError

__all__ = ["ReactiveDSLError", "__version__"]
