"""`rtask check/lint/fmt` as a user (or a tool reading JSON and exit codes) sees them.

Exit codes (DESIGN.md): 0 ok; 1 lint found errors / `fmt --check` would change a file; 2 bad
input (syntax, type, usage, unreadable or missing file).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from reactive_dsl import __version__
from reactive_dsl.cli import app, check_source, decode_source
from reactive_dsl.language import CODES, MAX_SOURCE_CHARS

ROOT = Path(__file__).resolve().parents[2]
GOOD = sorted((ROOT / "programs").glob("*.task"))
BAD = sorted((ROOT / "programs" / "bad").glob("*.task"))
BAD_E = [p for p in BAD if p.name.startswith("e")]
BAD_L = [p for p in BAD if p.name.startswith("l")]
CONTRACT_KEYS = {
    "file",
    "severity",
    "code",
    "message",
    "line",
    "column",
    "end_line",
    "end_column",
    "hint",
}
EXPECT = re.compile(r"^# expect: ([EL]\d{3}) at (\d+):(\d+)")


def run(*args: str | Path, stdin: str | bytes | None = None) -> tuple[int, str]:
    result = CliRunner().invoke(app, [str(a) for a in args], input=stdin)
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result.exit_code, result.output


def diagnostics(output: str) -> list[dict]:
    payload = json.loads(output)
    assert set(payload) == {"diagnostics"}
    for d in payload["diagnostics"]:
        assert set(d) == CONTRACT_KEYS
        assert d["severity"] in ("error", "warning")
        assert d["code"] in CODES
        assert isinstance(d["message"], str) and d["message"]
        assert d["hint"] is None or isinstance(d["hint"], str)
        for key in ("line", "column", "end_line", "end_column"):
            assert isinstance(d[key], int) and d[key] >= 1
        assert (d["end_line"], d["end_column"]) >= (d["line"], d["column"])
    return payload["diagnostics"]


def expected(path: Path) -> tuple[str, int, int]:
    match = EXPECT.match(path.read_bytes().decode("utf-8", "replace"))
    assert match, path
    return match.group(1), int(match.group(2)), int(match.group(3))


# check -------------------------------------------------------------------------------------


def test_check_good_programs_exit_0_and_say_ok() -> None:
    code, out = run("check", *GOOD)
    assert code == 0, out
    for path in GOOD:
        assert f"{path}: ok" in out
    assert "error" not in out


def test_check_json_of_clean_programs_is_an_empty_list() -> None:
    code, out = run("check", "--format", "json", *GOOD)
    assert code == 0
    assert json.loads(out) == {"diagnostics": []}


@pytest.mark.parametrize("path", BAD_E, ids=lambda p: p.name)
def test_check_bad_program_exits_2_with_its_code_in_json(path: Path) -> None:
    code, out = run("check", "-f", "json", path)
    assert code == 2
    want, line, column = expected(path)
    found = diagnostics(out)
    assert [(d["code"], d["line"], d["column"]) for d in found] == [(want, line, column)]
    assert found[0]["severity"] == "error"


def test_check_text_shows_position_source_caret_and_hint() -> None:
    path = ROOT / "programs" / "bad" / "e104_unknown_modifier.task"
    code, out = run("check", path)
    assert code == 2
    assert out.splitlines() == [
        f"{path}:2:14: error[E104]: unknown modifier `keep_visable`",
        "   2 | grasp orange keep_visable wall y>=0.2 compliant",
        "     |              ^^^^^^^^^^^^",
        "     = hint: did you mean `keep_visible`?",
        "1 error(s), 0 warning(s)",
    ]


def test_check_reports_every_file_and_fails_if_any_is_bad() -> None:
    bad = ROOT / "programs" / "bad" / "e201_unknown_unit.task"
    code, out = run("check", GOOD[0], bad, GOOD[1])
    assert code == 2
    assert f"{GOOD[0]}: ok" in out and f"{GOOD[1]}: ok" in out
    assert f"{bad}:2:26: error[E201]" in out


def test_json_lists_diagnostics_of_every_file_in_argument_order() -> None:
    first = ROOT / "programs" / "bad" / "e203_value_out_of_range.task"
    second = ROOT / "programs" / "bad" / "e101_unexpected_token.task"
    code, out = run("check", "-f", "json", first, GOOD[0], second)
    assert code == 2
    assert [d["code"] for d in diagnostics(out)] == ["E203", "E101"]


def test_check_does_not_run_lint() -> None:
    code, out = run(
        "check", "-f", "json", ROOT / "programs" / "bad" / "l303_speed_implausible.task"
    )
    assert (code, diagnostics(out)) == (0, [])


def test_source_text_is_printed_literally_not_as_markup() -> None:
    code, out = run("check", "-", stdin="reach orange [/bold] :warning:")
    assert code == 2
    assert "   1 | reach orange [/bold] :warning:" in out


# bad input of every kind: exit 2 --------------------------------------------------------------


@pytest.mark.parametrize("command", ["check", "lint", "fmt"])
def test_missing_file_is_bad_input(command: str, tmp_path: Path) -> None:
    missing = tmp_path / "missing.task"
    code, out = run(command, missing)
    assert code == 2
    assert f"{missing}:1:1: error[E112]: cannot read `{missing}`: No such file or directory" in out


def test_directory_and_missing_file_in_json(tmp_path: Path) -> None:
    code, out = run("lint", "-f", "json", tmp_path, tmp_path / "nope.task")
    assert code == 2
    found = diagnostics(out)
    assert [d["code"] for d in found] == ["E112", "E112"]
    assert "Is a directory" in found[0]["message"]


def test_not_utf8_is_bad_input(tmp_path: Path) -> None:
    path = tmp_path / "latin1.task"
    path.write_bytes("reach orange # café\n".encode("latin-1"))
    code, out = run("check", "-f", "json", path)
    assert code == 2
    (d,) = diagnostics(out)
    assert (d["code"], d["line"], d["column"]) == ("E111", 1, 19)
    assert d["message"] == "byte 0xe9 at offset 18 is not valid UTF-8"


def test_oversized_input_is_bad_input(tmp_path: Path) -> None:
    path = tmp_path / "huge.task"
    path.write_text("reach orange\n" + "# padding\n" * (MAX_SOURCE_CHARS // 10 + 1), "utf-8")
    code, out = run("check", "-f", "json", path)
    assert code == 2
    (d,) = diagnostics(out)
    assert d["code"] == "E110"
    assert str(MAX_SOURCE_CHARS) in d["message"]


def test_byte_order_mark_is_ignored(tmp_path: Path) -> None:
    path = tmp_path / "bom.task"
    path.write_bytes(b"\xef\xbb\xbfreach orange\n")
    assert run("check", path)[0] == 0


@pytest.mark.parametrize(
    "args",
    [
        [],
        ["check"],
        ["lint"],
        ["fmt"],
        ["check", "--format", "xml", "programs/minimal.task"],
        ["check", "--no-such-option", "programs/minimal.task"],
        ["no-such-command"],
    ],
    ids=["no-command", "check", "lint", "fmt", "bad-format", "bad-option", "bad-command"],
)
def test_usage_errors_exit_2(args: list[str]) -> None:
    assert run(*args)[0] == 2


# lint --------------------------------------------------------------------------------------


def test_lint_good_programs_exit_0() -> None:
    code, out = run("lint", "-f", "json", *GOOD)
    assert (code, diagnostics(out)) == (0, [])


@pytest.mark.parametrize("path", BAD_L, ids=lambda p: p.name)
def test_lint_finding_and_exit_code(path: Path) -> None:
    want, line, column = expected(path)
    code, out = run("lint", "--format", "json", path)
    (d,) = diagnostics(out)
    assert (d["code"], d["line"], d["column"]) == (want, line, column)
    assert d["severity"] == CODES[want].severity
    # A lint error fails the lint (1); warnings alone do not.
    assert code == (1 if d["severity"] == "error" else 0)


def test_lint_text_counts_warnings() -> None:
    code, out = run("lint", ROOT / "programs" / "bad" / "l306_robust_without_constraint.task")
    assert code == 0
    assert "warning[L306]" in out
    assert out.rstrip().endswith("0 error(s), 1 warning(s)")


def test_lint_of_a_program_that_does_not_check_is_bad_input() -> None:
    code, out = run("lint", "-f", "json", ROOT / "programs" / "bad" / "e202_wrong_dimension.task")
    assert code == 2
    assert [d["code"] for d in diagnostics(out)] == ["E202"]


def test_bad_input_outranks_lint_errors() -> None:
    lint_error = ROOT / "programs" / "bad" / "l303_speed_implausible.task"
    bad = ROOT / "programs" / "bad" / "e205_repeated_modifier.task"
    assert run("lint", lint_error, bad)[0] == 2


# stdin -------------------------------------------------------------------------------------


def test_dash_reads_stdin_for_check_and_lint() -> None:
    code, out = run("check", "-", stdin="grasp orange keep_visible wall y>=0.2 compliant\n")
    assert (code, out.strip()) == (0, "<stdin>: ok")
    code, out = run("check", "-", stdin="grasp orange keep_visable")
    assert code == 2
    assert out.startswith("<stdin>:1:14: error[E104]: unknown modifier `keep_visable`")
    code, out = run("lint", "-f", "json", "-", stdin="reach orange speed <= 300")
    assert code == 1
    assert [d["code"] for d in diagnostics(out)] == ["L303"]


def test_stdin_that_is_not_utf8() -> None:
    code, out = run("check", "-f", "json", "-", stdin=b"reach \xff")
    assert code == 2
    assert [d["code"] for d in diagnostics(out)] == ["E111"]


def test_empty_stdin_is_an_empty_program() -> None:
    code, out = run("check", "-f", "json", "-", stdin="")
    assert code == 2
    assert [d["code"] for d in diagnostics(out)] == ["E105"]


# fmt ---------------------------------------------------------------------------------------

MESSY = (
    "# keep me\ngrasp   orange keep_visible 20px\n  wall y>=20cm  for tcp,elbow   compliant 1 kg\n"
)
CANONICAL = "# keep me\ngrasp orange keep_visible wall y >= 0.2 m compliant\n"


def test_fmt_rewrites_in_place_and_is_then_stable(tmp_path: Path) -> None:
    path = tmp_path / "p.task"
    path.write_text(MESSY, "utf-8")
    code, out = run("fmt", path)
    assert code == 0
    assert out.strip() == f"reformatted {path}"
    assert path.read_text("utf-8") == CANONICAL
    code, out = run("fmt", path)
    assert (code, out) == (0, "")
    assert run("fmt", "--check", path)[0] == 0


def test_fmt_check_writes_nothing_and_exits_1(tmp_path: Path) -> None:
    path = tmp_path / "p.task"
    path.write_text(MESSY, "utf-8")
    code, out = run("fmt", "--check", path, ROOT / "programs" / "minimal.task")
    assert code == 1
    assert out.strip() == f"would reformat {path}"
    assert path.read_text("utf-8") == MESSY


def test_fmt_of_a_bad_program_exits_2_and_leaves_it_alone(tmp_path: Path) -> None:
    path = tmp_path / "p.task"
    text = "reach orange timeout 5 mm\n"
    path.write_text(text, "utf-8")
    for args in (["fmt", path], ["fmt", "--check", path]):
        code, out = run(*args)
        assert code == 2
        assert f"{path}:1:22: error[E202]" in out
    assert path.read_text("utf-8") == text


def test_fmt_stdin_prints_the_canonical_text() -> None:
    code, out = run("fmt", "-", stdin=MESSY)
    assert (code, out) == (0, CANONICAL)
    code, out = run("fmt", "--check", "-", stdin=CANONICAL)
    assert (code, out) == (0, "")
    code, out = run("fmt", "--check", "-", stdin=MESSY)
    assert (code, out.strip()) == (1, "would reformat <stdin>")


def test_fmt_prints_file_names_literally(tmp_path: Path) -> None:
    folder = tmp_path / "a[/b]"
    folder.mkdir(parents=True)  # `a[` and `b]`: the name holds the closing tag `[/b]`
    path = folder / "[bold]x.task"
    path.write_text("reach  orange\n", "utf-8")
    code, out = run("fmt", "--check", path)
    assert (code, out.strip()) == (1, f"would reformat {path}")
    code, out = run("fmt", path)
    assert (code, out.strip()) == (0, f"reformatted {path}")


def test_fmt_that_cannot_write_is_bad_input(tmp_path: Path, monkeypatch) -> None:
    path = tmp_path / "p.task"
    path.write_text(MESSY, "utf-8")

    def refuse(self: Path, *args: object, **kwargs: object) -> int:
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "write_text", refuse)
    code, out = run("fmt", path)
    assert code == 2
    assert f"cannot write `{path}`: Permission denied" in out


# version and the real entry point ----------------------------------------------------------


def test_version() -> None:
    assert run("--version") == (0, f"rtask {__version__}\n")


def _rtask(*args: str, stdin: bytes = b"") -> subprocess.CompletedProcess[bytes]:
    return subprocess.run(
        [sys.executable, "-m", "reactive_dsl.cli", *args],
        input=stdin,
        capture_output=True,
        cwd=ROOT,
        timeout=60,
        check=False,
    )


def test_real_process_exit_codes_and_streams() -> None:
    version = _rtask("--version")
    assert (version.returncode, version.stdout.decode()) == (0, f"rtask {__version__}\n")
    ok = _rtask("check", "programs/case_study.task")
    assert (ok.returncode, ok.stdout.decode().strip()) == (0, "programs/case_study.task: ok")
    bad = _rtask("lint", "-f", "json", "-", stdin=b"reach orange accel <= 1500\n")
    assert bad.returncode == 1
    assert [d["code"] for d in diagnostics(bad.stdout.decode())] == ["L304"]
    usage = _rtask("check", "--format", "yaml", "programs/minimal.task")
    assert usage.returncode == 2
    assert b"Traceback" not in usage.stderr


def test_real_process_survives_an_ascii_only_terminal() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "reactive_dsl.cli", "check", "-"],
        input="reach orange ²\n".encode(),
        capture_output=True,
        cwd=ROOT,
        timeout=60,
        check=False,
        env={**os.environ, "PYTHONIOENCODING": "ascii"},
    )
    assert proc.returncode == 2
    assert b"Traceback" not in proc.stderr
    assert b"error[E100]" in proc.stdout


def test_closed_stdin_is_bad_input_not_a_traceback() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "reactive_dsl.cli", "check", "-"],
        stdin=subprocess.DEVNULL,
        capture_output=True,
        cwd=ROOT,
        timeout=60,
        check=False,
        preexec_fn=lambda: os.close(0),
    )
    assert proc.returncode == 2
    assert b"Traceback" not in proc.stderr
    assert b"error[E112]: cannot read `-`: standard input is closed" in proc.stdout


def test_decode_source_is_what_check_reads() -> None:
    assert decode_source("p", b"\xef\xbb\xbfreach orange").text == "reach orange"
    bad = decode_source("p", b"reach \xc3")
    assert not bad.readable
    assert [d.code for d in check_source(bad)[1]] == ["E111"]
    program, found = check_source(decode_source("p", b"reach orange wall y >= 0.2"))
    assert program is not None and found == []
