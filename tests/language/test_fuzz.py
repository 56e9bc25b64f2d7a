"""Fuzz: thousands of mutated programs never crash the language and always explain a failure.

Every input goes through what ``rtask check`` runs (bytes -> UTF-8 -> parse -> type check), and
on success through lint, fmt and a re-check; see ``fuzzing.check_input`` for the invariants.
Timing is measured by ``benchmarks/bench_fuzz.py``, not here.
"""

from __future__ import annotations

import json
import random
import traceback

import pytest
from typer.testing import CliRunner

from reactive_dsl.cli import app
from reactive_dsl.language import MAX_SOURCE_CHARS

from . import fuzzing

COUNT = 2000


def _run(seeds: range) -> tuple[int, list[str], dict[str, int]]:
    failures: list[str] = []
    codes: dict[str, int] = {}
    ok = 0
    for seed in seeds:
        data = fuzzing.mutant(random.Random(seed))
        try:
            found = fuzzing.check_input(data)
        except Exception:
            failures.append(f"seed {seed}: {data[:120]!r}\n{traceback.format_exc()}")
            continue
        ok += not any(d.is_error for d in found)
        for d in found:
            codes[d.code] = codes.get(d.code, 0) + 1
    return ok, failures, codes


def test_random_mutations_never_crash_and_always_explain() -> None:
    ok, failures, codes = _run(range(COUNT))
    assert failures == [], "\n".join(failures[:5])
    # The mutations reach deep into the language, not just the first token.
    assert 0.05 * COUNT < ok < 0.8 * COUNT
    assert {"E100", "E101", "E102", "E104", "E110", "E111", "E201", "E202", "E204"} <= set(codes)


@pytest.mark.parametrize(
    "text",
    [
        "reach " + "[" * 100_000,
        "reach " + "[" * 30_000 + "]" * 30_000,
        "reach [" * 5000,
        "reach orange wall y >= " + "9" * 60_000,
        "reach orange speed 0." + "0" * 60_000 + "1 m/s",
        "reach orange " + "#" * (1 << 20),
        "reach orange\n" * 80_000,
        "\x00" * 70_000,
        "reach orange " + "keep_visible " * 80_000,
        "é" * (MAX_SOURCE_CHARS + 1),
    ],
    ids=lambda t: f"{t[:12]!r}x{len(t)}",
)
def test_deep_nesting_huge_numbers_and_megabytes(text: str) -> None:
    found = fuzzing.check_input(text.encode("utf-8"))
    assert [d.code for d in found if d.is_error]


def test_mutants_through_the_real_cli() -> None:
    runner = CliRunner()
    for seed in range(60):
        data = fuzzing.mutant(random.Random(COUNT + seed))
        for command, allowed in (("check", {0, 2}), ("lint", {0, 1, 2})):
            result = runner.invoke(app, [command, "-f", "json", "-"], input=data)
            assert result.exit_code in allowed, (seed, data[:120], result.output)
            payload = json.loads(result.stdout)
            assert (result.exit_code == 0) <= all(
                d["severity"] == "warning" for d in payload["diagnostics"]
            )
            if result.exit_code != 0:
                assert payload["diagnostics"]
        text = runner.invoke(app, ["check", "-"], input=data)
        assert text.exit_code in {0, 2}
        assert text.exception is None or isinstance(text.exception, SystemExit)
