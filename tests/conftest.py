"""Import the package before any test module imports MuJoCo.

``reactive_dsl`` sets ``MUJOCO_GL=egl`` (offscreen rendering) when it is imported; MuJoCo
picks its GL backend on its own first import. A test module that imports ``mujoco`` before
``reactive_dsl`` would otherwise leave later rendering tests in the same process on GLFW.
"""

import reactive_dsl  # noqa: F401
