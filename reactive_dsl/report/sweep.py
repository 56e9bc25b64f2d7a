"""Figures of a sweep (``DIR/figures/<axis>.png``), drawn from ``sweep.json`` alone.

One figure per grid axis, three panels against the axis' values, over the other axes: the
success rate with its Wilson 95 % interval, the worst wall margin and the worst visibility
margin; one line per robust flag (robust vs not). Matplotlib's object API on the Agg canvas.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

DPI = 110
STYLE = {
    True: {"color": "tab:blue", "label": "robust", "marker": "o", "ls": "-"},
    False: {"color": "tab:orange", "label": "not robust", "marker": "s", "ls": "--"},
}


def _positions(values: list[Any]) -> tuple[list[float], list[str] | None]:
    """Numeric axis values as they are; names (``push_body``) at 0, 1, 2, ... with labels."""
    if all(isinstance(v, int | float) for v in values):
        return [float(v) for v in values], None
    return [float(i) for i in range(len(values))], [str(v) for v in values]


def plot_axis(axis: str, rows: list[dict[str, Any]], path: Path) -> Path:
    """The figure of one axis from its ``by_axis`` entries of ``sweep.json``."""
    fig = Figure(figsize=(6.4, 7.2), dpi=DPI)
    FigureCanvasAgg(fig)
    ax_s, ax_w, ax_v = fig.subplots(3, 1, sharex=True)
    values = list(dict.fromkeys(r["value"] for r in rows))
    xs, labels = _positions(values)
    pos = dict(zip(values, xs, strict=True))
    for robust in (True, False):
        mine = [r for r in rows if r["robust"] is robust]
        if not mine:
            continue
        st = STYLE[robust]
        rated = [r for r in mine if r["success_rate"] is not None]
        x = [pos[r["value"]] for r in rated]
        y = [r["success_rate"] for r in rated]
        lo = [max(0.0, r["success_rate"] - r["success_ci95"][0]) for r in rated]
        hi = [max(0.0, r["success_ci95"][1] - r["success_rate"]) for r in rated]
        ax_s.errorbar(x, y, yerr=[lo, hi], capsize=3, **st)
        for ax, key, scale in ((ax_w, "worst_wall_margin_m", 1000.0),
                               (ax_v, "worst_visibility_margin_px", 1.0)):  # fmt: skip
            pts = [(pos[r["value"]], r[key] * scale) for r in mine if r[key] is not None]
            if pts:
                ax.plot(*zip(*pts, strict=True), **st)
    ax_s.set_ylabel("success rate")
    ax_s.set_ylim(-0.05, 1.05)
    ax_s.set_title(f"sweep over {axis} (95 % Wilson interval; others pooled)")
    ax_w.set_ylabel("worst wall margin (mm)")
    ax_v.set_ylabel("worst visibility margin (px)")
    for ax in (ax_w, ax_v):
        ax.axhline(0.0, color="tab:red", lw=1.0)
    for ax in (ax_s, ax_w, ax_v):
        ax.grid(alpha=0.3)
        handles, _ = ax.get_legend_handles_labels()
        if handles:
            ax.legend(loc="best", fontsize=8)
    if labels is not None:
        ax_v.set_xticks(xs, labels)
    ax_v.set_xlabel(axis)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def write_sweep_figures(sweep: dict[str, Any], out: Path) -> list[Path]:
    """One figure per axis of ``sweep`` (the ``sweep.json`` dict) into ``out/figures``."""
    return [
        plot_axis(axis, rows, Path(out) / "figures" / f"{axis}.png")
        for axis, rows in sweep.get("by_axis", {}).items()
    ]
