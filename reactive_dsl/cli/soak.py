"""``rtask soak N``: N randomized lint-clean episodes; exit 0 only when nothing unsafe happened."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table
from rich.text import Text

from reactive_dsl.cli.common import (
    EXIT_FAILED,
    EXIT_OK,
    ErrorsOpt,
    ForceOpt,
    Perception,
    SeedOpt,
    WorkersOpt,
    fail,
    stderr,
    stdout,
)
from reactive_dsl.cli.preflight import commit_or_exit, errors_or_exit, prepare_out, writing_into


def lint_clean(text: str) -> bool:
    """The program checks and lints without a finding against the bundled robot and scene."""
    from reactive_dsl.language import check
    from reactive_dsl.lint import lint
    from reactive_dsl.robot.facts import scene_facts

    program, diagnostics = check(text)
    return program is not None and not diagnostics and not lint(program, scene_facts())


def soak_cmd(
    n: Annotated[int, typer.Argument(help="Number of episodes.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Write soak.json here.")],
    seed: SeedOpt = 0,
    workers: WorkersOpt = None,
    perception: Annotated[
        Perception, typer.Option("--perception", help="`truth` (fast) or `camera` (rendered).")
    ] = Perception.truth,
    errors: ErrorsOpt = "within",
    no_ray: Annotated[
        bool, typer.Option("--no-ray", help="Run the episodes here, one after the other.")
    ] = False,
    force: ForceOpt = False,
) -> None:
    """Run N random lint-clean episodes (every action, random starts, walls, pushes up to
    80 N on any link, the world's errors) and write OUT/soak.json.

    Exit 0 when no episode that reported success violated a hard limit, no command was
    non-finite and no episode hit an internal error; 1 otherwise.

    Example: `rtask soak 1000 --seed 0 --out soak1`.
    """
    from reactive_dsl.jsonio import dumps, write_json
    from reactive_dsl.runtime.episode import run_many
    from reactive_dsl.runtime.soak import random_episodes, soak_metrics, soak_passed

    if n < 1:
        raise fail("N must be at least 1")
    if workers is not None and workers < 1:
        raise fail("--workers must be at least 1")
    errors_or_exit(None if errors == "none" else errors)
    staged = prepare_out(out, force)
    with writing_into(staged):
        t0 = time.perf_counter()
        model = None if errors == "none" else errors
        configs = random_episodes(n, seed, lint_clean, perception.value, model)
        done = {"n": 0}
        keys = ("outcome", "success", "fault", "wall_min_margin_m", "joint_limit_violations",
                "torque_limit_violations", "qp_infeasible_cycles", "max_push_N")  # fmt: skip
        # one line per episode as it finishes: a soak stopped early keeps what it ran
        with (
            (staged.staging / "episodes.jsonl").open("w", encoding="utf-8") as rows,
            stderr.status(f"soak: 0/{n} episodes") as status,
        ):

            def on_result(r) -> None:
                done["n"] += 1
                status.update(f"soak: {done['n']}/{n} episodes")
                s = r.summary or {}
                row = {"episode": r.config.program_name, "program": r.config.program,
                       "seed": r.config.seed, "scenario": r.config.scenario,
                       "q0": r.config.options.get("q0"), "error": r.error,
                       **{k: s.get(k) for k in keys}}  # fmt: skip
                rows.write(dumps(row) + "\n")
                rows.flush()

            results = run_many(configs, workers=workers, use_ray=not no_ray, on_result=on_result)
        metrics = soak_metrics(results)
        metrics.update(
            {"seed": seed, "perception": perception.value, "error_model": errors,
             "wall_time_s": round(time.perf_counter() - t0, 1)}
        )  # fmt: skip
        write_json(staged.staging / "soak.json", metrics)
    commit_or_exit(staged)
    stdout.print(soak_table(metrics))
    stdout.print(Text(f"wrote {out / 'soak.json'} and {out / 'episodes.jsonl'}"))
    raise typer.Exit(EXIT_OK if soak_passed(metrics) else EXIT_FAILED)


def soak_table(m: dict) -> Table:
    """The soak's figures as a two-column table."""
    t = Table(title=f"rtask soak: {m['episodes']} episodes", show_header=False,
              title_justify="left")  # fmt: skip
    t.add_column("key", style="bold")
    t.add_column("value")
    ok = "green" if m["hard_violations"] == 0 else "red"
    t.add_row("hard violations (successes)", Text(str(m["hard_violations"]), style=ok))
    t.add_row("NaN commands", str(m["nan_commands"]))
    t.add_row("tracebacks", str(m["tracebacks"]))
    t.add_row("QP infeasible cycles", str(m["infeasible_cycles"]))
    t.add_row("outcomes", ", ".join(f"{k} {v}" for k, v in m["outcomes"].items()))
    if m["faults"]:
        t.add_row("faults", ", ".join(f"{k} {v}" for k, v in m["faults"].items()))
    t.add_row("wall time", f"{m['wall_time_s']:.0f} s")
    return t
