"""``rtask bench``: the controller's per-cycle cost, with mink beside it."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table
from rich.text import Text

from reactive_dsl.cli.common import EXIT_OK, stderr, stdout
from reactive_dsl.jsonio import write_json

#: What `rtask bench` says without mink (the `bench` extra).
MINK_MISSING = (
    "mink is not installed; the comparison with it needs the bench extra: "
    "pip install 'reactive-dsl[bench]'"
)


def bench_cmd(
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Write the figures as JSON here.")
    ] = None,
    quick: Annotated[bool, typer.Option("--quick", help="Fewer cycles (a smoke run).")] = False,
) -> None:
    """Time the controller step, its parts, mink beside it, scaling and real-time factors.

    Example: `rtask bench` (mink's row needs the bench extra: pip install 'reactive-dsl[bench]').
    """

    from reactive_dsl.bench import run_bench

    with stderr.status("benchmarking (seconds; the first run also compiles, ~30 s)..."):
        r = run_bench(quick=quick)
    t = Table(title=f"rtask bench ({r['cpu']}, Python {r['python']})", title_justify="left")
    t.add_column("measure", style="bold")
    t.add_column("p50 µs", justify="right")
    t.add_column("p99 µs", justify="right")
    t.add_column("max µs", justify="right")
    s = r["step_us"]
    t.add_row(f"Interpreter.step ({r['rows']} rows)", f"{s['p50']:.1f}", f"{s['p99']:.1f}",
              f"{s['max']:.1f}")  # fmt: skip
    for name, v in r["components_us"].items():
        t.add_row(f"  {name}", f"{v:.1f}", "", "")
    si = r["step_interleaved_us"]
    t.add_row("step, interleaved with mink", f"{si['p50']:.1f}", f"{si['p99']:.1f}",
              f"{si['max']:.1f}")  # fmt: skip
    if r["mink_us"] is not None:
        mk = r["mink_us"]
        t.add_row("mink (update + solve_ik)", f"{mk['p50']:.1f}", f"{mk['p99']:.1f}",
                  f"{mk['max']:.1f}")  # fmt: skip
        t.add_row("ratio ours / mink (p50)", f"{r['ratio_vs_mink']:.2f}", "", "")
    else:
        t.add_row("mink (update + solve_ik)", "-", "", "not installed")
    fw = r["machine_jitter_us"]
    t.add_row("fixed workload (machine jitter)", f"{fw['p50']:.1f}", f"{fw['p99']:.1f}",
              f"{fw['max']:.1f}")  # fmt: skip
    j = r["jit"]
    t.add_row(f"step compiled ({'yes' if j['compiled'] else 'no'}) / virtual machine",
              f"{j['p50']:.1f} / {j['vm_p50']:.1f}", "", "")  # fmt: skip
    for sc in r["scaling"]:
        t.add_row(f"step, {sc['walls']} walls ({sc['rows']} rows; QP {sc['qp_p50']:.1f})",
                  f"{sc['p50']:.1f}", "", "")  # fmt: skip
    for sc in r["scaling_dof"]:
        t.add_row(f"step, {sc['dof']}-joint chain ({sc['rows']} rows)", f"{sc['p50']:.1f}", "", "")
    for name, b in r["backends"].items():
        if "error" in b:
            t.add_row(f"backend {name}", "error", "", b["error"][:40])
        else:
            t.add_row(f"backend {name} (non-optimal {b['not_optimal_cycles']})",
                      f"{b['p50']:.1f}", "", "")  # fmt: skip
    rtf = f"{r['realtime_factor_truth']:.1f}x / {r['realtime_factor_camera']:.1f}x"
    t.add_row("real-time factor, truth / camera", rtf, "", "")
    t.add_row("bytes allocated per step", f"{r['alloc_bytes_per_step']:.0f}", "", "")
    stdout.print(t)
    if r["mink_us"] is None:
        stderr.print(Text(f"mink: not measured, {MINK_MISSING}", style="yellow"))
    if out is not None:
        write_json(out, r)
        stdout.print(Text(f"wrote {out}"))
    raise typer.Exit(EXIT_OK)
