"""``rtask sweep``: one program over a grid of pushes, options and placeholders, many seeds.

Episodes run on Ray (:func:`~reactive_dsl.runtime.episode.run_many`): local Ray starts by
itself with this machine's cores; ``--address auto|HOST:PORT`` joins a cluster. Results are
written as they arrive to ``DIR/episodes.parquet``, aggregated into ``DIR/sweep.json`` and
drawn in ``DIR/figures/``. Rerunning into the same ``DIR`` skips the episodes it recorded.

Exit codes: 0 every episode ran (whatever its outcome); 1 some episodes could not run (their
``error`` column says why); 2 bad input; 130 interrupted (what finished is recorded).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table
from rich.text import Text

from reactive_dsl.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_OK,
    CameraOpt,
    ElbowOpt,
    ErrorsOpt,
    OutputFormat,
    Perception,
    RobotOpt,
    TcpOpt,
    WorkersOpt,
    check_source,
    choose,
    fail,
    print_diagnostics,
    read_source,
    stderr,
    stdout,
)
from reactive_dsl.display import length
from reactive_dsl.errors import ReactiveDSLError

EXIT_INTERRUPTED = 130


def sweep_cmd(
    file: Annotated[str, typer.Argument(help="Program file; `{name}` placeholders are axes.")],
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Write episodes.parquet, sweep.json, figures/.")
    ],
    grid: Annotated[
        list[str] | None,
        typer.Option(
            "--grid",
            help="An axis: name=start:stop:count (inclusive) or name=a,b,c. Axes: push_N, "
            "push_dir_deg, push_start_s, push_duration_s, push_body, run options, {name}.",
        ),
    ] = None,
    seeds: Annotated[int, typer.Option("--seeds", help="Seeds 0..N-1 per grid point.")] = 1,
    no_robust: Annotated[
        bool, typer.Option("--no-robust", help="Robust bounds off (default: on).")
    ] = False,
    both: Annotated[
        bool, typer.Option("--both", help="Every grid point robust and not robust.")
    ] = False,
    errors: ErrorsOpt = None,
    scenario: Annotated[
        str, typer.Option("--scenario", help="Base scenario; push axes edit its first push.")
    ] = "push",
    perception: Annotated[
        Perception, typer.Option("--perception", help="`camera` or `truth` (faster).")
    ] = Perception.camera,
    duration: Annotated[
        float | None, typer.Option("--duration", help="Simulated seconds per episode.")
    ] = None,
    robot: RobotOpt = None,
    tcp: TcpOpt = None,
    elbow: ElbowOpt = None,
    camera: CameraOpt = None,
    address: Annotated[
        str | None,
        typer.Option("--address", help="Join a Ray cluster: `auto` or HOST:PORT (default: local)."),
    ] = None,
    workers: WorkersOpt = None,
    no_ray: Annotated[
        bool, typer.Option("--no-ray", help="Run every episode in this process (debugging).")
    ] = False,
) -> None:
    """Run a program over a grid of conditions and seeds; aggregate success and margins.

    Example: `rtask sweep example:case_study --grid push_N=10:80:8 --seeds 20 --out sweep1`.
    """
    from reactive_dsl.runtime.episode import run_config_fields
    from reactive_dsl.runtime.sweep import SweepSpec, parse_axis, placeholders

    src = read_source(file)
    if not src.readable:
        print_diagnostics([(src, src.diagnostics)], OutputFormat.text)
        raise typer.Exit(EXIT_BAD_INPUT)
    if not placeholders(src.text):
        program, diagnostics = check_source(src)
        if program is None:
            print_diagnostics([(src, diagnostics)], OutputFormat.text)
            raise typer.Exit(EXIT_BAD_INPUT)
    if no_robust and both:
        raise fail("--no-robust and --both exclude each other")
    if duration is not None and not duration > 0:
        raise fail("--duration must be positive")
    if workers is not None and workers < 1:
        raise fail("--workers must be at least 1")
    if out.exists() and not out.is_dir():
        raise fail(f"--out {out}: not a directory")
    options: dict[str, Any] = {}
    if errors is not None:
        if "errors" not in run_config_fields():
            raise fail("--errors: this version of rtask has no error model")
        options["errors"] = errors
    try:
        choice = choose(robot, tcp, elbow, camera)
        axes = [parse_axis(g) for g in grid or []]
        base: dict[str, Any] = {"perception": perception.value, "duration": duration}
        if not choice.bundled:
            base["robot"] = str(choice.path.resolve())
            base["frames"] = {k: v for k, v in (("tcp", tcp), ("elbow", elbow),
                                                ("camera", camera)) if v}  # fmt: skip
        if options:
            base["options"] = options
        spec = SweepSpec(
            program=src.text,
            program_name=src.name,
            axes=axes,
            seeds=list(range(seeds)),
            robust=[True, False] if both else [not no_robust],
            scenario=_scenario_dict(scenario),
            base=base,
        )
        episodes = spec.episodes()
        _check_points(spec, episodes, choice)
    except ReactiveDSLError as e:
        raise fail(str(e)) from None
    except ValueError as e:  # an episode config pydantic refused
        raise fail(f"invalid sweep: {e}") from None
    code = _run(spec, episodes, out, workers, address, not no_ray)
    raise typer.Exit(code)


def _scenario_dict(name: str) -> dict[str, Any]:
    from reactive_dsl.sim import load_scenario

    return load_scenario(name).model_dump(mode="json")


def _check_points(spec: Any, episodes: list, choice: Any) -> None:
    """Every grid point's program checks and its pushes act on bodies the scene has."""
    from reactive_dsl.errors import ProgramError, ScenarioError
    from reactive_dsl.language import check
    from reactive_dsl.sim import Scenario, Sim

    texts = {cfg.program: i for i, cfg in episodes}
    for text, i in texts.items():
        program, diagnostics = check(text, spec.program_name)
        if program is None:
            shown = "\n".join(d.render(text, spec.program_name) for d in diagnostics)
            raise ProgramError(f"at grid point {spec.points()[i]}:\n{shown}")
    # the plant the episodes simulate (a user's file: its described, converted model)
    sim = Sim(choice.scene, camera=False) if choice.bundled else Sim(camera=False, arm=choice.arm)
    seen = set()
    for i, cfg in episodes:
        key = json.dumps(cfg.scenario, sort_keys=True)
        if key in seen:
            continue
        seen.add(key)
        try:
            sim.set_scenario(Scenario.model_validate(cfg.scenario))
        except ScenarioError as e:
            raise ScenarioError(f"at grid point {spec.points()[i]}: {e}") from None
        except ValueError as e:
            raise ScenarioError(f"at grid point {spec.points()[i]}: invalid push: {e}") from None
    sim.close()


def _run(
    spec: Any, episodes: list, out: Path, workers: int | None, address: str | None, use_ray: bool
) -> int:
    from reactive_dsl.runtime.episode import run_many, start_ray
    from reactive_dsl.runtime.sweep import EpisodeTable, episode_row

    table = EpisodeTable(out)
    done = table.keys()
    todo = [(i, c) for i, c in episodes if c.key() not in done]
    points = spec.points()
    if done:
        stdout.print(
            Text(f"resuming: {len(episodes) - len(todo)} of {len(episodes)} episodes recorded")
        )
    started = False
    t0 = time.perf_counter()
    finished: list[Any] = []
    index_of = {c.key(): i for i, c in todo}
    interrupted = False
    try:
        if use_ray and todo:
            with stderr.status(f"starting Ray ({address or 'local'})..."):
                try:
                    started = start_ray(workers, address)
                except (ConnectionError, RuntimeError, ValueError) as e:
                    raise _RayUnavailableError(str(e).strip().splitlines()[0]) from None
        columns = (
            TextColumn("[bold]sweep"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[rate]}"),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            TimeElapsedColumn(),
        )
        with Progress(*columns, console=stderr, transient=True) as bar:
            task = bar.add_task("sweep", total=len(todo), rate="")

            def on_result(r: Any) -> None:
                i = index_of[r.key]
                table.add(episode_row(r, i, points[i]))
                finished.append(r)
                per_min = 60.0 * len(finished) / max(time.perf_counter() - t0, 1e-9)
                bar.update(task, advance=1, rate=f"{per_min:.0f}/min")

            run_many(
                [c for _, c in todo],
                workers=workers,
                address=address,
                use_ray=use_ray,
                on_result=on_result,
            )
    except _RayUnavailableError as e:
        stderr.print(Text(f"error: cannot start or reach Ray: {e}", style="bold red"))
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if started:
            import ray

            ray.shutdown()
        table.flush()
    wall = time.perf_counter() - t0
    if not interrupted:
        table.compact()
    sweep = _write_summary(spec, episodes, table, out, finished, wall)
    if interrupted:
        stderr.print(Text(f"interrupted: {sweep['recorded']} episodes recorded", style="yellow"))
        return EXIT_INTERRUPTED
    stdout.print(_table(sweep))
    stdout.print(Text(f"wrote {table.path}, {out / 'sweep.json'} and {out / 'figures'}"))
    errors = sum(p["errors"] for p in sweep["points"])
    return EXIT_FAILED if errors else EXIT_OK


class _RayUnavailableError(Exception):
    pass


def _write_summary(spec, episodes, table, out: Path, finished: list, wall: float) -> dict:
    from reactive_dsl.jsonio import dumps
    from reactive_dsl.report.sweep import write_sweep_figures
    from reactive_dsl.runtime.sweep import aggregate, read_episodes

    data = read_episodes(table.path)
    rows = [] if data is None else data.to_pylist()
    sweep = aggregate(spec, episodes, rows)
    ran = [r for r in finished if r.ok]
    sweep["this_run"] = {
        "episodes": len(finished),
        "wall_s": wall,
        "episodes_per_min": 60.0 * len(finished) / wall if wall > 0 and finished else None,
        "mean_setup_s": sum(r.setup_s for r in ran) / len(ran) if ran else None,
        "mean_run_s": sum(r.run_s for r in ran) / len(ran) if ran else None,
        "workers": len({r.worker for r in finished}),
    }
    out.mkdir(parents=True, exist_ok=True)
    text = dumps(sweep, indent=2)
    (out / "sweep.json").write_text(text + "\n")
    write_sweep_figures(sweep, out)
    return sweep


def _table(sweep: dict) -> Table:
    t = Table(title="rtask sweep", title_justify="left")
    t.add_column("grid point", no_wrap=True)
    for col in ("robust", "n", "success (95 % CI)", "min wall", "min visibility", "errors"):
        t.add_column(col)
    for p in sweep["points"]:
        rate = p["success_rate"]
        ci = p["success_ci95"]
        shown = "-" if rate is None else f"{rate:.0%} ({ci[0]:.0%}-{ci[1]:.0%})"
        wm, vm = p["worst_wall_margin_m"], p["worst_visibility_margin_px"]
        t.add_row(
            ", ".join(f"{k}={v}" for k, v in p["axes"].items()) or "-",
            str(p["robust"]).lower(),
            str(p["episodes"]),
            shown,
            length(wm),
            "-" if vm is None else f"{vm:.1f} px",
            str(p["errors"]),
        )
    return t
