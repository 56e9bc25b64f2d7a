"""The editor packaging: the TextMate grammar agrees with the Lark grammar, the VS Code folder
is complete, and the docs give the Neovim and Helix configuration."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from reactive_dsl.language.grammar import parser

ROOT = Path(__file__).resolve().parents[2]
VSCODE = ROOT / "editors" / "vscode"
TM = VSCODE / "syntaxes" / "task.tmLanguage.json"
LARK = ROOT / "grammar" / "task.lark"


def _lark_keywords() -> tuple[set[str], set[str], dict[str, str]]:
    """Actions and modifiers as the Lark grammar itself states them, and every literal terminal."""
    text = LARK.read_text(encoding="utf-8")
    literals = dict(re.findall(r'^([A-Z_]+): "([a-z_]+)"$', text, re.M))
    action_rule = re.search(r"^action: (.+)$", text, re.M).group(1)
    actions = {literals[t.strip()] for t in action_rule.split("|")}
    block = re.search(r"^modifier: (.+?)\n\n", text, re.M | re.S).group(1)
    firsts = re.findall(r"(?:^|\|)\s*([A-Z_]+)", block, re.M)
    modifiers = {literals[t] for t in firsts}
    return actions, modifiers, literals


def _alternatives(pattern: str) -> set[str]:
    inner = re.fullmatch(r"\\b\(\?:(.+)\)\\b", pattern).group(1)
    return set(inner.split("|"))


def test_textmate_grammar_is_json_and_its_keywords_are_the_lark_grammar_s() -> None:
    g = json.loads(TM.read_text(encoding="utf-8"))
    assert g["scopeName"] == "source.task"
    repo = g["repository"]
    actions, modifiers, literals = _lark_keywords()
    assert actions == {"reach", "grasp", "track"}  # the parse of the Lark file itself works
    assert _alternatives(repo["action"]["match"]) == actions
    assert _alternatives(repo["modifier"]["match"]) == modifiers
    # A unit is never a keyword: the quantity pattern excludes every reserved word.
    excluded = re.search(r"\(\?!\(\?:([a-z_|]+)\)\\b\)", repo["quantity"]["match"]).group(1)
    assert set(excluded.split("|")) == set(literals.values())
    for include in g["patterns"]:
        assert include["include"].removeprefix("#") in repo


def _rules(g: dict) -> list[tuple[re.Pattern[str], dict]]:
    out = []
    for include in g["patterns"]:
        rule = g["repository"][include["include"][1:]]
        for r in rule.get("patterns", [rule]):
            out.append((re.compile(r["match"]), r))
    return out


def _scan(line: str, rules: list[tuple[re.Pattern[str], dict]]) -> dict[int, str]:
    """TextMate's rule: at each point the earliest match wins, the first rule on a tie.

    Returns the scope at each character offset of ``line`` that a rule covered.
    """
    scopes: dict[int, str] = {}
    pos = 0
    while pos < len(line):
        best = None
        for rx, rule in rules:
            m = rx.search(line, pos)
            if m and m.end() > m.start() and (best is None or m.start() < best[0].start()):
                best = (m, rule)
        if best is None:
            break
        m, rule = best
        for i in range(m.start(), m.end()):
            scopes[i] = rule.get("name", "")
        for group, cap in rule.get("captures", {}).items():
            if m.group(int(group)) is not None:
                for i in range(m.start(int(group)), m.end(int(group))):
                    scopes[i] = cap["name"]
        pos = m.end()
    return scopes


def _expected_scope(tok, prev, in_unit: bool) -> str:
    t = tok.type
    if in_unit:
        return "support.constant.unit.task"
    if t in ("REACH", "GRASP", "TRACK"):
        return "keyword.control.action.task"
    if t in ("KEEP_VISIBLE", "WALL", "COMPLIANT", "ROBUST", "SPEED", "ACCEL", "TIMEOUT",
             "TOLERANCE"):  # fmt: skip
        return "keyword.other.modifier.task"
    if t == "NUMBER":
        return "constant.numeric.task"
    if t == "NAME" and prev is not None and prev.type == "WALL":
        return "variable.parameter.axis.task"
    if t in ("GE", "LE"):
        return "keyword.operator.comparison.task"
    if t == "OBJECT":
        return "constant.language.object.task"
    if t == "FOR":
        return "keyword.other.for.task"
    if t == "NAME":
        return "variable.other.name.task"
    return "punctuation"


SAMPLES = [p.read_text(encoding="utf-8") for p in sorted((ROOT / "programs").glob("*.task"))] + [
    "grasp object # the designated one\n  wall x <= 80cm for tcp, elbow,camera\n",
    "track [50 cm, -0.1, 4e-1] accel <= 1500 mm/s^2 timeout 1.5 min",
    "reach orange compliant 2 kg 30 N*s/m robust 8px 4 px/s 1 mm 1mm/s tolerance .5 mm",
    "reach orange timeout 5 keep_visible 20 px",  # `keep_visible` is no unit of `5`
]


@pytest.mark.parametrize("text", SAMPLES)
def test_the_textmate_grammar_scopes_each_program_as_the_parser_lexes_it(text: str) -> None:
    rules = _rules(json.loads(TM.read_text(encoding="utf-8")))
    starts = [0]
    for line in text.split("\n"):
        starts.append(starts[-1] + len(line) + 1)
    scans = [_scan(line, rules) for line in text.split("\n")]
    prev = None
    in_unit = False
    for tok in parser().lex(text):
        # A unit is the NAME after a number and what `*`, `/`, `^2` join to it.
        in_unit = tok.type in ("NAME", "STAR", "SLASH", "POWER") and (
            in_unit or (prev is not None and prev.type == "NUMBER" and tok.type == "NAME")
        )
        line = tok.line - 1
        got = scans[line].get(tok.start_pos - starts[line], "")
        want = _expected_scope(tok, prev, in_unit)
        assert got.startswith(want), (tok, got, want)
        prev = tok
    for i, line in enumerate(text.split("\n")):
        if "#" in line:
            assert scans[i][line.index("#")] == "comment.line.number-sign.task"


def test_the_vscode_extension_folder_is_complete() -> None:
    pkg = json.loads((VSCODE / "package.json").read_text(encoding="utf-8"))
    (lang,) = pkg["contributes"]["languages"]
    assert lang["extensions"] == [".task"]
    conf = json.loads((VSCODE / lang["configuration"]).read_text(encoding="utf-8"))
    assert conf["comments"]["lineComment"] == "#"
    (grammar,) = pkg["contributes"]["grammars"]
    assert (VSCODE / grammar["path"]).resolve() == TM
    assert grammar["scopeName"] == "source.task"
    assert pkg["activationEvents"] == ["onLanguage:task"]
    main = (VSCODE / pkg["main"]).read_text(encoding="utf-8")
    assert 'args: ["lsp"]' in main and "vscode-languageclient/node" in main
    assert "vscode-languageclient" in pkg["dependencies"]


@pytest.mark.skipif(shutil.which("node") is None, reason="node is not installed")
def test_the_vscode_extension_is_valid_javascript() -> None:
    subprocess.run(["node", "--check", str(VSCODE / "extension.js")], check=True)


def test_the_docs_configure_neovim_and_helix() -> None:
    text = (ROOT / "docs" / "editors.md").read_text(encoding="utf-8")
    assert "vim.lsp.config" in text and "languages.toml" in text
    assert text.count('"lsp"') >= 2  # both start `rtask lsp`
