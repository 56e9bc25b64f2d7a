"""What the language server computes, in-process (the protocol is tested in test_protocol)."""

from __future__ import annotations

from pathlib import Path

import pytest

from reactive_dsl.language import check
from reactive_dsl.language.grammar import MODIFIERS
from reactive_dsl.language.reference import EQUATIONS, modifier_doc
from reactive_dsl.lsp.analysis import complete, diagnose, formatted, hover, quick_fix
from reactive_dsl.robot.facts import scene_facts

ROOT = Path(__file__).resolve().parents[2]


def _labels(text: str, facts=None) -> list[str]:
    return [c.label for c in complete(text, len(text), facts)]


@pytest.mark.parametrize(
    ("text", "expected", "absent"),
    [
        ("", {"reach", "grasp", "track"}, {"wall"}),
        ("# a comment first\n", {"reach", "grasp", "track"}, set()),
        ("reach orange ", set(MODIFIERS), {"reach", "m"}),
        ("reach orange wall ", {"x", "y", "z"}, {"speed"}),
        ("reach orange wall y ", {">=", "<="}, {"x"}),
        ("reach orange wall y >= 0.2 ", {"m", "cm", "mm", "for", "speed"}, {"kg", "px"}),
        ("reach orange wall y >= 0.2 for ", {"tcp", "elbow"}, {"speed"}),
        ("reach orange keep_visible ", {"wall"}, {"keep_visible", "px"}),
        ("reach orange keep_visible 30 ", {"px", "wall"}, {"keep_visible", "m"}),
        ("reach orange compliant 2 ", {"kg", "g", "N*s/m"}, {"compliant", "m/s"}),
        ("reach orange timeout 3 m", {"min", "ms"}, {"m", "mm", "m/s"}),
        ("reach orange timeout 3m", {"min", "ms"}, {"mm", "wall"}),
        ("reach orange speed 3 m/", {"m/s"}, {"m/s^2", "wall"}),
        ("reach [0.5, 0.1 c", {"cm"}, {"cm/s"}),
        ("reach orange # keep", set(), set(MODIFIERS)),
    ],
)
def test_completion_offers_what_fits_there(text: str, expected: set, absent: set) -> None:
    got = set(_labels(text))
    assert expected <= got, (text, got)
    assert not (absent & got), (text, absent & got)


def test_completion_replaces_the_word_or_unit_being_typed() -> None:
    text = "reach orange keep"
    (c,) = [c for c in complete(text, len(text)) if c.label == "keep_visible"]
    assert text[: c.start] + c.label == "reach orange keep_visible"
    text = "reach orange speed 3 mm/"
    (c,) = complete(text, len(text))
    assert (c.label, text[c.start : c.end]) == ("mm/s", "mm/")


def test_completion_names_the_scene_objects_and_robot_frames() -> None:
    facts = scene_facts()
    assert {"orange", "object", "["} <= set(_labels("grasp ", facts))
    assert set(_labels("reach orange wall z >= 0 for tcp, ", facts)) == set(facts.start)


@pytest.mark.parametrize(
    ("text", "fixed"),
    [
        ("grasp orange keep_visable", "grasp orange keep_visible"),
        ("rech orange", "reach orange"),
        ("pick orange", "grasp orange"),
        ("reach orange tolerance 5 mmm", "reach orange tolerance 5 mm"),
        ("reach orange timeout 5 keep_visable", "reach orange timeout 5 keep_visible"),
    ],
)
def test_quick_fix_applies_the_did_you_mean_hint(text: str, fixed: str) -> None:
    _, diagnostics = check(text)
    fix = quick_fix(text, diagnostics[0])
    assert fix is not None
    assert text[: fix.start] + fix.new_text + text[fix.end :] == fixed
    assert check(fixed)[0] is not None


def test_a_hint_without_a_replacement_offers_no_fix() -> None:
    text = "reach orange speed <= 0.3 m/s speed <= 0.5 m/s"  # E205: keep one, which?
    (d,) = check(text)[1]
    assert d.code == "E205"
    assert quick_fix(text, d) is None


def test_lint_findings_come_with_check_and_without_a_robot_only_robot_free_rules() -> None:
    text = "reach ornage speed <= 300"
    assert [d.code for d in diagnose(text)] == ["L303"]
    assert [d.code for d in diagnose(text, facts=scene_facts())] == ["L313", "L303"]
    assert diagnose("reach orange wall y > 0.2")[0].code == "E100"


def test_formatting_is_fmt_and_leaves_a_broken_program_alone() -> None:
    assert formatted("reach   orange speed 0.3") == "reach orange speed <= 0.3 m/s\n"
    assert formatted("reach orange speed") is None


def test_hover_explains_modifiers_actions_and_units() -> None:
    text = "grasp orange keep_visible 30 px wall y >= 20 cm robust"
    h = hover(text, text.index("robust") + 1)
    assert h is not None and "| feature error | `px` | `px` | 8 px | ≥ 0 |" in h.markdown
    assert "eq. 22" in h.markdown
    h = hover(text, text.index("cm"))
    assert h is not None and h.markdown == "`cm`: length = 0.01 m"
    assert "close the gripper" in hover(text, 1).markdown
    assert hover(text, text.index("30")) is None
    h = hover(text, text.index("wall"))
    assert "| for list | — | — | tcp, elbow |" in h.markdown


def test_modifier_reference_reads_the_language_s_own_metadata() -> None:
    for m in MODIFIERS:
        doc = modifier_doc(m)
        assert doc.meaning and doc.syntax.startswith(m)
    # The defaults come from the model, so changing one changes the hover.
    assert modifier_doc("keep_visible").params[0].default == "20 px"
    assert modifier_doc("timeout").params[0].default == "20 s without `timeout`"
    with pytest.raises(KeyError):
        modifier_doc("reach")


def test_the_docs_quote_every_equation_verbatim() -> None:
    text = (ROOT / "docs" / "language.md").read_text(encoding="utf-8")
    for keyword, equation in EQUATIONS.items():
        assert f"Equation: `{equation}`" in text, keyword


def test_the_robot_comes_from_options_then_the_workspace_then_the_bundle(tmp_path: Path) -> None:
    from reactive_dsl.lsp.robot import RobotConfig, configure

    assert configure(None, tmp_path) == RobotConfig(None)
    (tmp_path / "arm.robot.toml").write_text("[frames]\n")
    assert configure({}, tmp_path) == RobotConfig(None)  # a sidecar without its robot file
    (tmp_path / "arm.xml").write_text("<mujoco/>")
    assert configure({}, tmp_path).path == tmp_path / "arm.xml"
    (tmp_path / "other.robot.toml").write_text("[frames]\n")
    (tmp_path / "other.urdf").write_text("<robot/>")
    assert configure({}, tmp_path) == RobotConfig(None)  # two robots: which one? neither
    got = configure({"robot": "sub/x.xml", "tcp": "tool0"}, tmp_path)
    assert got == RobotConfig(tmp_path / "sub" / "x.xml", tcp="tool0")
