"""`rtask explain`: the compiled problem with DSL spans, and one cycle of a run."""

from __future__ import annotations

import itertools
import json
import re
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from reactive_dsl.cli import app
from reactive_dsl.language import check

from .conftest import CASE_STUDY, ROOT

runner = CliRunner()


def _explain(*args: str, input: str | None = None):
    return runner.invoke(app, ["explain", *args], input=input, env={"COLUMNS": "160"})


def _json(output: str) -> dict:
    # in-process, CasADi's qpOASES banner reaches the captured stdout (a real run's fd 1 is
    # silenced around it): the JSON document starts at its first line
    lines = output.splitlines()
    return json.loads("\n".join(lines[lines.index("{") :]))


def _case_study():
    program, _ = check(CASE_STUDY.read_text(), str(CASE_STUDY))
    return program


def test_text_names_every_modifier_with_its_span() -> None:
    res = _explain(str(CASE_STUDY))
    assert res.exit_code == 0, res.output
    program = _case_study()
    lines = res.output.splitlines()
    for m in program.instruction.modifiers:
        where = f"{m.span.line}:{m.span.column}"
        text = program.source[m.span.start : m.span.end]
        row = [ln for ln in lines if re.match(rf"\s*{m.kind}\s+{where}\s", ln)]
        assert row, f"no row for `{m.kind}` at {where}:\n{res.output}"
        assert text in row[0]
    # families keep their frames and rows; names with brackets are not eaten as markup
    assert "wall y>=0.2 [tcp]" in res.output and "wall y>=0.2 [elbow]" in res.output
    assert "box on u (7)" in res.output and "hard" in res.output and "relaxable" in res.output


def test_json_lists_families_rows_and_spans() -> None:
    res = _explain(str(CASE_STUDY), "--format", "json")
    assert res.exit_code == 0, res.output
    info = _json(res.output)
    program = _case_study()
    kinds = [(m["kind"], m["span"]["line"], m["span"]["column"]) for m in info["modifiers"]]
    assert kinds == [(m.kind, m.span.line, m.span.column) for m in program.instruction.modifiers]
    fams = {f["name"]: f for f in info["families"]}
    wall = fams["wall y>=0.2 [elbow]"]
    assert wall["frames"] == ["elbow"] and wall["text"] == "wall y >= 0.2 m"
    assert wall["span"]["line"] == program.instruction.span.line and wall["hard"] is False
    assert wall["parameters"]["robust_position_error_m"] == 0.001
    assert fams["keep_visible"]["rows"]["count"] == 2
    assert fams["torque limits"]["hard"] is True and fams["torque limits"]["span"] is None
    # the rows tile the QP exactly
    rows = sorted((f["rows"]["start"], f["rows"]["stop"]) for f in info["families"]
                  if f["rows"] and f["rows"].get("count"))  # fmt: skip
    assert rows[0][0] == 0 and rows[-1][1] == info["qp"]["rows"]
    assert all(a[1] == b[0] for a, b in itertools.pairwise(rows))
    wall_mod = next(m for m in info["modifiers"] if m["kind"] == "wall")
    assert wall_mod["compiles_to"] == ["wall y>=0.2 [tcp]", "wall y>=0.2 [elbow]"]
    assert [o["name"] for o in info["objectives"]] == ["task tracking", "minimum joint velocity"]


def test_cycle_names_the_modifier_that_limited_the_motion(short_run) -> None:
    trace = short_run.trace
    tc = short_run.result.interpreter.tc
    dsl_rows = np.zeros(tc.qp.m, dtype=bool)
    for lay in tc.qp.blocks:
        dsl_rows[lay.start : lay.stop] = lay.tag.span is not None
    limited = np.flatnonzero(trace["active"][:, dsl_rows].any(axis=1))
    assert limited.size, "the push should bring a wall or keep_visible row to its bound"
    k = int(limited[0])
    res = _explain(str(CASE_STUDY), "--trace", str(short_run.out), "--cycle", str(k), "-f", "json")
    assert res.exit_code == 0, res.output
    info = _json(res.output)
    assert info["cycle"] == k and info["status"] in ("optimal", "relaxed", "fallback")
    active = trace["active"][k]
    expected = {
        lay.name
        for lay in tc.qp.blocks
        if lay.tag.span is not None and active[lay.start : lay.stop].any()
    }
    assert {b["name"] for b in info["limited_by"]} == expected
    line = _case_study().instruction.span.line
    assert all(b["span"]["line"] == line and b["text"] for b in info["limited_by"])
    text = _explain(str(CASE_STUDY), "--trace", str(short_run.out), "--cycle", str(k))
    assert text.exit_code == 0, text.output
    assert f"cycle {k} of {len(trace['t'])}" in text.output
    assert "limited by the program" in text.output


def test_quiet_cycle_says_nothing_limited(short_run) -> None:
    res = _explain(str(CASE_STUDY), "--trace", str(short_run.out), "--cycle", "0")
    assert res.exit_code == 0, res.output
    assert "cycle 0 of" in res.output and "QP rows at cycle 0" in res.output


def test_bad_input_exits_2(short_run, tmp_path: Path) -> None:
    n = len(short_run.trace["t"])
    out = str(short_run.out)
    cases = [
        ([str(tmp_path / "missing.task")], "cannot read"),
        (["-"], "error"),  # stdin holds a syntax error
        ([str(CASE_STUDY), "--trace", out, "--cycle", str(n)], "not in the trace"),
        ([str(CASE_STUDY), "--trace", out, "--cycle", "-1"], "not in the trace"),
        ([str(CASE_STUDY), "--trace", str(tmp_path), "--cycle", "0"], "cannot read the trace"),
        ([str(CASE_STUDY), "--cycle", "3"], "go together"),
        ([str(ROOT / "programs" / "reach_point.task"), "--trace", out, "--cycle", "0"],
         "not recorded with this program"),
    ]  # fmt: skip
    for args, message in cases:
        res = _explain(*args, input="reach [0.5, 0.1\n")
        assert res.exit_code == 2, (args, res.output)
        assert message in res.output, (args, res.output)
