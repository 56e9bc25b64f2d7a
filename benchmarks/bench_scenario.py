"""Scenario loading time against the number of pushes: ``python benchmarks/bench_scenario.py``.

Loading was quadratic (each push rescanned the whole text for its line numbers: 1,000 pushes
took 37 s); it is one pass now. Prints seconds per size and the per-push cost.
"""

from __future__ import annotations

import time

from reactive_dsl.sim.scenario import parse_scenario


def text(n: int) -> str:
    return "".join(
        f'[[push]]\nstart_s = {0.01 * i:.2f}\nduration_s = 0.5\nbody = "hand"\n'
        f"force_N = [0, {i % 50}, 0]\n"
        for i in range(n)
    )


def main() -> None:
    for n in (1_000, 5_000, 20_000):
        src = text(n)
        t0 = time.perf_counter()
        parse_scenario(src, "bench.toml")
        dt = time.perf_counter() - t0
        print(f"{n:>6} pushes: {dt:6.2f} s ({dt / n * 1e6:.0f} µs per push)")


if __name__ == "__main__":
    main()
