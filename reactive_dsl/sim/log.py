"""Where MuJoCo's warnings log goes: a file the caller names, or nowhere.

MuJoCo appends its warnings ("Nan, Inf or huge value in QPOS ...") to ``MUJOCO_LOG.TXT`` in
the current folder by default; a user's folder is not ours to write to. Importing
:mod:`reactive_dsl.sim` turns the file off; ``rtask run --out DIR`` points it into DIR.
"""

from __future__ import annotations

import os


def set_mujoco_log(path: str | os.PathLike[str] | None) -> None:
    """Send MuJoCo's log to the file ``path`` (created on the first warning), or nowhere."""
    import mujoco

    config = mujoco.MjLogConfig.get()
    config.logto_file = path is not None
    if path is not None:
        config.logfile = os.fspath(path)
    config.set()
