"""Sweep throughput: case-study episodes per minute on Ray at 1 and 2 workers, and in-process.

Run: ``python benchmarks/bench_sweep.py [--episodes N] [--workers 1,2] [--duration 5]``.

Every episode is the paper's case study (``programs/case_study.task``, robust) under the
built-in push with its peak force varied over 20..60 N, ``--perception truth``, a 5 s run
(the loop stops 0.5 s after the outcome, so an episode simulates less when it reaches
early; the simulated seconds are printed). Figures:

- in-process (``run_many(use_ray=False)``): the first episode's set-up (imports aside: parse,
  compile, load, build) and the mean set-up of the rest (a reset), against the mean run time
  and the simulated time;
- on Ray for each worker count: Ray's start-up, the whole ``run_many`` (actors start, import
  and build once each), and the steady rate between the first and the last result;
- the machine's load average before and after (the machine may be shared).

Needs: only the package's own dependencies (Ray is one of them): ``pip install .``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from reactive_dsl.cli.reproduce import CASE_STUDY_PROGRAM
from reactive_dsl.runtime.episode import EpisodeConfig, run_many, start_ray
from reactive_dsl.sim import load_scenario

DURATION = [5.0]


def configs(n: int, duration: float) -> list[EpisodeConfig]:
    base = load_scenario("push").model_dump(mode="json")
    out = []
    for i in range(n):
        push = dict(base["push"][0])
        peak = 20.0 + 40.0 * (i % 5) / 4
        push["force_N"] = [0.0, -peak, 0.0]
        out.append(
            EpisodeConfig(
                program=CASE_STUDY_PROGRAM,
                scenario={**base, "push": [push]},
                seed=i,
                robust=True,
                perception="truth",
                duration=duration,
            )
        )
    return out


def report(label: str, results, wall: float, stamps: list[float], t0: float) -> None:
    ok = [r for r in results if r.ok]
    sim = sum(r.summary["sim_time_s"] for r in ok) / max(len(ok), 1)
    run = sum(r.run_s for r in ok) / max(len(ok), 1)
    setups = sorted(r.setup_s for r in ok)
    rest = setups[: max(len(setups) - len({r.worker for r in ok}), 1)]  # without first builds
    steady = ""
    if len(stamps) > 2:
        k = len(stamps) - 1
        steady = f", steady {60.0 * k / (stamps[-1] - stamps[0]):.0f}/min"
    print(
        f"{label}: {len(results)} episodes ({len(results) - len(ok)} errors) in {wall:.1f} s "
        f"= {60.0 * len(results) / wall:.0f}/min{steady}; per episode: simulated {sim:.2f} s, "
        f"run {run * 1000:.0f} ms ({sim / run:.1f}x real time), set-up {1000 * max(setups):.0f} "
        f"ms first build, {1000 * sum(rest) / len(rest):.2f} ms mean reset"
    )
    if len(stamps) > 2:  # the same simulated seconds cut into full-length episodes
        per_min = 60.0 * (len(stamps) - 1) / (stamps[-1] - stamps[0])
        print(f"  = {per_min * sim / DURATION[0]:.0f} full {DURATION[0]:g} s episodes/min")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    parser.add_argument("--duration", type=float, default=5.0)
    args = parser.parse_args()
    DURATION[0] = args.duration
    cfgs = configs(args.episodes, args.duration)
    print(f"cpus {os.cpu_count()}, load average {os.getloadavg()[0]:.2f} (1 min)")

    stamps: list[float] = []
    t0 = time.perf_counter()
    res = run_many(cfgs, use_ray=False, on_result=lambda r: stamps.append(time.perf_counter()))
    report("in-process", res, time.perf_counter() - t0, stamps, t0)

    import ray

    for w in (int(x) for x in args.workers.split(",")):
        t = time.perf_counter()
        start_ray(workers=w)
        up = time.perf_counter() - t
        stamps = []
        t0 = time.perf_counter()
        res = run_many(cfgs, workers=w, on_result=lambda r, s=stamps: s.append(time.perf_counter()))
        wall = time.perf_counter() - t0
        print(f"ray start-up ({w} CPUs) {up:.1f} s")
        report(f"ray, {w} worker(s)", res, wall, stamps, t0)
        ray.shutdown()
    print(f"load average {os.getloadavg()[0]:.2f} (1 min)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
