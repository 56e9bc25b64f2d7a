"""`rtask lsp` over a pipe: the whole session an editor has with it, message by message."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.lsp.client import Client

ROOT = Path(__file__).resolve().parents[2]
IIWA = ROOT / "examples" / "robots" / "iiwa14_scene.xml"


@pytest.fixture
def client(tmp_path: Path) -> Iterator[Client]:
    c = Client(cwd=tmp_path)
    try:
        yield c
    finally:
        c.kill()


def _cli_json(tmp_path: Path, command: str, text: str) -> list[dict]:
    """What `rtask check/lint --format json` says about ``text``."""
    f = tmp_path / "cli.task"
    f.write_text(text, encoding="utf-8")
    out = subprocess.run(
        [sys.executable, "-m", "reactive_dsl.cli", command, "--format", "json", str(f)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )
    return json.loads(out.stdout)["diagnostics"]


def _same(lsp_diag: dict, cli_diag: dict) -> None:
    """The editor shows the command line's code, span (0-based there) and hint."""
    assert lsp_diag["code"] == cli_diag["code"]
    r = lsp_diag["range"]
    assert (r["start"]["line"] + 1, r["start"]["character"] + 1) == (
        cli_diag["line"],
        cli_diag["column"],
    )
    assert (r["end"]["line"] + 1, r["end"]["character"] + 1) == (
        cli_diag["end_line"],
        cli_diag["end_column"],
    )
    assert lsp_diag["message"].split("\nhint: ")[0] == cli_diag["message"]
    assert lsp_diag["data"]["hint"] == cli_diag["hint"]
    if cli_diag["hint"]:
        assert lsp_diag["message"].endswith("hint: " + cli_diag["hint"])
    assert lsp_diag["severity"] == (1 if cli_diag["severity"] == "error" else 2)
    assert lsp_diag["source"] == "rtask"


def test_a_whole_editor_session(client: Client, tmp_path: Path) -> None:
    init = client.initialize(tmp_path)
    caps = init["capabilities"]
    assert caps["completionProvider"] and caps["hoverProvider"]
    assert caps["documentFormattingProvider"] and caps["codeActionProvider"]
    assert init["serverInfo"]["name"] == "rtask"

    # A typo, on the second line: the same diagnostic as `rtask check`.
    uri = (tmp_path / "typo.task").as_uri()
    text = "# approach\ngrasp orange keep_visable wall y>=0.2 compliant\n"
    published = client.open(uri, text)
    (diag,) = published["diagnostics"]
    (cli,) = _cli_json(tmp_path, "check", text)
    assert cli["code"] == "E104"
    _same(diag, cli)

    # The quick fix from its "did you mean" hint.
    actions = client.request(
        "textDocument/codeAction",
        {
            "textDocument": {"uri": uri},
            "range": diag["range"],
            "context": {"diagnostics": [diag]},
        },
    )
    (action,) = actions
    assert action["kind"] == "quickfix"
    (edit,) = action["edit"]["changes"][uri]
    assert edit["newText"] == "keep_visible"
    assert edit["range"] == diag["range"]

    # The user applies it: no more diagnostics.
    fixed = text.replace("keep_visable", "keep_visible")
    client.notify(
        "textDocument/didChange",
        {"textDocument": {"uri": uri, "version": 2}, "contentChanges": [{"text": fixed}]},
    )
    assert client.wait_notification("textDocument/publishDiagnostics", uri)["diagnostics"] == []

    # Completion after a modifier's number offers that modifier's units, not others.
    partial = "reach orange speed <= 0.3 "
    client.notify(
        "textDocument/didChange",
        {"textDocument": {"uri": uri, "version": 3}, "contentChanges": [{"text": partial}]},
    )
    client.wait_notification("textDocument/publishDiagnostics", uri)  # E102: ends too early
    items = client.request(
        "textDocument/completion",
        {"textDocument": {"uri": uri}, "position": {"line": 0, "character": len(partial)}},
    )["items"]
    labels = [i["label"] for i in items]
    assert {"m/s", "cm/s", "mm/s"} <= set(labels)
    assert "kg" not in labels and "px" not in labels
    assert "speed" not in labels  # given once already (E205)
    assert {"wall", "keep_visible", "timeout"} <= set(labels)

    # Hover on a modifier: its meaning, default, unit and equation.
    client.notify(
        "textDocument/didChange",
        {"textDocument": {"uri": uri, "version": 4}, "contentChanges": [{"text": fixed}]},
    )
    client.wait_notification("textDocument/publishDiagnostics", uri)
    col = fixed.split("\n")[1].index("compliant") + 3
    hov = client.request(
        "textDocument/hover",
        {"textDocument": {"uri": uri}, "position": {"line": 1, "character": col}},
    )
    md = hov["contents"]["value"]
    assert "compliant [mass] [damping]" in md
    assert "eqs. 13–14" in md and "M⁻¹" in md
    assert "| mass | `kg`, `g` | `kg` | 1 kg |" in md
    assert "| damping | `N*s/m` | `N*s/m` | 20 N*s/m |" in md
    assert hov["range"]["start"] == {"line": 1, "character": col - 3}

    # Formatting through `fmt`.
    messy = "reach   orange\n  speed 0.3   tolerance 0.005\n"
    client.notify(
        "textDocument/didChange",
        {"textDocument": {"uri": uri, "version": 5}, "contentChanges": [{"text": messy}]},
    )
    client.wait_notification("textDocument/publishDiagnostics", uri)
    edits = client.request(
        "textDocument/formatting",
        {"textDocument": {"uri": uri}, "options": {"tabSize": 4, "insertSpaces": True}},
    )
    (edit,) = edits
    assert edit["newText"] == "reach orange speed <= 0.3 m/s tolerance 5 mm\n"
    assert edit["range"]["start"] == {"line": 0, "character": 0}
    assert edit["range"]["end"] == {"line": 2, "character": 0}

    assert client.close() == 0


def test_lint_runs_against_the_bundled_robot(client: Client, tmp_path: Path) -> None:
    client.initialize(tmp_path)
    uri = (tmp_path / "frames.task").as_uri()
    text = "reach orange\n  wall z >= 0.1 for tcp, elbw\n  wall y >= 0.2 wall y >= 0.1\n"
    got = client.open(uri, text)["diagnostics"]
    cli = _cli_json(tmp_path, "lint", text)
    assert [d["code"] for d in cli] == ["L315", "L301"]
    assert len(got) == len(cli)
    for lsp_d, cli_d in zip(got, cli, strict=True):
        _same(lsp_d, cli_d)
    # L315's hint names a frame: the fix replaces only the misspelt word inside the wall.
    actions = client.request(
        "textDocument/codeAction",
        {"textDocument": {"uri": uri}, "range": got[0]["range"], "context": {"diagnostics": []}},
    )
    (edit,) = actions[0]["edit"]["changes"][uri]
    assert edit["newText"] == "elbow"
    col = text.split("\n")[1].index("elbw")
    assert edit["range"] == {
        "start": {"line": 1, "character": col},
        "end": {"line": 1, "character": col + 4},
    }
    # Frames and objects complete from the robot and scene.
    items = client.request(
        "textDocument/completion",
        {"textDocument": {"uri": uri}, "position": {"line": 1, "character": col}},
    )["items"]
    assert {i["label"] for i in items} == {"tcp", "elbow", "camera"}
    items = client.request(
        "textDocument/completion",
        {"textDocument": {"uri": uri}, "position": {"line": 0, "character": 6}},
    )["items"]
    assert {"orange", "object", "["} <= {i["label"] for i in items}
    assert client.close() == 0


def _camera_less_arm(where: Path) -> Path:
    """A copy of the example iiwa whose sidecar names no camera (the arm has none of that name)."""
    arm = where / "myarm.xml"
    shutil.copy(IIWA, arm)
    (where / "myarm.robot.toml").write_text('[frames]\ntcp = "tcp"\nelbow = "elbow"\n')
    return arm


def test_lint_uses_the_workspace_robot(client: Client, tmp_path: Path) -> None:
    _camera_less_arm(tmp_path)
    client.initialize(tmp_path)
    uri = (tmp_path / "see.task").as_uri()
    text = "reach orange keep_visible\n"
    got = client.open(uri, text)["diagnostics"]
    assert [d["code"] for d in got] == ["L314"]  # the bundled arm has a camera: clean there
    assert client.close() == 0


def test_lint_uses_the_robot_in_initialization_options(client: Client, tmp_path: Path) -> None:
    arms = tmp_path / "arms"
    arms.mkdir()
    _camera_less_arm(arms)
    client.initialize(tmp_path, {"robot": "arms/myarm.xml"})
    got = client.open((tmp_path / "a.task").as_uri(), "reach orange keep_visible\n")
    assert [d["code"] for d in got["diagnostics"]] == ["L314"]
    assert client.close() == 0


def test_a_robot_that_cannot_load_is_said_and_check_goes_on(client: Client, tmp_path: Path) -> None:
    client.initialize(tmp_path, {"robot": "missing.xml"})
    uri = (tmp_path / "a.task").as_uri()
    got = client.open(uri, "reach orange speed <= 300\n")
    # Only the robot-free rules run (L303), and the user is told why the others do not.
    assert [d["code"] for d in got["diagnostics"]] == ["L303"]
    shown = client.wait_notification("window/showMessage")
    assert shown["type"] == 1 and "missing.xml" in shown["message"]
    assert client.close() == 0


def test_positions_count_utf16_units(client: Client, tmp_path: Path) -> None:
    client.initialize(tmp_path)
    uri = (tmp_path / "u.task").as_uri()
    # An orange emoji is one character but two UTF-16 units: the range ends two units later.
    text = "# 🍊 first\nreach orange 🍊\n"
    (diag,) = client.open(uri, text)["diagnostics"]
    (cli,) = _cli_json(tmp_path, "check", text)
    assert diag["code"] == cli["code"] == "E100"
    assert (cli["column"], cli["end_column"]) == (14, 15)
    assert diag["range"] == {
        "start": {"line": 1, "character": 13},
        "end": {"line": 1, "character": 15},
    }
    hov = client.request(
        "textDocument/hover",
        {"textDocument": {"uri": uri}, "position": {"line": 1, "character": 8}},
    )
    assert hov["contents"]["value"].startswith("`orange`: scene object at rest at (")
    assert hov["range"] == {
        "start": {"line": 1, "character": 6},
        "end": {"line": 1, "character": 12},
    }
    assert client.close() == 0
