"""``rtask explain``: the compiled problem as tables, and why the arm did what it did at a cycle.

Text and JSON come from the same dicts (:mod:`reactive_dsl.report.explain`).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Any

import typer
from rich import box
from rich.table import Table
from rich.text import Text

from reactive_dsl.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_OK,
    CameraOpt,
    ElbowOpt,
    OutputFormat,
    RobotOpt,
    TcpOpt,
    check_source,
    print_diagnostics,
    read_source,
    stderr,
    stdout,
)
from reactive_dsl.cli.preflight import lint_blocks, robot_or_exit
from reactive_dsl.display import length
from reactive_dsl.errors import ReactiveDSLError
from reactive_dsl.jsonio import dumps


def _say(*objects: Any) -> None:
    """Print wrapped at the terminal's width between words (the shared console soft-wraps,
    leaving long lines to the terminal, which splits words)."""
    stdout.print(*objects, soft_wrap=False)


def _fail(message: str) -> typer.Exit:
    stderr.print(Text(f"error: {message}", style="bold red"))
    return typer.Exit(EXIT_BAD_INPUT)


def _params(params: dict[str, Any]) -> str:
    def fmt(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:g}"
        if isinstance(v, list):
            return ", ".join(fmt(x) for x in v)
        return str(v)

    return "\n".join(f"{k} = {fmt(v)}" for k, v in params.items())


def _where(span: dict[str, int] | None) -> str:
    from reactive_dsl.report.explain import where

    return where(span)


def _rows(rows: dict[str, Any] | None) -> str:
    if rows is None:
        return "cost"
    if "box" in rows:
        return f"box on u ({rows['box']})"
    if not rows.get("count"):
        return "-"
    first, last = rows["start"], rows["stop"] - 1
    return f"{first} (1)" if first == last else f"{first}–{last} ({rows['count']})"


def _table(title: str, *columns: tuple[str, bool]) -> Table:
    """A table that never hides characters: long cells wrap (``fold``), short ones never."""
    t = Table(title=title, title_justify="left", box=box.SIMPLE_HEAD, title_style="bold")
    for name, no_wrap in columns:
        t.add_column(name, no_wrap=no_wrap, overflow="fold")
    return t


def _add_row(table: Table, *cells: str | Text) -> None:
    """Cells as Text: names such as ``wall y>=0.2 [tcp]`` are not rich markup."""
    table.add_row(*(c if isinstance(c, Text) else Text(c) for c in cells))


def fit_between_words(table: Table, width: int) -> Table:
    """Fix the widths of ``table``'s wrapping columns so that it fits ``width`` characters
    and, where it can, every cell wraps between words (rich narrows the widest column first
    and folds whatever word no longer fits: ``position_margin_`` / ``rad`` at 80 columns).

    Each wrapping column keeps at least its longest word; the excess is taken from the
    columns with the most room above that, one character at a time.
    """
    cols = table.columns
    cells = [[c if isinstance(c, Text) else Text(str(c)) for c in col._cells] for col in cols]
    header = [len(str(col.header)) for col in cols]
    natural = [
        max([header[i]] + [len(line) for c in cells[i] for line in c.plain.split("\n")])
        for i in range(len(cols))
    ]
    words = [
        max(
            [1]
            + [len(w) for c in cells[i] for w in c.plain.split()]
            + [len(w) for w in str(cols[i].header).split()]
        )
        for i in range(len(cols))
    ]
    pad = sum(table._get_padding_width(i) for i in range(len(cols)))
    room = width - table._extra_width - pad
    widths = list(natural)
    wrapping = [i for i, col in enumerate(cols) if not col.no_wrap]
    while sum(widths) > room:
        slack = {i: widths[i] - words[i] for i in wrapping}
        i = max(slack, key=lambda k: slack[k], default=None)
        if i is None or slack[i] <= 0:
            break  # a word longer than the room: rich folds it
        widths[i] -= 1
    for i in wrapping:
        cols[i].width = widths[i]
    return table


def print_program(info: dict[str, Any]) -> None:
    """The compiled problem as rich tables."""
    qp = info["qp"]
    _say(Text(info["program"], style="bold"))
    _say(
        Text(
            f"{info['action']} {info['target']}; robust {'on' if info['robust'] else 'off'}; "
            f"QP: {qp['variables']} variables, {qp['rows']} rows + the joint box, "
            f"{qp['backend']}, Ts = {qp['Ts_s'] * 1000:g} ms"
        )
    )
    mods = _table("modifiers", ("modifier", True), ("span", True), ("DSL text", False),
                  ("compiles to", False))  # fmt: skip
    for m in info["modifiers"]:
        if m["kind"] in ("keep_visible", "wall", "speed", "accel"):  # shown as families below
            to = "\n".join(m["compiles_to"] + [m["effect"]])
        else:
            to = "\n".join([m["effect"], _params(m["parameters"])])
        if m["equation"]:
            to += f"\neq. {m['equation']}"
        _add_row(mods, m["kind"], _where(m["span"]), m["text"], to)
    if not info["modifiers"]:
        _add_row(mods, "(none)", "", "", "")
    _say(fit_between_words(mods, stdout.width))
    fams = _table("constraint families", ("family", False), ("span", True), ("QP rows", False),
                  ("kind", True), ("parameters (SI)", False))  # fmt: skip
    for f in info["families"]:
        name = Text(f["name"], style="bold")
        if f["text"]:
            name.append(f"\n`{f['text']}`", style="italic")
        if f["frames"]:
            name.append(f"\nframes: {', '.join(f['frames'])}")
        name.append(f"\neq. {f['equation']}")
        kind = "hard" if f["hard"] else "relaxable"
        _add_row(fams, name, _where(f["span"]), _rows(f["rows"]), kind, _params(f["parameters"]))
    _say(fit_between_words(fams, stdout.width))
    objs = _table("objectives", ("objective", False), ("span", True), ("parameters (SI)", False),
                  ("eq.", True))  # fmt: skip
    for o in info["objectives"]:
        name = Text(o["name"], style="bold")
        if o["frames"]:
            name.append(f"\nframes: {', '.join(o['frames'])}")
        _add_row(objs, name, _where(o["span"]), _params(o["parameters"]), o["equation"])
    _say(fit_between_words(objs, stdout.width))


def _vec(v: list[float | None] | None, scale: float = 1.0, unit: str = "") -> str:
    if v is None:
        return "-"
    parts = ["-" if x is None else f"{x * scale:.1f}" for x in v]
    return "(" + ", ".join(parts) + f"){unit}"


def print_cycle(info: dict[str, Any]) -> None:
    """One cycle of a run: state, rows, and what limited the motion."""
    status_style = {"optimal": "green", "relaxed": "yellow", "fallback": "red"}.get(
        info["status"], ""
    )
    head = Text(f"cycle {info['cycle']} of {info['cycles']} (t = {info['t_s']:.3f} s), ")
    head.append(f"phase {info['phase']}, QP ")
    head.append(info["status"], style=status_style)
    _say(head)
    facts = Table(show_header=False, box=None, pad_edge=False)
    facts.add_column(style="bold")
    facts.add_column()
    facts.add_row("TCP", _vec(info.get("tcp_m"), 1000, " mm"))
    facts.add_row("goal", _vec(info.get("goal_m"), 1000, " mm"))
    if "error_m" in info:
        facts.add_row("error", length(info["error_m"]))
    for name, margin in info.get("wall_margin_m", {}).items():
        facts.add_row(Text(name), "-" if margin is None else f"margin {length(margin)}")
    if info.get("feature_px") is not None and info["feature_px"][0] is not None:
        m = info.get("feature_margin_px")
        extra = f", {m:.1f} px from the border" if m is not None else ""
        facts.add_row("target pixel", _vec(info["feature_px"], 1, " px") + extra)
    facts.add_row("push applied", _vec(info.get("push_N"), 1, " N"))
    facts.add_row("force estimated", _vec(info.get("force_est_N"), 1, " N"))
    _say(fit_between_words(facts, stdout.width))
    rows = _table(f"QP rows at cycle {info['cycle']}", ("constraint", False), ("span", True),
                  ("rows", True), ("active (at a bound)", False), ("slack", True))  # fmt: skip
    for b in info["blocks"]:
        r = b["rows"]
        style = "bold" if b["active"] or b["relaxed"] else "dim"
        slack = f"{b['slack_max']:.3g}" if b["relaxed"] else "-"
        _add_row(
            rows,
            Text(b["name"], style=style), _where(b["span"]),
            _rows({"start": r["start"], "stop": r["stop"], "count": r["stop"] - r["start"]}),
            ", ".join(b["active"]) or "-", slack,
        )  # fmt: skip
    _say(fit_between_words(rows, stdout.width))
    box = info["joint_box_active"]
    if box:
        joints = ", ".join(f"{j['joint']} ({j['side']})" for j in box)
        _say(Text(f"joint invariant bounds (3) at a bound: {joints}"))
    limited = info["limited_by"]
    if limited:
        _say(Text("limited by the program:", style="bold"))
        for b in limited:
            what = []
            if b["active"]:
                what.append("at a bound: " + ", ".join(b["active"]))
            if b["relaxed"]:
                what.append(f"relaxed by {b['slack_max']:.3g}: " + ", ".join(b["relaxed"]))
            what = "; ".join(what)
            line = Text("  ")
            line.append(f"`{b['text']}`", style="bold")
            line.append(f" at {_where(b['span'])} ({b['name']}: {what})")
            _say(line)
    builtin = info["built_in_active"]
    if builtin:
        names = ", ".join(f"{b['name']} ({', '.join(b['active'] or b['relaxed'])})"
                          for b in builtin)  # fmt: skip
        _say(Text(f"built-in limits at a bound: {names}"))
    if not limited and not builtin and not box:
        _say(Text("no constraint was at a bound: the arm followed the plan"))


def explain_cmd(
    file: Annotated[str, typer.Argument(help="Program file; `-` reads standard input.")],
    fmt: Annotated[
        OutputFormat, typer.Option("--format", "-f", help="Tables as text, or one JSON object.")
    ] = OutputFormat.text,
    trace: Annotated[
        Path | None,
        typer.Option("--trace", help="A run's output folder (or its trace.npz), for --cycle."),
    ] = None,
    cycle: Annotated[
        int | None, typer.Option("--cycle", help="Control cycle of the trace to explain.")
    ] = None,
    robot: RobotOpt = None,
    tcp: TcpOpt = None,
    elbow: ElbowOpt = None,
    camera: CameraOpt = None,
) -> None:
    """Show the compiled QP problem, or why the arm did what it did at one cycle of a run.

    Example: `rtask explain example:case_study`, or after `rtask run my.task --out runs/a`:
    `rtask explain my.task --trace runs/a --cycle 400`.
    """
    from reactive_dsl.compile import CompileOptions, compile_program
    from reactive_dsl.report.explain import explain_cycle, explain_program, trace_matches
    from reactive_dsl.runtime.run import scene_support

    if (trace is None) != (cycle is None):
        raise _fail("--trace DIR and --cycle K go together")
    src = read_source(file)
    program, diagnostics = check_source(src)
    if program is None:
        print_diagnostics([(src, diagnostics)], OutputFormat.text)
        raise typer.Exit(EXIT_BAD_INPUT)
    data = None
    robust = None
    if trace is not None:
        from reactive_dsl.runtime.trace import load_trace

        path = trace / "trace.npz" if trace.is_dir() else trace
        try:
            data = load_trace(path)
        except (OSError, ValueError, KeyError) as e:
            raise _fail(f"cannot read the trace `{path}`: {e}") from None
        summary = path.parent / "summary.json"
        if summary.is_file():  # compile as the run did (`--no-robust` keeps the same rows)
            try:
                recorded = json.loads(summary.read_text(encoding="utf-8"))
                robust = bool(recorded.get("robust")) if isinstance(recorded, dict) else None
            except (OSError, ValueError):  # UnicodeDecodeError is a ValueError
                robust = None
    choice = robot_or_exit(robot, tcp, elbow, camera)
    lint_blocks(src, program, choice, ignore_lint=True)  # names the scene does not have
    try:
        # the rows a run in the robot's scene has (its table included, unless the trace's
        # run left it out)
        table = data is None or any(str(n).startswith("support") for n in data["row_names"])
        support = scene_support(choice) if table else None
        tc = compile_program(program, choice.robot, CompileOptions(robust=robust, support=support))
    except ReactiveDSLError as e:
        raise _fail(str(e)) from None
    if data is None:
        info = explain_program(program, tc)
        if fmt is OutputFormat.json:
            sys.stdout.write(dumps(info, indent=2, ensure_ascii=False) + "\n")
        else:
            print_program(info)
        raise typer.Exit(EXIT_OK)
    why = trace_matches(tc, data)
    if why is not None:
        raise _fail(f"the trace `{trace}` was not recorded with this program: {why}")
    try:
        info = explain_cycle(program, tc, data, int(cycle))
    except IndexError as e:
        raise _fail(str(e)) from None
    if fmt is OutputFormat.json:
        sys.stdout.write(dumps(info, indent=2, ensure_ascii=False) + "\n")
    else:
        print_cycle(info)
    raise typer.Exit(EXIT_OK)
