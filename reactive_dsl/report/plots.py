"""Figures of one run (``DIR/plots/*.png``): the paper's figures 5–10 and the robot's limits.

Drawn with matplotlib's object API on the Agg canvas (no pyplot, no global backend state), from
the trace alone plus :class:`~reactive_dsl.report.inputs.PlotInputs`. Every figure copes with
missing data: no wall, no target, no push, an empty trace.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from reactive_dsl.display import length
from reactive_dsl.report.inputs import STATUS_NAMES, PlotInputs, WallLine, walls_of

DPI = 110
_WALL_STYLE = {"color": "tab:red", "lw": 2.0}
_PUSH_SHADE = {"color": "tab:orange", "alpha": 0.15, "lw": 0}

Trace = Mapping[str, np.ndarray]


def _summary_dict(summary: Any) -> dict[str, Any]:
    if summary is None:
        return {}
    if hasattr(summary, "model_dump"):
        return summary.model_dump()
    return dict(summary)


def _col(trace: Trace, name: str) -> np.ndarray | None:
    a = trace.get(name)
    if a is None:
        return None
    a = np.asarray(a)
    return a if a.size else None


def _figure(rows: int = 1, cols: int = 1, size: tuple[float, float] = (8.0, 4.5), **kw: Any):
    fig = Figure(figsize=size, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False, **kw)
    return fig, axes


#: Colour of a limit line in the joints figure; no joint is drawn in it.
LIMIT_COLOUR = "black"
#: Joint colours: matplotlib's tab10 without red (a joint in red read as a limit line) and
#: without grey (the push shading), cycled beyond eight joints.
JOINT_COLOURS = (
    "tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink", "tab:olive",
    "tab:cyan",
)  # fmt: skip


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    return path


def _runs(t: np.ndarray, on: np.ndarray) -> list[tuple[float, float]]:
    """``(start, width)`` of each run of consecutive True cycles, one period wide per cycle."""
    if not on.any():
        return []
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.004
    edges = np.flatnonzero(np.diff(np.r_[0, on.astype(np.int8), 0]))
    return [
        (float(t[a]) - dt / 2, float(t[b - 1] - t[a]) + dt)
        for a, b in zip(edges[::2], edges[1::2], strict=True)
    ]


def _shade_pushes(ax: Any, t: np.ndarray, push: np.ndarray | None) -> None:
    """Shade the time intervals during which the scenario pushed."""
    if push is None or len(push) != len(t):
        return
    runs = _runs(t, np.linalg.norm(push, axis=1) > 1e-9)
    for start, width in runs:
        ax.axvspan(start, start + width, **_PUSH_SHADE)
    if runs:
        ax.axvspan(np.nan, np.nan, label="push applied", **_PUSH_SHADE)


def program_line(text: str) -> str:
    """A program's instruction on one line, without its comments."""
    code = (line.split("#", 1)[0] for line in text.splitlines())
    return " ".join(" ".join(code).split())


def as_run(text: str, robust: bool | None) -> str:
    """The program line as it ran: a run with robust bounds off (``--no-robust``) drops the
    program's ``robust`` modifier and says so, so its figures never read as robust ones."""
    line = program_line(text)
    if robust is not False or not line:
        return line
    from reactive_dsl.errors import ReactiveDSLError
    from reactive_dsl.language import format_program, parse

    try:
        program = parse(text)
    except ReactiveDSLError:
        return f"{line}  (robust bounds off)"
    ins = program.instruction
    kept = tuple(m for m in ins.modifiers if m.kind != "robust")
    if len(kept) == len(ins.modifiers):
        return line
    bare = program.model_copy(
        update={"instruction": ins.model_copy(update={"modifiers": kept}), "source": ""}
    )
    return f"{program_line(format_program(bare))}  (run with robust bounds off)"


def _title(fig: Figure, summary: dict[str, Any], what: str) -> None:
    program = as_run(summary.get("program", ""), summary.get("robust"))
    extra = f"\n{program}" if program else ""
    fig.suptitle(f"{what}{extra}", fontsize=10)


def _no_data(ax: Any, text: str) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="0.4")
    ax.set_xticks([])
    ax.set_yticks([])


# ---------------------------------------------------------------------------- figures


def plot_qp_time(trace: Trace, summary: dict[str, Any], path: Path, _: PlotInputs) -> Path:
    """Fig. 5: QP solve time per cycle (data + both stages), with its mean and maximum."""
    fig, ax = _figure()
    ax = ax[0, 0]
    t, tm = _col(trace, "t"), _col(trace, "timings_ns")
    if t is None or tm is None:
        _no_data(ax, "no cycles recorded")
        return _save(fig, path)
    qp = tm[:, 2:5].sum(axis=1) / 1000.0
    total = tm[:, 5] / 1000.0
    ax.plot(t, total, color="0.7", lw=0.7, label="whole controller cycle")
    ax.plot(t, qp, color="tab:blue", lw=0.9, label="QP (data + stage 1 + stage 2)")
    mean, peak = float(qp.mean()), float(qp.max())
    ax.axhline(mean, color="tab:green", ls="--", label=f"QP mean {mean:.0f} µs")
    ax.axhline(peak, color="tab:red", ls=":", label=f"QP max {peak:.0f} µs")
    _shade_pushes(ax, t, _col(trace, "push"))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("wall time (µs)")
    ax.set_ylim(bottom=0)
    ax.legend(loc="upper right", fontsize=8)
    _title(fig, summary, "QP solve time per control cycle (paper fig. 5)")
    return _save(fig, path)


def _draw_wall_top(ax: Any, wall: WallLine, label: bool) -> None:
    if wall.axis == "x":
        ax.axvline(wall.value, label="wall" if label else None, **_WALL_STYLE)
    elif wall.axis == "y":
        ax.axhline(wall.value, label="wall" if label else None, **_WALL_STYLE)


def plot_paths_top(trace: Trace, summary: dict[str, Any], path: Path, inp: PlotInputs) -> Path:
    """Figs. 6, 8: TCP and elbow paths seen from above (x–y), the walls, and their margins."""
    walls = walls_of(trace, inp.walls)
    fig, axes = _figure(1, 2, size=(11.0, 5.0), width_ratios=[1.15, 1.0])
    ax, axm = axes[0]
    tcp, elbow = _col(trace, "tcp_true"), _col(trace, "elbow_true")
    if tcp is None:
        _no_data(ax, "no cycles recorded")
    else:
        ax.plot(tcp[:, 0], tcp[:, 1], color="tab:blue", label="TCP")
        ax.plot(*tcp[0, :2], "o", color="tab:blue", ms=5)
        ax.plot(*tcp[-1, :2], "s", color="tab:blue", ms=5)
        if elbow is not None:
            ax.plot(elbow[:, 0], elbow[:, 1], color="tab:purple", label="elbow")
            ax.plot(*elbow[0, :2], "o", color="tab:purple", ms=5)
            ax.plot(*elbow[-1, :2], "s", color="tab:purple", ms=5)
        obj = _col(trace, "object_true")
        if obj is not None and np.any(obj):
            ax.plot(*obj[0, :2], "o", color="orange", ms=10, mec="k", label="target (start)")
        goal = _col(trace, "goal")
        if goal is not None and np.any(goal):
            g = goal[np.any(goal, axis=1)][-1]
            ax.plot(*g[:2], "x", color="k", ms=8, label="goal")
        for i, w in enumerate(walls):
            _draw_wall_top(ax, w, i == 0)
        hidden = sorted({f"{w.axis} {'>=' if w.sign > 0 else '<='} {w.value:g}" for w in walls
                         if w.axis == "z"})  # fmt: skip
        if hidden:
            ax.text(0.02, 0.02, "not visible from above: " + ", ".join(hidden),
                    transform=ax.transAxes, fontsize=8)  # fmt: skip
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.legend(loc="best", fontsize=8)
        ax.set_title("seen from above (o start, ■ end)", fontsize=9)
    t, wm = _col(trace, "t"), _col(trace, "wall_margin")
    if t is None or wm is None or wm.ndim != 2 or wm.shape[1] == 0:
        _no_data(axm, "no wall in this program")
    else:
        names = [w.name for w in walls] if len(walls) == wm.shape[1] else None
        for j in range(wm.shape[1]):
            label = names[j] if names else f"wall {j}"
            axm.plot(t, wm[:, j] * 1000.0, label=label)
        axm.axhline(0.0, **_WALL_STYLE)
        _shade_pushes(axm, t, _col(trace, "push"))
        axm.set_xlabel("time (s)")
        axm.set_ylabel("signed distance to the wall (mm)")
        axm.legend(loc="best", fontsize=8)
        axm.set_title(f"wall margins (min {length(float(wm.min()))})", fontsize=9)
    _title(fig, summary, "TCP and elbow paths and the walls (paper figs. 6, 8)")
    return _save(fig, path)


def plot_feature(trace: Trace, summary: dict[str, Any], path: Path, inp: PlotInputs) -> Path:
    """Figs. 7, 9: the target's true pixel position against the image borders over time."""
    fig, axes = _figure(2, 1, size=(8.0, 5.5), sharex=True)
    t, ft = _col(trace, "t"), _col(trace, "feature_true")
    if t is None or ft is None or not np.isfinite(ft).any():
        _no_data(axes[0, 0], "no projected target in this run")
        _no_data(axes[1, 0], "(no `keep_visible`, or no target object)")
        return _save(fig, path)
    size = inp.image_size
    push = _col(trace, "push")
    on = _col(trace, "visibility_on")
    on = on.astype(bool) if on is not None and len(on) == len(t) else None
    for i, (ax, name) in enumerate(zip(axes[:, 0], ("u (column)", "v (row)"), strict=True)):
        ax.plot(t, ft[:, i], color="tab:blue", label="true projection")
        if size is not None:
            border = size[i] - 1
            ax.axhline(0.0, color="k", lw=1.5, label="image border")
            ax.axhline(border, color="k", lw=1.5)
            ax.axhspan(-1e4, 0.0, color="0.85", lw=0)
            ax.axhspan(border, 1e4, color="0.85", lw=0)
            if inp.margin_px:
                m = inp.margin_px
                ax.axhline(m, color="tab:green", ls="--", lw=1, label=f"margin {m:g} px")
                ax.axhline(border - m, color="tab:green", ls="--", lw=1)
            # a projection far outside (or behind the lens) would squash the image range
            lo = max(min(-0.1 * border, np.nanmin(ft[:, i]) - 10), -border)
            hi = min(max(1.1 * border, np.nanmax(ft[:, i]) + 10), 2 * border)
            ax.set_ylim(lo, hi)
        _shade_pushes(ax, t, push)
        if on is not None and on.any() and not on.all():
            for j, (start, width) in enumerate(_runs(t, ~on)):
                ax.axvspan(start, start + width, color="0.6", alpha=0.25, lw=0, hatch="//",
                           label="keep_visible not in force" if j == 0 else None)  # fmt: skip
        ax.set_ylabel(f"{name} (px)")
        if i == 1:  # image rows grow downwards
            ax.invert_yaxis()
    fm = _col(trace, "feature_margin")
    if fm is not None:
        out = ~(fm >= 0.0) & (on if on is not None and on.any() else True)
        if out.any():
            for i in range(2):
                axes[i, 0].plot(t[out], ft[out, i], ".", color="tab:red", ms=3,
                                label="target outside the image")  # fmt: skip
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[1, 0].set_xlabel("time (s)")
    outside = summary.get("frames_target_outside")
    note = f" — {outside} cycles outside" if outside is not None else ""
    _title(fig, summary, f"target pixel position against the image borders (figs. 7, 9){note}")
    return _save(fig, path)


def plot_replan(trace: Trace, summary: dict[str, Any], path: Path, inp: PlotInputs) -> Path:
    """Fig. 10: executed TCP path with the re-planned trajectories drawn every N cycles."""
    fig, axes = _figure(1, 2, size=(11.0, 5.0))
    tcp, t = _col(trace, "tcp_true"), _col(trace, "t")
    if tcp is None or t is None:
        for ax in axes[0]:
            _no_data(ax, "no cycles recorded")
        return _save(fig, path)
    previews = inp.previews
    cmap = _cmap("viridis")
    span = max(float(t[-1] - t[0]), 1e-9)
    goal = _col(trace, "goal")
    for ax, (a, b), (la, lb) in zip(axes[0], ((0, 1), (0, 2)), (("x", "y"), ("x", "z")),
                                    strict=True):  # fmt: skip
        for i, p in enumerate(previews):
            colour = cmap((p.t0 - t[0]) / span)
            ax.plot(p.xyz[:, a], p.xyz[:, b], color=colour, lw=1.0, zorder=3,
                    label="re-planned trajectory" if i == 0 else None)  # fmt: skip
            ax.plot(p.xyz[0, a], p.xyz[0, b], ".", color=colour, ms=5, zorder=3)
        ax.plot(tcp[:, a], tcp[:, b], color="0.35", lw=2.5, label="executed TCP path")
        if goal is not None and np.any(goal):
            g = goal[np.any(goal, axis=1)]
            ax.plot(g[:, a], g[:, b], "x", color="tab:red", ms=5, label="goal")
        if (la, lb) == ("x", "y"):
            for i, w in enumerate(walls_of(trace, inp.walls)):
                _draw_wall_top(ax, w, i == 0)
        else:
            for w in walls_of(trace, inp.walls):
                if w.axis == "x":
                    ax.axvline(w.value, **_WALL_STYLE)
                elif w.axis == "z":
                    ax.axhline(w.value, **_WALL_STYLE)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(f"{la} (m)")
        ax.set_ylabel(f"{lb} (m)")
        ax.set_title("from above" if lb == "y" else "from the side", fontsize=9)
    axes[0, 0].legend(loc="best", fontsize=8)
    if previews:
        from matplotlib.cm import ScalarMappable
        from matplotlib.colors import Normalize

        sm = ScalarMappable(norm=Normalize(t[0], t[-1]), cmap=cmap)
        fig.colorbar(sm, ax=axes[0, 1], label="time the plan was made (s)", shrink=0.8)
        every = previews[1].k - previews[0].k if len(previews) > 1 else 0
        what = f"re-planned trajectory every {every} cycles" if every else "re-planned trajectory"
    else:
        what = "no plans to draw (no goal in this run)"
    _title(fig, summary, f"executed TCP path and the {what} (paper fig. 10)")
    return _save(fig, path)


def plot_joints(trace: Trace, summary: dict[str, Any], path: Path, inp: PlotInputs) -> Path:
    """Joint positions, velocities and torques as a share of their limits (±1 = the limit)."""
    fig, axes = _figure(3, 1, size=(9.0, 8.0), sharex=True)
    t = _col(trace, "t")
    cols = [_col(trace, c) for c in ("q", "dq", "tau")]
    if t is None or any(c is None for c in cols):
        _no_data(axes[0, 0], "no cycles recorded")
        return _save(fig, path)
    q, dq, tau = cols
    lim = inp.limits
    names = _joint_names(trace, inp, q.shape[1])
    if lim is not None and len(lim.q_min) == q.shape[1]:
        finite = np.isfinite(lim.q_min) & np.isfinite(lim.q_max)
        # a continuous joint (no range) is drawn as a share of +-pi about zero
        lo, hi = np.where(finite, lim.q_min, -np.pi), np.where(finite, lim.q_max, np.pi)
        half = np.maximum((hi - lo) / 2.0, 1e-9)
        mid = (hi + lo) / 2.0
        data = [
            ((q - mid) / half, "position\n(share of range)"),
            (dq / lim.dq_max, "velocity\n(share of q̇_max)"),
            (tau / lim.tau_max, "torque\n(share of τ_max)"),
        ]
        bounded = True
    else:
        data = [(q, "position (rad)"), (dq, "velocity (rad/s)"), (tau, "torque (N m)")]
        bounded = False
    push = _col(trace, "push")
    for ax, (values, label) in zip(axes[:, 0], data, strict=True):
        for j in range(values.shape[1]):
            colour = JOINT_COLOURS[j % len(JOINT_COLOURS)]
            ax.plot(t, values[:, j], lw=0.9, color=colour, label=names[j])
        if bounded:
            ax.axhline(1.0, color=LIMIT_COLOUR, lw=1.2, ls="--", label="limit")
            ax.axhline(-1.0, color=LIMIT_COLOUR, lw=1.2, ls="--")
            ax.set_ylim(-1.15, 1.15)
        _shade_pushes(ax, t, push)
        ax.set_ylabel(label)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(8, len(labels)), fontsize=8)
    axes[2, 0].set_xlabel("time (s)")
    jv, tv = summary.get("joint_limit_violations"), summary.get("torque_limit_violations")
    note = f" — violations: joints {jv}, torques {tv}" if jv is not None else ""
    _title(fig, summary, f"joints against their limits{note}")
    return _save(fig, path)


def plot_force(trace: Trace, summary: dict[str, Any], path: Path, inp: PlotInputs) -> Path:
    """Estimated (momentum observer) vs applied (scenario) external force on the hand."""
    fig, axes = _figure(2, 1, size=(8.0, 5.5), sharex=True)
    t, push, est = _col(trace, "t"), _col(trace, "push"), _col(trace, "force_est")
    if t is None or push is None or est is None:
        _no_data(axes[0, 0], "no cycles recorded")
        return _save(fig, path)
    ax = axes[0, 0]
    for i, (axis, colour) in enumerate(zip("xyz", ("tab:red", "tab:green", "tab:blue"),
                                           strict=True)):  # fmt: skip
        ax.plot(t, push[:, i], color=colour, lw=1.4, label=f"applied {axis}")
        ax.plot(t, est[:, i], color=colour, lw=0.9, ls="--", label=f"estimated {axis}")
    ax.set_ylabel("force (N)")
    ax.legend(loc="best", ncol=3, fontsize=7)
    ax = axes[1, 0]
    ax.plot(t, np.linalg.norm(push, axis=1), color="k", lw=1.4, label="|applied|")
    ax.plot(t, np.linalg.norm(est, axis=1), color="tab:orange", lw=1.0, label="|estimated|")
    if inp.force_deadband_N:
        ax.axhline(inp.force_deadband_N, color="0.5", ls=":",
                   label=f"push deadband {inp.force_deadband_N:g} N")  # fmt: skip
    ax.set_ylabel("|force| (N)")
    ax.set_xlabel("time (s)")
    ax.legend(loc="best", fontsize=8)
    _title(fig, summary, "estimated vs applied external force")
    return _save(fig, path)


def plot_constraints(trace: Trace, summary: dict[str, Any], path: Path, _: PlotInputs) -> Path:
    """Which constraint blocks were active (or relaxed) when, and the QP's status."""
    t, active = _col(trace, "t"), _col(trace, "active")
    names, starts, stops = (_col(trace, c) for c in ("row_names", "row_start", "row_stop"))
    fig, axes = _figure(2, 1, size=(9.0, 5.0), sharex=True, height_ratios=[4, 1])
    if t is None or active is None or names is None or starts is None or stops is None:
        _no_data(axes[0, 0], "no constraint rows recorded")
        return _save(fig, path)
    ax = axes[0, 0]
    slack = _col(trace, "slack")
    labels = [str(n) for n in names.tolist()]
    for i, (a, b) in enumerate(zip(starts.tolist(), stops.tolist(), strict=True)):
        if b <= a:
            continue
        ax.broken_barh(_runs(t, active[:, a:b].any(axis=1)), (i - 0.35, 0.7), color="tab:blue")
        if slack is not None:
            relaxed = slack[:, a:b].max(axis=1) > 1e-9
            # at least 1/300 of the run wide, so a single relaxed cycle stays visible
            runs = [(x, max(w, (t[-1] - t[0]) / 300)) for x, w in _runs(t, relaxed)]
            ax.broken_barh(runs, (i - 0.35, 0.7), color="tab:red")
    ax.set_yticks(range(len(labels)), labels, fontsize=8)
    ax.set_ylim(-0.6, len(labels) - 0.4)
    from matplotlib.patches import Patch

    handles = [
        Patch(color="tab:blue", label="a row at its bound"),
        Patch(color="tab:red", label="relaxed (slack > 0)"),
    ]
    ax.legend(handles=handles, loc="upper right", fontsize=8)
    status = _col(trace, "status")
    ax2 = axes[1, 0]
    if status is not None:
        ax2.step(t, status, where="mid", color="k", lw=1)
    ax2.set_yticks(range(3), STATUS_NAMES, fontsize=8)
    ax2.set_ylim(-0.3, 2.3)
    ax2.set_xlabel("time (s)")
    _shade_pushes(ax2, t, _col(trace, "push"))
    _title(fig, summary, "active constraints and QP status per cycle")
    return _save(fig, path)


def _joint_names(trace: Trace, inp: PlotInputs, n: int) -> list[str]:
    names = _col(trace, "joint_names")
    if names is not None and len(names) == n:
        return [str(s) for s in names.tolist()]
    if len(inp.joint_names) == n:
        return list(inp.joint_names)
    return [f"joint {j + 1}" for j in range(n)]


def _cmap(name: str) -> Any:
    from matplotlib import colormaps

    return colormaps[name]


#: File name -> figure function, in the order they are written.
FIGURES: dict[str, Callable[[Trace, dict[str, Any], Path, PlotInputs], Path]] = {
    "qp_time.png": plot_qp_time,
    "paths_top.png": plot_paths_top,
    "feature_px.png": plot_feature,
    "replan.png": plot_replan,
    "joints.png": plot_joints,
    "force.png": plot_force,
    "constraints.png": plot_constraints,
}


def write_plots(
    trace: Trace,
    summary: Any,
    out_dir: Path,
    inputs: PlotInputs | None = None,
) -> list[Path]:
    """Write every figure of a run into ``out_dir/plots/`` (created).

    Args:
        trace: Columns of the run (``load_trace`` or ``{name: Trace[name]}``); the trace's
            meta arrays (``row_names``, ``wall_names``, ``joint_names``...) are used if present.
        summary: The run's :class:`~reactive_dsl.runtime.summary.Summary` (or its dict), for
            titles; None is fine.
        out_dir: The run's output folder.
        inputs: Robot limits, walls, image size, re-planned previews (default: what the trace
            alone tells).

    Returns:
        The written PNG files.
    """
    inp = inputs or PlotInputs()
    s = _summary_dict(summary)
    plots = Path(out_dir) / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    return [fn(trace, s, plots / name, inp) for name, fn in FIGURES.items()]
