"""The episode runner: one simulated run from a serialisable config, and many of them on Ray.

An *episode* is one run of a program on a robot under a scenario with a seed
(:class:`EpisodeConfig`, plain data that crosses process and machine boundaries).
:func:`run_episode` runs one and returns an :class:`EpisodeResult` (the ``summary.json`` keys
as a strict-JSON dict, or the error that stopped it). Many-episode commands (``sweep``,
``reproduce --episodes``, ``soak``) share it.

Per worker, an :class:`EpisodeRunner` keeps what episodes share: the loaded robot, the parsed
program, the compiled controller (an :class:`~reactive_dsl.runtime.interpreter.Interpreter`)
and the simulator, keyed by what they are built from. An episode resets them
(:meth:`Interpreter.reset`, :meth:`Sim.set_scenario` and :meth:`Sim.reset`) and runs the
same loop as ``rtask run`` (:func:`~reactive_dsl.runtime.run.simulate`), so a result does not
depend on which episodes a worker ran before.

:func:`run_many` runs a list of configs on Ray: one actor per worker holds a runner, one actor
call per episode, results handed to ``on_result`` as they finish. A worker process that dies
loses only the episode it was running; that episode is retried once on a fresh worker, then
recorded as an error with the reason.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
import os
import socket
import time
import traceback
from collections import OrderedDict, deque
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from reactive_dsl.errors import ReactiveDSLError
from reactive_dsl.jsonio import strict
from reactive_dsl.runtime.run import RunConfig

#: RunConfig fields an EpisodeConfig sets itself (not through ``options``).
OWN_FIELDS = ("scenario", "robust", "seed", "duration", "perception")
#: How many compiled controllers (and simulators) one worker keeps (least recently used go).
CACHE_SIZE = 8
#: A worker that dies runs its episode this many times in all before it counts as an error.
ATTEMPTS = 2
#: Object store of a local Ray: results are ~1 KB each, so Ray's default (30 % of the RAM,
#: in shared memory) would only take memory from the episodes.
OBJECT_STORE_BYTES = 256 * 1024 * 1024


def run_config_fields() -> list[str]:
    """Names of :class:`RunConfig` fields ``EpisodeConfig.options`` may set."""
    return [f.name for f in dataclasses.fields(RunConfig) if f.name not in OWN_FIELDS]


def _plain(value: Any) -> Any:
    """``value`` with tuples as lists (JSON's shape), for a canonical key."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


class EpisodeConfig(BaseModel):
    """Everything one episode is made of; plain data (JSON round-trips it).

    Attributes:
        program: The program text (placeholders already filled in).
        program_name: Name shown in diagnostics about the program.
        robot: A robot file (MJCF or URDF as ``--robot`` takes), or None for the bundled arm.
        frames: ``tcp``/``elbow``/``camera`` frame names of ``robot`` (``--tcp`` ...), if any.
        scenario: A built-in scenario's name, a scenario TOML file, or an inline scenario
            (the fields of :class:`~reactive_dsl.sim.Scenario`, pushes already drawn).
        seed: Seed of the measurement noise and perception.
        robust: Force robust bounds on or off; None follows the program's ``robust``.
        perception: ``camera`` or ``truth``.
        duration: Simulated seconds (None: the program's timeout + 2 s).
        options: Other :class:`RunConfig` fields by name (``backend``, ``q0``, ...; any field
            added to RunConfig is accepted here too).
        out: Write ``summary.json`` and ``trace.npz`` of the episode here (None: no files).
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    program: str
    program_name: str = "<episode>"
    robot: str | None = None
    frames: dict[str, str] = Field(default_factory=dict)
    scenario: str | dict[str, Any] = "nominal"
    seed: int = 0
    robust: bool | None = None
    perception: str = "camera"
    duration: float | None = Field(default=None, gt=0.0, allow_inf_nan=False)
    options: dict[str, Any] = Field(default_factory=dict)
    out: str | None = None

    @field_validator("frames")
    @classmethod
    def _frame_roles(cls, v: dict[str, str]) -> dict[str, str]:
        from reactive_dsl.robot.plant import ROLES

        bad = set(v) - set(ROLES)
        if bad:
            raise ValueError(f"frames are tcp, elbow, camera; not {', '.join(sorted(bad))}")
        return v

    @field_validator("options")
    @classmethod
    def _run_config_fields(cls, v: dict[str, Any]) -> dict[str, Any]:
        allowed = run_config_fields()
        for name in v:
            if name in OWN_FIELDS:
                raise ValueError(f"`{name}` is a field of the episode itself, not an option")
            if name not in allowed:
                raise ValueError(f"unknown run option `{name}` (options: {', '.join(allowed)})")
        return v

    @model_validator(mode="after")
    def _options_build(self) -> EpisodeConfig:
        self.run_config()  # a value RunConfig cannot take fails here, not in a worker
        return self

    def run_config(self) -> RunConfig:
        """The :class:`RunConfig` of this episode (``scenario`` is its name)."""
        scenario = self.scenario
        name = scenario if isinstance(scenario, str) else str(scenario.get("name", "inline"))
        opts = dict(self.options)
        for key in ("q0",):
            if opts.get(key) is not None:
                opts[key] = tuple(opts[key])
        if "placements" in opts:
            opts["placements"] = {k: tuple(v) for k, v in opts["placements"].items()}
        return RunConfig(
            scenario=name,
            robust=self.robust,
            seed=self.seed,
            duration=self.duration,
            perception=self.perception,
            **opts,
        )

    def key(self) -> str:
        """A stable identity of the episode (its config without ``out``), 16 hex digits."""
        data = _plain(self.model_dump(exclude={"out"}))
        text = json.dumps(data, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


class EpisodeResult(BaseModel):
    """What an episode produced.

    Attributes:
        key: :meth:`EpisodeConfig.key` of the episode.
        config: The episode's config.
        summary: The ``summary.json`` keys (strict JSON: no NaN or infinity), or None when
            the episode could not run.
        error: Why it could not run (a message for a user), or None.
        setup_s: Wall time spent building or resetting what the episode runs on, s.
        run_s: Wall time of the run loop and its summary, s.
        attempts: How many times it was started (2 when a worker died under it once).
        worker: ``host:pid`` of the process that ran it.
    """

    model_config = ConfigDict(frozen=True)

    key: str
    config: EpisodeConfig
    summary: dict[str, Any] | None = None
    error: str | None = None
    setup_s: float = 0.0
    run_s: float = 0.0
    attempts: int = 1
    worker: str = ""

    @property
    def ok(self) -> bool:
        return self.error is None


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


class _Lru(OrderedDict):
    def get_or(self, key: Any, build: Callable[[], Any]) -> Any:
        if key in self:
            self.move_to_end(key)
            return self[key]
        value = build()
        self[key] = value
        while len(self) > CACHE_SIZE:
            self.popitem(last=False)
        return value


class EpisodeRunner:
    """Runs episodes in this process, building what they share once.

    Keeps, least recently used first out (at most :data:`CACHE_SIZE` each): robots by file
    and frames, programs by text, controllers by (program, robot, compile options) and
    simulators by (scene, camera settings, placements).
    """

    def __init__(self) -> None:
        self._robots = _Lru()
        self._programs = _Lru()
        self._interpreters = _Lru()
        self._sims = _Lru()

    def _robot(self, config: EpisodeConfig) -> Any:
        from reactive_dsl.robot.choice import choose_robot
        from reactive_dsl.robot.plant import ROLES

        f = config.frames
        names = tuple(f.get(role) for role in ROLES)  # tcp, elbow, camera: the file's names
        calibration = config.options.get("calibration")
        key = (config.robot, *names, calibration)

        def build() -> Any:
            choice = choose_robot(config.robot, *names)
            if calibration is not None:  # the identified friction, as `rtask run` uses it
                from reactive_dsl.runtime.calibration import apply_calibrated_friction

                apply_calibrated_friction(choice.robot, calibration)
            return choice

        return self._robots.get_or(key, build)

    def _program(self, config: EpisodeConfig) -> Any:
        from reactive_dsl.language import check

        def build() -> Any:
            program, diagnostics = check(config.program, config.program_name)
            if program is None:
                text = "\n".join(d.render(config.program, config.program_name) for d in diagnostics)
                raise ReactiveDSLError(text, diagnostics)
            return program

        return self._programs.get_or(config.program, build)

    def _scenario(self, config: EpisodeConfig) -> Any:
        from reactive_dsl.errors import ScenarioError
        from reactive_dsl.sim import Scenario, load_scenario

        if isinstance(config.scenario, str):
            return load_scenario(config.scenario)
        try:
            return Scenario.model_validate(config.scenario)
        except ValueError as e:
            raise ScenarioError(f"inline scenario: {e}") from e

    def setup(self, config: EpisodeConfig) -> tuple[Any, Any, RunConfig]:
        """The interpreter and simulator for ``config`` (built or from the cache), the
        simulator set to the episode's scenario and seed, and the run config."""
        from reactive_dsl.runtime.interpreter import Interpreter
        from reactive_dsl.runtime.run import compile_options, error_spec, make_sim

        choice = self._robot(config)
        program = self._program(config)
        cfg = config.run_config()
        if "scene" not in config.options and not choice.bundled:
            cfg.scene = str(choice.scene)
            cfg.arm = choice.arm  # the described plant (published actuators as servos)
        if "eye_camera" not in config.options:
            cfg.eye_camera = choice.frames.get("camera") or "camera"
        robot_key = (
            config.robot,
            tuple(sorted(config.frames.items())),
            config.options.get("calibration"),
        )
        scenario = self._scenario(config)
        sim_key = (
            robot_key,
            cfg.scene,
            cfg.eye_camera,
            cfg.perception == "camera",
            cfg.camera_latency_s,
            tuple(sorted(cfg.placements.items())),
        )
        sim = self._sims.get_or(sim_key, lambda: make_sim(cfg, scenario))
        if cfg.q0 is not None and (
            len(cfg.q0) != sim.n or not all(math.isfinite(float(v)) for v in cfg.q0)
        ):  # a bad start pose is the config's error, found before the run
            raise ValueError(f"q0 must be {sim.n} finite joint positions, got {list(cfg.q0)}")
        opts = compile_options(cfg, sim, choice.robot)  # the scene's table: from the sim
        interp = self._interpreters.get_or(
            (config.program, robot_key, opts), lambda: Interpreter(program, choice.robot, opts)
        )
        sim.set_scenario(scenario)
        sim.seed = cfg.seed
        sim.set_errors(error_spec(cfg, scenario), cfg.seed)  # the world this seed draws
        return interp, sim, cfg

    def run(self, config: EpisodeConfig) -> EpisodeResult:
        """Run one episode; never raises for a bad config (the error is in the result)."""
        from reactive_dsl.runtime.run import simulate, write_outputs

        key = config.key()
        t0 = time.perf_counter()
        try:
            interp, sim, cfg = self.setup(config)
        except ReactiveDSLError as e:
            return EpisodeResult(key=key, config=config, error=str(e), worker=_worker_name())
        except (ValueError, TypeError, OSError) as e:  # e.g. a q0 of the wrong length
            error = f"{type(e).__name__}: {e}"
            return EpisodeResult(key=key, config=config, error=error, worker=_worker_name())
        t1 = time.perf_counter()
        try:
            result = simulate(interp, sim, cfg)
        except ReactiveDSLError as e:
            return EpisodeResult(
                key=key, config=config, error=str(e), setup_s=t1 - t0, worker=_worker_name()
            )
        except Exception as e:  # an internal error: say where, and do not reuse the state
            self._interpreters.clear()
            self._sims.clear()
            tb = traceback.format_exception_only(e)[-1].strip()
            return EpisodeResult(
                key=key,
                config=config,
                error=f"internal error: {tb}",
                setup_s=t1 - t0,
                worker=_worker_name(),
            )
        t2 = time.perf_counter()
        if config.out is not None:
            write_outputs(result, Path(config.out))
        return EpisodeResult(
            key=key,
            config=config,
            summary=strict(result.summary.model_dump()),
            setup_s=t1 - t0,
            run_s=t2 - t1,
            worker=_worker_name(),
        )


_RUNNER: EpisodeRunner | None = None


def run_episode(config: EpisodeConfig) -> EpisodeResult:
    """Run one episode in this process with the process's :class:`EpisodeRunner`.

    Deterministic for a given config (seed included): the summary does not depend on which
    episodes ran before in the same process, except for the wall-time statistics
    (``cycle_us``, ``qp_us``).
    """
    global _RUNNER
    if _RUNNER is None:
        _RUNNER = EpisodeRunner()
    return _RUNNER.run(config)


Runner = Callable[[EpisodeConfig], EpisodeResult]
OnResult = Callable[[EpisodeResult], None]


def run_many(
    configs: Sequence[EpisodeConfig],
    *,
    workers: int | None = None,
    address: str | None = None,
    use_ray: bool = True,
    on_result: OnResult | None = None,
    runner: Runner | None = None,
) -> list[EpisodeResult]:
    """Run ``configs`` and return their results in the same order.

    Args:
        configs: The episodes.
        workers: Worker processes (default: every CPU Ray sees: this machine's cores when
            Ray starts here, the cluster's when it joins one; at most that many).
        address: None starts Ray on this machine; ``auto`` or ``HOST:PORT`` joins a cluster.
        use_ray: False runs every episode here, one after the other (for debugging).
        on_result: Called with each result as it finishes (in finishing order).
        runner: What runs one episode in a worker (default :func:`run_episode`).
    """
    runner = runner or run_episode
    if not configs:
        return []
    if not use_ray:
        results = []
        for c in configs:
            r = runner(c)
            results.append(r)
            if on_result is not None:
                on_result(r)
        return results
    return _run_on_ray(list(configs), workers, address, on_result, runner)


class _EpisodeActor:
    """A Ray actor holding one worker's runner (and so its cache)."""

    def __init__(self, runner: Runner) -> None:
        self._runner = runner

    def run(self, config: EpisodeConfig) -> EpisodeResult:
        return self._runner(config)


def start_ray(workers: int | None = None, address: str | None = None) -> bool:
    """Start Ray here (``address`` None) or join a cluster; False if it was already running.

    A local Ray gets this machine's cores (or ``workers``), a small object store, no
    dashboard, and logs in the system's temporary folder; it prints nothing below warnings.
    """
    import ray

    if ray.is_initialized():
        return False
    quiet = {"include_dashboard": False, "logging_level": logging.WARNING, "log_to_driver": False}
    if address is None:
        ray.init(
            address="local",
            num_cpus=workers or os.cpu_count() or 1,
            object_store_memory=OBJECT_STORE_BYTES,
            **quiet,
        )
    else:
        ray.init(address=address, **quiet)
    return True


def _run_on_ray(
    configs: list[EpisodeConfig],
    workers: int | None,
    address: str | None,
    on_result: OnResult | None,
    runner: Runner,
) -> list[EpisodeResult]:
    import ray
    from ray.exceptions import RayActorError, RayTaskError, WorkerCrashedError

    started = start_ray(workers, address)
    try:
        # an actor holds its CPU for its life: more actors than CPUs would wait forever
        cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
        n = min(workers or cpus, cpus)
        actor_cls = ray.remote(num_cpus=1, max_restarts=0, max_task_retries=0)(_EpisodeActor)
        results: list[EpisodeResult | None] = [None] * len(configs)
        attempts = [0] * len(configs)
        queue = deque(range(len(configs)))
        pending: dict[Any, tuple[Any, int]] = {}

        def submit(actor: Any) -> None:
            i = queue.popleft()
            attempts[i] += 1
            pending[actor.run.remote(configs[i])] = (actor, i)

        for _ in range(min(n, len(configs))):
            submit(actor_cls.remote(runner))
        while pending:
            (ref,), _ = ray.wait(list(pending), num_returns=1)
            actor, i = pending.pop(ref)
            result: EpisodeResult | None
            try:
                result = ray.get(ref)
                if attempts[i] > 1:
                    result = result.model_copy(update={"attempts": attempts[i]})
            except (RayActorError, WorkerCrashedError) as e:
                ray.kill(actor)
                actor = actor_cls.remote(runner)  # a fresh worker in its place
                if attempts[i] < ATTEMPTS:
                    queue.appendleft(i)
                    result = None
                else:
                    reason = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
                    result = EpisodeResult(
                        key=configs[i].key(),
                        config=configs[i],
                        error=f"the worker died {attempts[i]} times running it: {reason}",
                        attempts=attempts[i],
                    )
            except RayTaskError as e:  # the runner raised (run_episode never does)
                result = EpisodeResult(
                    key=configs[i].key(),
                    config=configs[i],
                    error=f"internal error: {str(e).strip().splitlines()[-1]}",
                    attempts=attempts[i],
                )
            if result is not None:
                results[i] = result
                if on_result is not None:
                    on_result(result)
            if queue:
                submit(actor)
            else:
                ray.kill(actor)
        return [r for r in results if r is not None]
    finally:
        if started:
            ray.shutdown()
