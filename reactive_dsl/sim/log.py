"""Where MuJoCo's warnings log goes (:func:`reactive_dsl.resources.set_mujoco_log`).

MuJoCo appends its warnings ("Nan, Inf or huge value in QPOS ...") to ``MUJOCO_LOG.TXT`` in
the current folder by default; a user's folder is not ours to write to. Every place that
loads a model turns the file off first unless a caller chose one; ``rtask run --out DIR``
points it into DIR.
"""

from reactive_dsl.resources import default_mujoco_log, set_mujoco_log

__all__ = ["default_mujoco_log", "set_mujoco_log"]
