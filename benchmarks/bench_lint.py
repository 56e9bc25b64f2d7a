"""Lint time against the number of walls: the wall rules must stay linear in practice.

Run from the checkout root: ``python benchmarks/bench_lint.py`` (no extra needed).

Prints the median time of ``lint`` on ``reach orange`` with 10, 30 and 100 walls (a program has
at most 512 tokens) and the time per wall; a linear rule set keeps the time per wall flat, a
pairwise one triples it at each step.
"""

from __future__ import annotations

import statistics
import time

from reactive_dsl.language import parse
from reactive_dsl.lint import lint


def median_s(walls: int, repeats: int = 5) -> float:
    text = "reach orange " + "".join(f"wall y >= {i % 100} cm " for i in range(walls))
    program = parse(text)
    lint(program)  # scene facts are loaded once
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        lint(program)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    for walls in (10, 30, 100):
        t = median_s(walls)
        print(f"{walls:4d} walls: {t * 1000:7.2f} ms, {t / walls * 1e6:6.1f} µs per wall")


if __name__ == "__main__":
    main()
