"""Parsing, unit conversion, the typed model, and the diagnostics users see."""

from __future__ import annotations

import math

import pytest

from reactive_dsl.errors import ParseError, ReactiveDSLError, TypeCheckError
from reactive_dsl.language import (
    MAX_SOURCE_CHARS,
    MAX_TOKENS,
    Compliant,
    Diagnostic,
    KeepVisible,
    ObjectTarget,
    PointTarget,
    Robust,
    Span,
    Wall,
    check,
    defaults,
    parse,
)


def codes(text: str) -> list[str]:
    return [d.code for d in check(text)[1]]


def only(text: str) -> Diagnostic:
    program, diagnostics = check(text, "p.task")
    assert program is None
    assert len(diagnostics) == 1, diagnostics
    return diagnostics[0]


def test_headline_example_parses_exactly_as_written() -> None:
    ins = parse("grasp orange keep_visible wall y>=0.2 compliant").instruction
    assert ins.action == "grasp"
    assert ins.target == ObjectTarget(name="orange", span=ins.target.span)
    assert [m.kind for m in ins.modifiers] == ["keep_visible", "wall", "compliant"]
    (wall,) = ins.walls
    assert (wall.axis, wall.op, wall.value_m, wall.bodies) == ("y", ">=", 0.2, ("tcp", "elbow"))
    assert ins.keep_visible == KeepVisible(margin_px=20.0, span=ins.keep_visible.span)
    assert ins.compliant is not None
    assert (ins.compliant.mass_kg, ins.compliant.damping_Ns_per_m) == (1.0, 20.0)
    assert ins.robust is None and ins.speed is None and ins.timeout is None


def test_defaults_apply_to_absent_modifiers() -> None:
    ins = parse("reach orange").instruction
    assert ins.max_speed_m_s == defaults.SPEED_MAX_M_S == 0.3
    assert ins.max_accel_m_s2 == defaults.ACCEL_MAX_M_S2 == 1.5
    assert ins.timeout_s == defaults.TIMEOUT_S == 20.0
    assert ins.tolerance_m == defaults.TOLERANCE_M == 0.005
    robust = parse("reach orange keep_visible robust").instruction.robust
    assert robust == Robust(span=robust.span)
    assert (robust.feature_px, robust.feature_px_s, robust.wall_m, robust.wall_m_s) == (
        8.0,
        4.0,
        0.001,
        0.001,
    )


@pytest.mark.parametrize(
    ("text", "si"),
    [
        ("tolerance 5 mm", 0.005),
        ("tolerance 5mm", 0.005),
        ("tolerance 0.5 cm", 0.005),
        ("tolerance 0.005", 0.005),
        ("speed <= 300 mm/s", 0.3),
        ("speed 30 cm/s", 0.3),
        ("accel <= 1.5 m/s^2", 1.5),
        ("accel 1500 mm/s2", 1.5),
        ("timeout 1.5 min", 90.0),
        ("timeout 250 ms", 0.25),
        ("timeout 20", 20.0),
    ],
)
def test_units_convert_to_si(text: str, si: float) -> None:
    ins = parse(f"reach orange {text}").instruction
    mod = ins.modifiers[0]
    value = next(v for k, v in mod.model_dump().items() if isinstance(v, float))
    assert value == pytest.approx(si, rel=1e-15)


def test_point_literal_in_metres_with_per_coordinate_units() -> None:
    target = parse("reach [50 cm, -100 mm, 0.4]").instruction.target
    assert isinstance(target, PointTarget)
    assert target.xyz == pytest.approx((0.5, -0.1, 0.4))


def test_parameters_are_chosen_by_unit_or_filled_in_order() -> None:
    c = parse("reach orange compliant 30 N*s/m 2").instruction.compliant
    assert c == Compliant(mass_kg=2.0, damping_Ns_per_m=30.0, span=c.span)
    r = parse("reach orange wall y >= 0.2 robust 2 mm 10").instruction.robust
    assert (r.wall_m, r.feature_px, r.feature_px_s) == (0.002, 10.0, 4.0)


def test_wall_for_list_and_sign() -> None:
    ins = parse("reach orange wall z <= 80 cm for tcp, elbow, wrist wall x >= -0.1").instruction
    upper, lower = ins.walls
    assert upper.bodies == ("tcp", "elbow", "wrist")
    assert upper.sign == -1 and lower.sign == 1
    assert upper.axis_index == 2
    assert upper.margin(0.7) == pytest.approx(0.1)
    assert lower.margin(-0.2) == pytest.approx(-0.1)


def test_designated_object_keeps_its_literal_name() -> None:
    target = parse("grasp object keep_visible").instruction.target
    assert isinstance(target, ObjectTarget) and target.is_designated


def test_free_layout_and_comments() -> None:
    text = "# header\n  grasp\n\torange   # the fruit\n keep_visible\r\n wall y>=0.2 # wall\n"
    ins = parse(text).instruction
    assert [m.kind for m in ins.modifiers] == ["keep_visible", "wall"]
    assert ins.span.line == 2


def test_spans_point_at_the_source() -> None:
    text = "reach orange\n  wall y >= 0.2 for tcp\n  timeout 5 s"
    program = parse(text)
    wall = program.instruction.walls[0]
    assert (wall.span.line, wall.span.column, wall.span.end_line) == (2, 3, 2)
    assert text[wall.span.start : wall.span.end] == "wall y >= 0.2 for tcp"
    timeout = program.instruction.timeout
    assert text[timeout.span.start : timeout.span.end] == "timeout 5 s"


def test_parse_raises_stage_errors_with_diagnostics() -> None:
    with pytest.raises(ParseError) as syntax:
        parse("reach orange keep_visable")
    assert syntax.value.diagnostics[0].code == "E104"
    with pytest.raises(TypeCheckError) as typed:
        parse("reach orange timeout 5 mm")
    assert typed.value.diagnostics[0].code == "E202"
    assert isinstance(typed.value, ReactiveDSLError)


def test_did_you_mean_for_modifier_action_unit_and_keyword() -> None:
    assert only("grasp orange keep_visable").hint == "did you mean `keep_visible`?"
    assert only("rech orange").hint == "did you mean `reach`?"
    assert only("Reach orange").hint == "did you mean `reach`?"
    assert only("approach orange").hint == "did you mean `reach`?"
    assert only("reach orange speed 3 mms").hint == "did you mean `mm/s`?"
    assert only("reach orange wall y>=0.2 compliannt").code == "E104"
    assert only("reach orange wall y>=0.2 fro tcp").hint == "did you mean `for`?"
    assert only("reach orange wall Y>=0.2").hint == "did you mean `y`?"


def test_expected_one_of_lists_what_the_grammar_accepts() -> None:
    d = only("reach orange wall y >= 0.2 for")
    assert d.code == "E102"
    assert "expected a frame name" in d.message
    d = only("reach orange timeout 20 s 30")
    assert d.code == "E101"
    assert "expected a modifier (`keep_visible`, `wall`" in d.message
    assert "end of program" in d.message
    d = only("reach orange wall y = 0.2")
    assert d.code == "E100" and "expected `>=`, `<=`" in d.message


def test_lark_messages_never_leak() -> None:
    for text in ["reach orange ]", "reach [", "reach orange wall", "§", "reach orange 5"]:
        for d in check(text)[1]:
            assert "Token(" not in d.message and "Expected one of" not in d.message
            assert "$END" not in d.message and "__ANON" not in d.message


def test_several_semantic_errors_are_reported_together() -> None:
    assert codes("reach orange timeout 5 mm tolerance -1 mm speed 1 speed 2") == [
        "E202",
        "E203",
        "E205",
    ]


def test_walls_without_free_space_only_for_shared_frames() -> None:
    assert codes("reach orange wall y >= 0.5 wall y <= 0.2") == ["E206"]
    assert codes("reach orange wall y >= 0.2 wall y <= 0.2") == ["E206"]
    assert codes("reach orange wall y >= 0.5 for tcp wall y <= 0.2 for elbow") == []


def test_huge_and_oversized_input() -> None:
    assert codes("reach orange speed " + "9" * 400) == ["E204"]
    assert codes("reach orange " + "#" * (MAX_SOURCE_CHARS + 1)) == ["E110"]


def test_too_many_tokens_is_one_quick_diagnostic() -> None:
    fits = "reach orange " + "wall y >= 0.1 m " * ((MAX_TOKENS - 2) // 5)
    assert check(fits)[0] is not None
    d = only(fits + "keep_visible " * 3)
    assert d.code == "E110"
    assert d.message == (
        f"the program has more than {MAX_TOKENS} tokens; one instruction needs far fewer"
    )
    assert (d.span.start, d.span.end) == (len(fits), len(fits) + 12)  # one past the limit
    # Comments and whitespace do not count.
    assert check("# x\n" * 5000 + "reach orange" + "\n" * 20000)[0] is not None


def test_a_program_whose_canonical_form_is_too_large_is_rejected() -> None:
    # Within the limit as written, but `fmt` would add a unit to every wall.
    bare = "reach orange " + "wall y >= 0.1 " * ((MAX_TOKENS - 2) // 4)
    d = only(bare)
    assert d.code == "E110"
    assert d.message == (
        f"with every unit written out (as `rtask fmt` writes it) the program has more than "
        f"{MAX_TOKENS} tokens"
    )
    # `fmt` indents comments inside the instruction.
    commented = "reach orange\n" + "#\n" * (MAX_SOURCE_CHARS // 2 - 20) + "keep_visible"
    assert "longer than" in only(commented).message


def test_render_has_position_source_line_caret_and_hint() -> None:
    text = "grasp orange\n  keep_visable wall y>=0.2"
    d = only(text)
    assert d.render(text, "p.task").split("\n") == [
        "p.task:2:3: error[E104]: unknown modifier `keep_visable`",
        "   2 |   keep_visable wall y>=0.2",
        "     |   ^^^^^^^^^^^^",
        "     = hint: did you mean `keep_visible`?",
    ]


def test_render_windows_a_huge_line() -> None:
    text = "reach orange " + "keep_visible " * 500 + "wal"
    d = only(text)
    rendered = d.render(text).split("\n")
    assert max(len(line) for line in rendered[1:]) < 130
    caret = rendered[2].index("^") - len("     | ")
    assert rendered[1][len("   1 | ") :][caret : caret + 3] == "wal"


def test_to_dict_has_exactly_the_contract_keys() -> None:
    d = only("reach orange keep_visable")
    assert d.to_dict() == {
        "severity": "error",
        "code": "E104",
        "message": "unknown modifier `keep_visable`",
        "line": 1,
        "column": 14,
        "end_line": 1,
        "end_column": 26,
        "hint": "did you mean `keep_visible`?",
    }


def test_models_are_frozen_and_validated() -> None:
    wall = Wall(axis="y", op=">=", value_m=0.2)
    with pytest.raises(Exception):  # noqa: B017 - pydantic's frozen-instance error
        wall.value_m = 0.3  # type: ignore[misc]
    with pytest.raises(ValueError):
        Wall(axis="y", op=">=", value_m=math.inf)
    with pytest.raises(ValueError):
        Compliant(mass_kg=0.0)
    assert wall.span == Span(line=1, column=1, end_line=1, end_column=1, start=0, end=0)


@pytest.mark.parametrize(
    ("text", "code", "expected"),
    [
        ("reach orange wall 5 >= 0.2", "E101", "expected an axis (`x`, `y`, `z`)"),
        ("reach orange wall >= 0.2", "E101", "expected an axis"),
        ("reach orange wall y >= 0.2 for 5", "E101", "expected a frame name"),
        ("reach orange wall y >= 0.2 for tcp,", "E102", "expected a frame name"),
        ("reach 5", "E107", "expected a target"),
    ],
)
def test_a_missing_name_is_named_by_its_role(text: str, code: str, expected: str) -> None:
    d = only(text)
    assert d.code == code
    assert expected in d.message


def test_keyword_in_a_for_list_gets_a_hint() -> None:
    assert only("reach orange wall y >= 0.2 for tcp, wall y <= 1").hint == (
        "remove the comma before `wall`: it ends the `for` list"
    )
    assert "reserved word" in (only("reach orange wall y >= 0.2 for object").hint or "")


def test_dimension_messages_use_the_right_article() -> None:
    assert only("reach orange timeout 5 deg").message.startswith("`5 deg` is an angle;")
    assert "takes an image distance" in only("reach orange keep_visible 3 m/s^2").message
    assert only("reach [1 s, 0, 0]").message.startswith("`1 s` is a time;")


def test_render_of_a_huge_source_shows_only_the_spanned_line() -> None:
    text = "reach orange\n" + "# filler\n" * 200_000 + "keep_visable\n" + "#\n" * 200_000
    (d,) = check(text)[1]
    assert d.code == "E110"
    rendered = d.render(text).split("\n")
    assert rendered[1] == f"{d.span.line:>4} | # filler"
    # A span built by hand (offsets not filled in) still shows its line.
    by_hand = Span(line=2, column=1, end_line=2, end_column=2, start=0, end=0)
    d = Diagnostic.make("E104", "unknown modifier `b`", by_hand)
    assert d.render("a\nb", "p.task").split("\n")[1:3] == ["   2 | b", "     | ^"]
