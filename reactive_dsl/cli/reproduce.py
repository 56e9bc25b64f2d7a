"""``rtask reproduce``: the paper's case study, robust and not, under a push."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table
from rich.text import Text

from reactive_dsl.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_OK,
    ErrorScaleOpt,
    ErrorsOpt,
    ForceOpt,
    IgnoreLintOpt,
    Perception,
    SeedOpt,
    Source,
    WorkersOpt,
    fail,
    read_source,
    stderr,
    stdout,
)
from reactive_dsl.cli.preflight import (
    EXIT_INTERRUPTED,
    commit_or_exit,
    prepare_out,
    run_inputs_or_exit,
    write_files,
    writing_into,
)
from reactive_dsl.display import length
from reactive_dsl.errors import ReactiveDSLError

#: The paper's case study (programs/case_study.task), built in so `rtask reproduce` runs from
#: an installed wheel too.
CASE_STUDY_PROGRAM = (
    "reach orange keep_visible 0 px wall y >= 0.2 m for tcp, elbow compliant robust\n"
)


def reproduce_cmd(
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Write both runs here (robust/ and non_robust/)."),
    ] = None,
    file: Annotated[
        str | None, typer.Option("--program", help="Another program (default: the case study).")
    ] = None,
    scenario: Annotated[str, typer.Option("--scenario", help="Disturbance scenario.")] = "push",
    perception: Annotated[
        Perception, typer.Option("--perception", help="`camera` or `truth`.")
    ] = Perception.camera,
    duration: Annotated[
        float | None, typer.Option("--duration", help="Simulated seconds per run.")
    ] = None,
    seed: SeedOpt = 0,
    no_video: Annotated[bool, typer.Option("--no-video", help="Do not render videos.")] = False,
    errors: ErrorsOpt = None,
    error_scale: ErrorScaleOpt = 1.0,
    calibration: Annotated[
        Path | None,
        typer.Option("--calibration", help="A `rtask calibrate` file: its boxes for `robust`."),
    ] = None,
    workers: WorkersOpt = None,
    episodes: Annotated[
        int | None,
        typer.Option(
            "--episodes",
            help="Run N randomized episodes (push size, direction, timing drawn from --seed; "
            "the same draws robust and not) and write OUT/stats.json and OUT/stats.png.",
        ),
    ] = None,
    force: ForceOpt = False,
    ignore_lint: IgnoreLintOpt = False,
) -> None:
    """The paper's case study twice, robust and not, under a push: a side-by-side table.

    Exit 0 when the robust run keeps the target in the image and the walls hold, 1 otherwise.

    Example: `rtask reproduce --out repro` (writes repro/robust/ and repro/non_robust/).
    """
    from reactive_dsl.runtime.run import RunConfig, run_program

    src = Source("case_study.task", CASE_STUDY_PROGRAM) if file is None else read_source(file)
    program, _ = run_inputs_or_exit(
        src, ignore_lint=ignore_lint, duration=duration, scenario=scenario, errors=errors,
        error_scale=error_scale,
    )  # fmt: skip
    if episodes is not None:
        if episodes < 1:
            raise fail("--episodes must be at least 1")
        if out is None:
            raise fail("--episodes needs --out DIR")
    staged = prepare_out(out, force) if out is not None else None
    if episodes is not None:
        cfg = RunConfig(
            perception=perception.value, duration=duration, errors=errors,
            error_scale=error_scale, calibration=None if calibration is None else str(calibration),
        )  # fmt: skip
        with writing_into(staged):
            code = _episodes(
                program, src.name, cfg, episodes, seed, staged.staging, workers, staged.final
            )
        if code == EXIT_BAD_INPUT:
            staged.discard()
        else:
            commit_or_exit(staged)
        raise typer.Exit(code)
    runs = {}
    with writing_into(staged):
        try:
            for label, robust in (("robust", True), ("non_robust", False)):
                cfg = RunConfig(
                    scenario=scenario, robust=robust, seed=seed, duration=duration,
                    perception=perception.value, errors=errors, error_scale=error_scale,
                    calibration=None if calibration is None else str(calibration),
                )  # fmt: skip
                what = "robust" if robust else "not robust"
                with stderr.status(f"running {src.name} ({what}, scenario {scenario})..."):
                    result = run_program(program, cfg)
                runs[label] = result
                if staged is not None:
                    folder = staged.staging / label
                    write_files(program, cfg, result, folder, not no_video, staged.final / label)
                if result.summary.interrupted:
                    break
        except ReactiveDSLError as e:
            raise fail(str(e)) from None
    if staged is not None:
        commit_or_exit(staged)
    if any(r.summary.interrupted for r in runs.values()):
        stderr.print(Text("interrupted: the summaries cover what ran", style="yellow"))
        raise typer.Exit(EXIT_INTERRUPTED)
    stdout.print(comparison_table(runs["robust"].summary, runs["non_robust"].summary, scenario))
    r = runs["robust"].summary
    held = r.frames_target_outside == 0 and (
        r.wall_min_margin_m is None or r.wall_min_margin_m >= -0.001
    )
    raise typer.Exit(EXIT_OK if held else EXIT_FAILED)


def _episodes(
    program, src_name: str, cfg, n: int, seed: int, out: Path, workers, shown: Path | None = None
) -> int:
    """``--episodes``: the statistic over ``n`` randomized episodes; the exit code."""
    from reactive_dsl.jsonio import dumps, write_json
    from reactive_dsl.report.stats_plot import plot_episode_stats
    from reactive_dsl.runtime.episodes import aggregate, draw_episodes, run_episodes
    from reactive_dsl.sim.errors import ErrorModel, load_errors

    draws = draw_episodes(n, seed)
    try:
        with stderr.status(f"running {n} episodes of {src_name}, robust and not...") as st:

            def progress(done: int, total: int) -> None:
                st.update(f"running {src_name}: {done}/{total} episodes, robust and not...")

            options = {"errors": cfg.errors, "error_scale": cfg.error_scale,
                       "calibration": cfg.calibration}  # fmt: skip
            runs = run_episodes(program.source, src_name, draws, cfg.perception, cfg.duration,
                                options, workers=workers, progress=progress)  # fmt: skip
    except ReactiveDSLError as e:
        stderr.print(Text(f"error: {e}", style="bold red"))
        return EXIT_BAD_INPUT
    spec = load_errors(cfg.errors) if cfg.errors is not None else None
    if spec is not None:
        spec = spec.scaled(cfg.error_scale)
    fields = type(spec).model_fields if spec is not None else {}
    magnitudes = {k: v for k, v in ErrorModel(spec, seed, 1).in_force().items()
                  if k in fields} if spec is not None else {}  # fmt: skip
    stats = {
        "program": program.source.strip(),
        "seed": seed,
        "perception": cfg.perception,
        "errors": {"source": cfg.errors or "none", "scale": cfg.error_scale, **magnitudes},
        "calibration": cfg.calibration,
        "robust_boxes": robust_boxes(program, cfg),
        "robust": aggregate(runs["robust"]),
        "non_robust": aggregate(runs["non_robust"]),
    }
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "stats.json", stats)
    (out / "episodes").mkdir(exist_ok=True)
    for d in draws:  # each episode's push, to rerun one alone with `rtask run --scenario`
        (out / "episodes" / f"episode-{d.index:04d}.toml").write_text(d.scenario_toml("hand"))
    with (out / "episodes.jsonl").open("w") as f:
        for label in ("robust", "non_robust"):
            for r in runs[label]:
                f.write(dumps({"controller": label, **r}) + "\n")
    plot_episode_stats(stats, runs, out / "stats.png")
    stdout.print(stats_table(stats))
    d = out if shown is None else shown  # the folder `out` is renamed to
    stdout.print(Text(f"wrote {d / 'stats.json'}, {d / 'episodes.jsonl'}, {d / 'stats.png'}"))
    r = stats["robust"]
    return EXIT_OK if r["runs_target_outside"] == 0 and r["runs_wall_crossed"] == 0 else EXIT_FAILED


def robust_boxes(program, cfg) -> dict:
    """The error boxes the robust controller was compiled with (section 5), for the record."""
    from dataclasses import asdict

    from reactive_dsl.compile import compile_program
    from reactive_dsl.robot import Robot
    from reactive_dsl.runtime.run import compile_options

    opts = compile_options(cfg)
    record = {**asdict(opts), "robust": True, "jit": "off"}
    tc = compile_program(program, Robot.bundled(), type(opts)(**record))
    return asdict(tc.errors)


def stats_table(stats: dict) -> Table:
    """The ``--episodes`` statistic, robust against not."""
    e = stats["errors"]
    t = Table(
        title=f"{stats['robust']['episodes']} episodes, errors `{e['source']}` x{e['scale']:g}",
        title_justify="left",
    )
    t.add_column("", style="bold")
    t.add_column("robust")
    t.add_column("not robust")
    r, n = stats["robust"], stats["non_robust"]

    def rate(s: dict) -> str:
        lo, hi = s["success_ci95"]
        return f"{s['success_rate'] * 100:.1f} % [{lo * 100:.1f}, {hi * 100:.1f}]"

    def mm(v: float | None) -> str:
        return length(v, digits=2)

    rows = [("success (Wilson 95 %)", rate(r), rate(n))]
    for key, label in (("runs_target_outside", "runs with the target outside"),
                       ("cycles_target_outside", "cycles with the target outside"),
                       ("runs_wall_crossed", "runs crossing a wall > 1 mm"),
                       ("runs_wall_relaxed", "runs with a wall row relaxed"),
                       ("runs_joint_violation", "runs beyond a joint limit"),
                       ("runs_torque_saturated", "runs with a servo saturated"),
                       ("runs_scene_contact", "runs touching the table/floor"),
                       ("runs_object_contact", "runs touching an object"),
                       ("qp_relaxed_cycles", "QP relaxed cycles")):  # fmt: skip
        rows.append((label, str(r[key]), str(n[key])))
    rows.append(("worst wall margin", mm(r["worst_wall_margin_m"]), mm(n["worst_wall_margin_m"])))
    for row in rows:
        t.add_row(*row)
    return t


def comparison_table(robust, nominal, scenario: str) -> Table:
    """The robust and the nominal run side by side, with the paper's figures."""
    t = Table(title=f"case study under `{scenario}`", title_justify="left")
    t.add_column("", style="bold")
    t.add_column("robust")
    t.add_column("not robust")
    t.add_column("paper (section 6)")

    def mm(v: float | None) -> str:
        return length(v)

    def px(v: float | None) -> str:
        return "-" if v is None else f"{v:.1f} px"

    rows = [
        ("outcome", robust.outcome, nominal.outcome, "robust: reached; not: object lost"),
        ("cycles target outside image", str(robust.frames_target_outside),
         str(nominal.frames_target_outside), "robust: 0; not: > 0"),
        ("smallest visibility margin", px(robust.visibility_min_margin_px),
         px(nominal.visibility_min_margin_px), ""),
        ("smallest wall margin", mm(robust.wall_min_margin_m), mm(nominal.wall_min_margin_m),
         "walls hold in both"),
        ("final position error", mm(robust.final_position_error_m),
         mm(nominal.final_position_error_m), ""),
        ("largest push", f"{robust.max_push_N:.0f} N", f"{nominal.max_push_N:.0f} N",
         "a human push"),
        ("QP time mean / max", f"{robust.qp_us.mean:.0f} / {robust.qp_us.max:.0f} µs",
         f"{nominal.qp_us.mean:.0f} / {nominal.qp_us.max:.0f} µs", "360 / < 700 µs"),
        ("cycle time p50 / max", f"{robust.cycle_us.p50:.0f} / {robust.cycle_us.max:.0f} µs",
         f"{nominal.cycle_us.p50:.0f} / {nominal.cycle_us.max:.0f} µs", "-"),
        ("QP infeasible cycles", str(robust.qp_infeasible_cycles),
         str(nominal.qp_infeasible_cycles), ""),
    ]  # fmt: skip
    for row in rows:
        t.add_row(*row)
    return t
