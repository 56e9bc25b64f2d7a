"""The figure of ``rtask reproduce --episodes``: robust against non-robust over many episodes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

COLORS = {"robust": "tab:blue", "non_robust": "tab:orange"}
LABELS = {"robust": "robust", "non_robust": "not robust"}


def plot_episode_stats(stats: dict[str, Any], runs: dict[str, list[dict]], path: Path) -> Path:
    """Rates with Wilson intervals, and per-episode wall and visibility margins."""
    fig = Figure(figsize=(12.0, 4.2), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    ax_rate, ax_wall, ax_vis = fig.subplots(1, 3)
    keys = [("success_rate", "success"), ("runs_target_outside", "target left image"),
            ("runs_wall_crossed", "wall crossed > 1 mm"),
            ("runs_torque_saturated", "servo saturated")]  # fmt: skip
    x = np.arange(len(keys))
    for j, label in enumerate(("robust", "non_robust")):
        s = stats[label]
        n = max(s["episodes"], 1)
        vals = [s["success_rate"]] + [s[k] / n for k, _ in keys[1:]]
        ax_rate.bar(x + (j - 0.5) * 0.38, vals, 0.38, color=COLORS[label], label=LABELS[label])
        lo, hi = s["success_ci95"]
        ax_rate.errorbar(x[0] + (j - 0.5) * 0.38, vals[0], yerr=[[vals[0] - lo], [hi - vals[0]]],
                         color="k", capsize=4)  # fmt: skip
        wm = [r["wall_min_margin_m"] for r in runs[label] if r["wall_min_margin_m"] is not None]
        if wm:
            ax_wall.hist(np.array(wm) * 1000, bins=30, alpha=0.6, color=COLORS[label],
                         label=LABELS[label])  # fmt: skip
        vm = [r["visibility_min_margin_px"] for r in runs[label]
              if r["visibility_min_margin_px"] is not None]  # fmt: skip
        if vm:
            ax_vis.hist(np.clip(vm, -100, None), bins=30, alpha=0.6, color=COLORS[label],
                        label=LABELS[label])  # fmt: skip
    ax_rate.set_xticks(x, [k[1] for k in keys], rotation=15)
    ax_rate.set_ylim(0, 1.05)
    ax_rate.set_ylabel("share of episodes")
    ax_rate.legend()
    ax_wall.axvline(0.0, color="tab:red", lw=2)
    ax_wall.axvline(-1.0, color="tab:red", lw=1, ls="--")
    ax_wall.set_xlabel("smallest wall margin per episode (mm)")
    ax_wall.legend()
    ax_vis.axvline(0.0, color="tab:red", lw=2)
    ax_vis.set_xlabel("smallest visibility margin per episode (px; below -100 at -100)")
    ax_vis.legend()
    err = stats.get("errors", {})
    fig.suptitle(
        f"{stats['robust']['episodes']} episodes, errors `{err.get('source', 'none')}` "
        f"x{err.get('scale', 1):g}, seed {stats.get('seed')}"
    )
    fig.savefig(path)
    return path
