"""Per-cycle trace: preallocated arrays filled by the run loop, saved as one ``trace.npz``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

PHASES = ("start", "reach", "pregrasp", "approach", "close", "lift", "track", "done")
#: What each column of ``timings_ns`` times (the interpreter's ``timings``), ns.
TIMINGS = ("kinematics", "otg", "qp_data", "qp_stage1", "qp_stage2", "cycle")


class Trace:
    """Column store of a run; ``k`` rows are valid after ``k`` calls of :meth:`record`.

    Every column is allocated once for ``capacity`` cycles, so recording costs a few copies.
    Ground-truth columns (``tcp_true``, ``wall_margin``, ``feature_true``) come from the
    simulator, never from the controller's own belief.
    """

    def __init__(self, capacity: int, n: int, n_rows: int, n_walls: int) -> None:
        c = capacity
        self.k = 0
        self.cols: dict[str, np.ndarray] = {
            "t": np.zeros(c),
            "q": np.zeros((c, n)),
            "dq": np.zeros((c, n)),
            "tau": np.zeros((c, n)),
            "q_ref": np.zeros((c, n)),
            "dq_ref": np.zeros((c, n)),
            "tau_ff": np.zeros((c, n)),
            "u": np.zeros((c, n)),
            "x": np.zeros((c, 6)),
            "x_ref": np.zeros((c, 6)),
            "dx_ref": np.zeros((c, 6)),
            "goal": np.zeros((c, 3)),
            "target_est": np.full((c, 3), np.nan),
            "tcp_true": np.zeros((c, 3)),
            "elbow_true": np.zeros((c, 3)),
            "object_true": np.zeros((c, 3)),
            "wall_margin": np.zeros((c, n_walls)),
            "feature_true": np.full((c, 2), np.nan),
            "feature_margin": np.full(c, np.nan),
            "visibility_on": np.zeros(c, dtype=bool),  # keep_visible rows in force
            "push": np.zeros((c, 3)),
            "force_est": np.zeros((c, 3)),
            "timings_ns": np.zeros((c, 6)),
            "status": np.zeros(c, dtype=np.int8),  # 0 optimal, 1 relaxed, 2 fallback
            "slack": np.zeros((c, n_rows)),
            "active": np.zeros((c, n_rows), dtype=bool),
            "phase": np.zeros(c, dtype=np.int8),
            "gripper": np.zeros(c),
            # what the plant did with the command of this cycle (from the simulator's servos)
            "q_true": np.zeros((c, n)),  # the plant's joint state (no encoder errors)
            "dq_true": np.zeros((c, n)),
            "torque_excess": np.full(c, -np.inf),  # max |demanded| - tau_max, N m
            "torque_saturated": np.zeros(c, dtype=bool),  # a servo was clipped
            "scene_contact": np.zeros(c, dtype=bool),  # the arm touched the fixed scene
            "object_contact": np.zeros(c, dtype=bool),  # the arm touched a free object
        }

    def __getitem__(self, name: str) -> np.ndarray:
        return self.cols[name][: self.k]

    def save(self, path: Path, meta: dict[str, np.ndarray]) -> None:
        data = {name: col[: self.k] for name, col in self.cols.items()}
        data.update(meta)
        np.savez_compressed(path, **data)


def load_trace(path: Path) -> dict[str, np.ndarray]:
    """Load a ``trace.npz`` (a directory holding one, or the file itself)."""
    p = Path(path)
    if p.is_dir():
        p = p / "trace.npz"
    with np.load(p, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}
