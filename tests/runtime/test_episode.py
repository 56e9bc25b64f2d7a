"""The episode runner: configs, reuse of the compiled controller, and many episodes on Ray."""

from __future__ import annotations

import functools
import json
import os
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from reactive_dsl.language import check
from reactive_dsl.runtime.episode import (
    EpisodeConfig,
    EpisodeResult,
    EpisodeRunner,
    run_episode,
    run_many,
)
from reactive_dsl.runtime.run import make_sim, run_program, simulate
from reactive_dsl.sim import Scenario

# Not the bundled case study: a point target beside a wall the push drives the elbow towards.
PROGRAM = "reach [0.45, 0.3, 0.3] wall y >= 0.1 m compliant robust timeout 3 s\n"
SHOVE = {
    "name": "shove",
    "push": [
        {"start_s": 0.2, "duration_s": 0.6, "body": "hand", "force_N": [10, -35, 0], "ramp_s": 0.1}
    ],
}
TIMING_KEYS = ("cycle_us", "qp_us")


def _config(**kw) -> EpisodeConfig:
    base = {"program": PROGRAM, "perception": "truth", "duration": 1.0, "scenario": SHOVE}
    return EpisodeConfig(**{**base, **kw})


def _same(a: dict, b: dict) -> bool:
    return {k: v for k, v in a.items() if k not in TIMING_KEYS} == {
        k: v for k, v in b.items() if k not in TIMING_KEYS
    }


def test_config_round_trips_and_keys_ignore_out(tmp_path: Path) -> None:
    c = _config(seed=4, options={"backend": "daqp", "q0": None})
    again = EpisodeConfig.model_validate(json.loads(c.model_dump_json()))
    assert again == c and again.key() == c.key()
    assert _config(seed=4, out=str(tmp_path)).key() == _config(seed=4).key()
    assert _config(seed=5).key() != _config(seed=4).key()
    assert _config(robust=False).key() != _config().key()


def test_options_are_run_config_fields() -> None:
    with pytest.raises(ValueError, match=r"unknown run option `speed`.*backend"):
        _config(options={"speed": 1.0})
    with pytest.raises(ValueError, match="`seed` is a field of the episode"):
        _config(options={"seed": 1})
    assert _config(options={"truth_noise_px": 3.0}).run_config().truth_noise_px == 3.0


def test_a_reused_controller_runs_as_a_fresh_one() -> None:
    """After other episodes in the same runner, an episode's trace is a fresh run's, cycle by
    cycle (wall times aside)."""
    a = _config(seed=3)
    b = _config(seed=8, robust=False, scenario="nominal", program=PROGRAM.replace("0.3]", "0.4]"))
    program, _ = check(PROGRAM, "<episode>")
    cfg = a.run_config()
    fresh = run_program(program, cfg, sim=make_sim(cfg, Scenario.model_validate(SHOVE))).trace
    runner = EpisodeRunner()
    for c in (a, b, _config(seed=9)):
        simulate(*runner.setup(c))
    reused = simulate(*runner.setup(a)).trace
    assert reused.k == fresh.k > 200
    for name in fresh.cols:
        if name != "timings_ns":
            assert np.array_equal(reused[name], fresh[name], equal_nan=True), name
    assert float(np.abs(fresh["push"]).max()) > 30.0  # the push acted


def test_episode_result_is_strict_json_and_cheap_to_repeat(tmp_path: Path) -> None:
    runner = EpisodeRunner()
    first = runner.run(_config(seed=1))
    again = runner.run(_config(seed=2, out=str(tmp_path / "ep")))
    assert first.ok and again.ok, (first.error, again.error)
    text = json.dumps(again.model_dump(), allow_nan=False)
    assert json.loads(text)["summary"]["max_push_N"] == pytest.approx(np.hypot(10, 35))
    # the second episode builds nothing: set-up is a reset, far below the first's build
    assert again.setup_s < first.setup_s
    written = json.loads((tmp_path / "ep" / "summary.json").read_text())
    assert _same(written, again.summary)
    assert (tmp_path / "ep" / "trace.npz").is_file()


def test_bad_inputs_are_errors_in_the_result() -> None:
    bad = run_episode(_config(program="reach [0.4, 0.2]\n", program_name="bad.task"))
    assert bad.summary is None and bad.error is not None and "bad.task:1:" in bad.error
    scen = {"push": [{"start_s": 0, "duration_s": 1, "body": "nose", "force_N": [1, 0, 0]}]}
    nobody = run_episode(_config(scenario=scen))
    assert nobody.error is not None and "no body 'nose'" in nobody.error
    missing = run_episode(_config(scenario="no_such_scenario"))
    assert missing.error is not None and "unknown scenario" in missing.error
    short = run_episode(_config(options={"q0": [0.0, 0.1]}))
    assert short.error is not None and short.error.startswith("ValueError: q0 must be 7 finite")


def test_run_many_in_process_keeps_order_and_streams() -> None:
    configs = [_config(seed=s, duration=0.3) for s in (5, 6, 7)]
    seen: list[EpisodeResult] = []
    results = run_many(configs, use_ray=False, on_result=seen.append)
    assert [r.config.seed for r in results] == [5, 6, 7]
    assert [r.key for r in seen] == [c.key() for c in configs]


# ---------------------------------------------------------------------------- Ray
@pytest.fixture(scope="module")
def ray_local():
    ray = pytest.importorskip("ray")
    from reactive_dsl.runtime.episode import start_ray

    started = start_ray(workers=2)
    # the crash runner below travels to the workers by value (this module is not importable
    # there)
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    yield ray
    if started:
        ray.shutdown()


def crash_once(config: EpisodeConfig, marker_dir: str, always: bool = False) -> EpisodeResult:
    """Run the episode, but for seed 13 kill the worker process 50 ms into it, the first
    time (every time with ``always``); the marker file says it happened."""
    if config.seed == 13:
        marker = Path(marker_dir) / "crashed"
        if always or not marker.exists():

            def die() -> None:
                marker.write_text(str(os.getpid()))
                os._exit(1)

            threading.Timer(0.05, die).start()
    return run_episode(config)


def test_ray_results_equal_in_process_runs(ray_local) -> None:
    configs = [_config(seed=s, duration=0.5, robust=r) for s in (1, 2) for r in (True, False)]
    on_ray = run_many(configs, workers=2)
    here = run_many(configs, use_ray=False)
    assert [r.key for r in on_ray] == [c.key() for c in configs]
    for a, b in zip(on_ray, here, strict=True):
        assert a.ok and _same(a.summary, b.summary)
    assert len({r.worker for r in on_ray}) == 2  # both workers ran episodes


def test_a_worker_killed_mid_episode_is_retried_once(ray_local, tmp_path: Path) -> None:
    # seed 13 runs 3 s of simulation (>= 0.13 s of wall time at 22x real time): the kill at
    # 50 ms falls inside it
    configs = [_config(seed=s, duration=3.0 if s == 13 else 0.3) for s in (12, 13, 14)]
    runner = functools.partial(crash_once, marker_dir=str(tmp_path))
    results = run_many(configs, workers=2, runner=runner)
    assert (tmp_path / "crashed").is_file()  # it did die once
    assert [r.ok for r in results] == [True, True, True]
    assert [r.attempts for r in results] == [1, 2, 1]
    assert _same(results[1].summary, run_episode(configs[1]).summary)


def test_a_worker_that_always_dies_is_an_error_after_two_attempts(ray_local, tmp_path) -> None:
    configs = [_config(seed=s, duration=0.3) for s in (13, 14)]
    runner = functools.partial(crash_once, marker_dir=str(tmp_path), always=True)
    dead, fine = run_many(configs, workers=2, runner=runner)
    assert dead.summary is None and dead.attempts == 2
    assert dead.error is not None and "worker died 2 times" in dead.error
    assert fine.ok and fine.attempts == 1


def test_a_reused_simulator_draws_each_episodes_own_errors() -> None:
    """With the world's errors on, an episode after others in the same runner sees the world
    its seed draws (plant parameters restored and redrawn), cycle by cycle."""
    opts = {"errors": "within"}
    a, b = _config(seed=3, options=opts), _config(seed=8, options=opts)
    program, _ = check(PROGRAM, "<episode>")
    cfg = a.run_config()
    fresh = run_program(program, cfg, sim=make_sim(cfg, Scenario.model_validate(SHOVE))).trace
    runner = EpisodeRunner()
    simulate(*runner.setup(b))
    reused = simulate(*runner.setup(a)).trace
    for name in fresh.cols:
        if name != "timings_ns":
            assert np.array_equal(reused[name], fresh[name], equal_nan=True), name
    _, sim, _ = runner.setup(b)
    masses_b = sim.model.body_mass.copy()
    _, sim, _ = runner.setup(a)
    assert not np.array_equal(masses_b, sim.model.body_mass)
    assert np.any(fresh["q"] != fresh["q_true"])  # the encoders carry their errors


def test_an_episode_after_a_relaxed_one_runs_as_a_fresh_one() -> None:
    """The relaxed stage's qpOASES hot-starts from its last working set: without new solver
    objects at reset, randomized episode 4 of seed 2026 took another course after episode 2
    had relaxed the QP (first difference 7e-12 in u at cycle 212; a different outcome)."""
    from reactive_dsl.runtime.episodes import draw_episodes, episode_configs

    text = (Path(__file__).resolve().parents[2] / "programs" / "case_study.task").read_text()
    draws = draw_episodes(5, 2026)
    first, then = episode_configs(text, "case_study", [draws[2], draws[4]], "truth", None,
                                  {"errors": "within"})[::2]  # fmt: skip
    fresh = simulate(*EpisodeRunner().setup(then)).trace
    runner = EpisodeRunner()
    before = simulate(*runner.setup(first))
    assert before.summary.qp_infeasible_cycles > 0  # the relaxed stage (qpOASES) ran
    reused = simulate(*runner.setup(then)).trace
    assert reused.k == fresh.k
    for name in ("u", "q", "tau_ff", "slack"):
        assert np.array_equal(reused[name], fresh[name], equal_nan=True), name
