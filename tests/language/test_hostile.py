"""A program never executes code: hostile texts are tokenised and rejected (or accepted as
plain names), never evaluated, imported, formatted as templates or run as commands."""

from __future__ import annotations

import builtins
import importlib
import os
import re
import subprocess
from pathlib import Path

import pytest
from typer.testing import CliRunner

from reactive_dsl.cli import app
from reactive_dsl.language import check, format_program, parse
from reactive_dsl.language.grammar import parser
from reactive_dsl.lint import lint

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "reactive_dsl"
MARK = "pwned_by_task_text"


def hostile_texts(sentinel: Path) -> list[str]:
    """Texts that would create ``sentinel`` (or import/evaluate MARK) if anything ran them."""
    cmd = f"touch {sentinel}"
    py = f"__import__('os').system('{cmd}')"
    return [
        py,
        f"reach {py}",
        f"reach orange {py}",
        f"reach [{py}, 0, 0]",
        f"reach orange wall y >= {py}",
        f'reach orange timeout eval("{py}")',
        f"reach orange exec('import {MARK}')",
        f"import {MARK}",
        f"from {MARK} import *",
        f"reach __import__ ('{MARK}')",
        f"reach orange; {py}",
        f"reach orange\n{py}",
        f"reach orange && {cmd}",
        f"reach orange | {cmd}",
        f"reach $({cmd})",
        f"reach `{cmd}`",
        f'reach "{{{py}}}"',
        f"reach f'{{{py}}}'",
        "reach {0.__class__.__mro__[1].__subclasses__()}",
        "reach orange %s%s%s%n %x",
        "reach {{7*7}} ${7*7} #{7*7}",
        f"reach orange speed <= (lambda: {py})()",
        "reach ../../../../etc/passwd",
        "reach /etc/passwd",
        "reach file:///etc/passwd",
        "reach orange wall y >= 0.2 for ../../etc/shadow",
        f"!!python/object/apply:os.system ['{cmd}']",
        f"reach orange robust 1e9999999999 {py}",
        f"reach orange compliant {MARK}",
        f"reach orange tolerance 5 {MARK}",
        f"# {py}\nreach orange  # {MARK} {{0}} %s\n",
    ]


#: Python-looking names are plain object and frame names, never looked up.
HARMLESS_NAMES = [
    "reach __import__",
    "reach eval keep_visible",
    "track __builtins__",
    "grasp os wall y >= 0.2 m for __class__, __globals__",
    f"reach {MARK}",
]


@pytest.fixture
def spy(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Record every eval/exec/compile/import/os.system/subprocess call made from now on."""
    parser()  # Lark evaluates escapes in the grammar's own literals when it first loads it
    calls: list[str] = []

    def recording(name: str, real):
        def wrapper(*args, **kwargs):
            # The first argument is the code or the module name; the rest are namespaces.
            calls.append(f"{name}({args[0] if args else ''!r:.300})")
            return real(*args, **kwargs)

        return wrapper

    for name in ("eval", "exec", "compile", "__import__"):
        monkeypatch.setattr(builtins, name, recording(name, getattr(builtins, name)))
    monkeypatch.setattr(
        importlib, "import_module", recording("import_module", importlib.import_module)
    )

    def forbidden(name: str):
        def refuse(*args, **kwargs):
            calls.append(f"{name}({args[0] if args else ''!r:.300})")
            raise AssertionError(f"{name} called while handling a program")

        return refuse

    monkeypatch.setattr(os, "system", forbidden("os.system"))
    monkeypatch.setattr(os, "popen", forbidden("os.popen"))
    monkeypatch.setattr(subprocess, "Popen", forbidden("subprocess.Popen"))
    return calls


def test_hostile_programs_never_run(tmp_path: Path, spy: list[str]) -> None:
    sentinel = tmp_path / "sentinel"
    runner = CliRunner()
    for text in hostile_texts(sentinel):
        program, diagnostics = check(text)
        if program is None:
            assert diagnostics and diagnostics[0].is_error, text
            for d in diagnostics:
                d.render(text, "hostile.task")
        else:
            lint(program)
            assert parse(format_program(program)).content() == program.content()
        for command in (["check"], ["lint"], ["fmt"], ["check", "-f", "json"]):
            result = runner.invoke(app, [*command, "-"], input=text)
            assert result.exit_code in (0, 1, 2), (text, result.output)
            assert result.exception is None or isinstance(result.exception, SystemExit)
    assert not sentinel.exists()
    assert not any(MARK in call or str(sentinel) in call for call in spy), spy
    assert not any(c.startswith(("os.", "subprocess.")) for c in spy), spy


def test_python_looking_names_are_just_names(spy: list[str]) -> None:
    for text in HARMLESS_NAMES:
        program = parse(text)
        assert format_program(program).strip() == text
    assert parse("reach __import__").instruction.target.name == "__import__"
    assert not any(MARK in call for call in spy), spy


def test_comments_and_names_are_not_templates() -> None:
    text = "# {0.__class__} %s %(x)s {{7*7}} [bold]x[/bold] :smile: \\n\nreach orange\n"
    assert format_program(parse(text)) == text
    result = CliRunner().invoke(app, ["fmt", "-"], input=text)
    assert (result.exit_code, result.stdout) == (0, text)
    bad = "reach orange [/bold] {0} %s :smile:\n"
    result = CliRunner().invoke(app, ["check", "-"], input=bad)
    assert result.exit_code == 2
    assert "   1 | reach orange [/bold] {0} %s :smile:" in result.stdout


# the source itself ---------------------------------------------------------------------------

_DANGEROUS = re.compile(
    r"(?<![\w.])(eval|exec|compile|__import__|execfile)\s*\("
    r"|\bimportlib\b|\bimport_module\b|\bpickle\b|\bmarshal\b|\bshelve\b|\bsubprocess\b"
    r"|\bos\.(system|popen|exec\w*|spawn\w*)\b|\bliteral_eval\b"
)
_FILE_ACCESS = re.compile(r"(?<![\w.])open\s*\(|\.read_(text|bytes)\s*\(|\.write_(text|bytes)\s*\(")


def _sources(folder: Path) -> list[Path]:
    files = sorted(folder.rglob("*.py"))
    assert files
    return files


@pytest.mark.parametrize("folder", ["language", "lint"])
def test_language_and_lint_have_no_eval_exec_or_dynamic_import(folder: str) -> None:
    hits = [
        f"{path.relative_to(ROOT)}:{n}: {line.strip()}"
        for path in _sources(PACKAGE / folder)
        for n, line in enumerate(path.read_text("utf-8").splitlines(), 1)
        if _DANGEROUS.search(line.split("#", 1)[0])
    ]
    assert hits == []


def test_the_language_reads_no_file_but_its_grammar() -> None:
    hits = [
        (path.name, line.strip())
        for path in _sources(PACKAGE / "language")
        for line in path.read_text("utf-8").splitlines()
        if _FILE_ACCESS.search(line.split("#", 1)[0])
    ]
    assert hits == [("grammar.py", 'grammar_path().read_text(encoding="utf-8"),')]


def test_the_scanner_would_catch_what_it_looks_for() -> None:
    for line in [
        "eval(text)",
        "x = exec (code)",
        "import importlib",
        "__import__(name)",
        "os.system(cmd)",
        "from subprocess import run",
        "ast.literal_eval(s)",
    ]:
        assert _DANGEROUS.search(line), line
    for line in ["re.compile(r'x')", "self.evaluate(x)", "execute_plan()", "interpreter"]:
        assert not _DANGEROUS.search(line), line


def test_the_spy_would_see_code_run(tmp_path: Path, spy: list[str]) -> None:
    eval(f"'{MARK}'")  # what a language that evaluated its input would do
    __import__("json")
    assert any(MARK in call for call in spy)
    assert "__import__('json')" in spy
    with pytest.raises(AssertionError):
        os.system(f"touch {tmp_path / 'x'}")
    assert not (tmp_path / "x").exists()
