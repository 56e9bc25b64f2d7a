"""Fuzz soak with timings: every mutated program must be answered, and each in under 100 ms.

Run: ``python benchmarks/bench_fuzz.py [--count N] [--seed S]`` (default 20 000 inputs).

Each input is a random mutation of a valid program (tokens, bytes, unicode, huge numbers, deep
nesting, near-limit and 1 MB inputs; the engine is ``tests/language/fuzzing.py``). The timed
work is what ``rtask check`` does for one file: decode, parse, type-check and render every
diagnostic as text. The invariants (no exception escapes, a failure always has an error
diagnostic with a real span; on success lint, fmt and re-check agree) are checked untimed.

An input over the budget is timed twice more and keeps its fastest time, so a scheduler
hiccup on a shared machine is not reported as a slow input; both figures are printed. Exits 1
if any input failed or still exceeds the budget.

Needs: a source checkout (it reuses ``tests/language/fuzzing.py``) and the ``test`` extra
(hypothesis): ``pip install -e '.[test]'``.
"""

from __future__ import annotations

import argparse
import random
import sys
import time
import traceback
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from reactive_dsl.cli import check_source, decode_source
from tests.language import fuzzing

BUDGET_MS = 100.0


def timed_check(data: bytes) -> float:
    """Wall time (ms) of what `rtask check` does for one file holding ``data``."""
    start = time.perf_counter()
    src = decode_source("fuzz.task", data)
    _, diagnostics = check_source(src)
    for d in diagnostics:
        d.render(src.text, src.name)
    return (time.perf_counter() - start) * 1e3


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--count", type=int, default=20_000, help="number of mutated inputs")
    parser.add_argument("--seed", type=int, default=0, help="first random seed")
    args = parser.parse_args()

    times = np.empty(args.count)
    first = np.empty(args.count)
    failures: list[str] = []
    sizes = np.empty(args.count)
    ok = 0
    wall = time.perf_counter()
    for i in range(args.count):
        seed = args.seed + i
        data = fuzzing.mutant(random.Random(seed))
        sizes[i] = len(data)
        try:
            first[i] = times[i] = timed_check(data)
            if times[i] >= BUDGET_MS:
                times[i] = min(times[i], *(timed_check(data) for _ in range(2)))
            found = fuzzing.check_input(data)
            ok += not any(d.is_error for d in found)
        except Exception:
            failures.append(f"seed {seed}: {data[:100]!r}\n{traceback.format_exc()}")
            times[i] = first[i] = np.nan
    wall = time.perf_counter() - wall

    valid = times[~np.isnan(times)]
    p50, p99, worst = (float(x) for x in np.percentile(valid, [50, 99, 100]))
    slow_first = int(np.sum(first[~np.isnan(first)] >= BUDGET_MS))
    slow = int(np.sum(valid >= BUDGET_MS))
    print(f"inputs            {args.count} (seeds {args.seed}..{args.seed + args.count - 1})")
    print(f"accepted          {ok} (the rest rejected with diagnostics)")
    print(f"failures          {len(failures)}")
    print(f"input size        median {np.median(sizes):.0f} B, max {sizes.max():.0f} B")
    for name, value in (("p50", p50), ("p99", p99), ("max", worst)):
        verdict = "under" if value < BUDGET_MS else "OVER"
        print(f"per-input {name:4s}    {value:8.3f} ms  {verdict} {BUDGET_MS:g} ms")
    print(f"max, first timing {np.nanmax(first):8.3f} ms ({slow_first} input(s) re-timed)")
    print(f"over budget       {slow}")
    print(f"total             {wall:.1f} s")
    for failure in failures[:5]:
        print(failure, file=sys.stderr)
    return 1 if failures or slow else 0


if __name__ == "__main__":
    sys.exit(main())
