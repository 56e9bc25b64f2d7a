"""On a terminal (a pseudo-terminal here), `rtask` prints no third-party banners.

qpOASES prints its licence banner when a solver is created; CasADi routes it through
Python's ``sys.stdout``, which rich's progress bar replaces on a terminal only, so a
suppression tested with pipes alone missed it (2 banners per `rtask run` on a terminal).
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

pty = pytest.importorskip("pty")


def _on_a_terminal(args: list[str], cwd: Path) -> tuple[int, str]:
    """Run ``python -m reactive_dsl.cli ARGS`` with stdout and stderr on a pseudo-terminal."""
    master, slave = pty.openpty()
    env = {**os.environ, "COLUMNS": "100", "TERM": "xterm"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "reactive_dsl.cli", *args],
        cwd=cwd, stdin=subprocess.DEVNULL, stdout=slave, stderr=slave, env=env,
    )  # fmt: skip
    os.close(slave)
    chunks: list[bytes] = []

    def drain() -> None:
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:  # the terminal closed: the process ended
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    code = proc.wait(timeout=600)
    reader.join(timeout=10)
    os.close(master)
    return code, b"".join(chunks).decode("utf-8", errors="replace")


def test_run_on_a_terminal_prints_no_qpoases_banner(tmp_path: Path) -> None:
    # a wall in the way makes stage 1 infeasible: the relaxed (qpOASES) stage runs too
    program = tmp_path / "blocked.task"
    program.write_text("reach [0.5, 0.0, 0.3] wall y >= 0.2\n")
    args = [
        "run",
        str(program),
        "--perception",
        "truth",
        "--no-video",
        "--duration",
        "1.0",
        "--ignore-lint",
    ]  # fmt: skip (lint: the target is behind the wall, L309)
    code, out = _on_a_terminal([*args, "--backend", "qpoases", "--out", "out"], tmp_path)
    assert code in (0, 1), out
    assert "rtask run" in out and "outcome" in out  # the terminal did receive the output
    assert "qpOASES" not in out and "Lesser General Public License" not in out, out
