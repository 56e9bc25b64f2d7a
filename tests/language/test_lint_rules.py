"""Every lint rule on its own good and bad examples, and the wall rules on many walls."""

from __future__ import annotations

import dataclasses
from functools import cache

import pytest

from reactive_dsl.language import CODES, parse
from reactive_dsl.lint import RULES, lint
from reactive_dsl.lint.rule import Rule
from reactive_dsl.robot import SCENE_PATH, Robot
from reactive_dsl.robot.facts import SceneFacts, scene_facts

#: Rules whose bad examples need another robot than the bundled one.
NEEDS_OTHER_ROBOT = {"L314", "L316"}


@cache
def camera_less() -> SceneFacts:
    robot = Robot.from_file(SCENE_PATH, camera=None)
    return dataclasses.replace(scene_facts(), robot=robot)


def facts_for(rule: Rule, bad: bool) -> SceneFacts | None:
    if not rule.needs_robot:
        return None
    return camera_less() if bad and rule.code in NEEDS_OTHER_ROBOT else scene_facts()


def findings(text: str, rule: Rule | None = None) -> list[tuple[str, int]]:
    program = parse(text)
    return [(d.code, d.span.column) for d in lint(program, rules=[rule] if rule else RULES)]


def test_every_lint_code_has_exactly_one_rule() -> None:
    assert sorted(r.code for r in RULES) == sorted(c for c in CODES if c.startswith("L"))
    for rule in RULES:
        assert rule.name == CODES[rule.code].name
        assert rule.good_examples
        assert rule.bad_examples or rule.code in NEEDS_OTHER_ROBOT


@pytest.mark.parametrize("rule", RULES, ids=lambda r: r.code)
def test_rule_fires_on_its_bad_examples_only(rule: Rule) -> None:
    bad = rule.bad_examples or (("reach orange keep_visible",) if rule.code == "L314" else ())
    for text in bad:
        found = lint(parse(text), facts_for(rule, bad=True), rules=[rule])
        assert [d.code for d in found] == [rule.code], text
        assert found[0].severity == CODES[rule.code].severity
        assert found[0].hint
    for text in rule.good_examples:
        assert lint(parse(text), facts_for(rule, bad=False), rules=[rule]) == [], text


def test_robot_rules_are_skipped_without_a_robot() -> None:
    assert lint(parse("reach [0.3, 0.4, 1.5] wall y >= 0.5")) == []
    found = lint(parse("reach [0.3, 0.4, 1.5] wall y >= 0.5"), scene_facts())
    assert sorted(d.code for d in found) == ["L308", "L308", "L309", "L310"]


def test_redundant_wall_names_the_stricter_one() -> None:
    text = "reach orange wall y >= 0.1 wall y >= 0.2 wall y >= 0.2"
    found = lint(parse(text))
    assert [(d.code, d.span.column) for d in found] == [("L301", 14), ("L301", 42)]
    assert found[0].message == "this wall is implied by the wall at 1:28"
    assert found[1].message == "this wall is implied by the wall at 1:28"
    # A wall on more frames is not implied by one on fewer.
    assert findings("reach orange wall y >= 0.1 wall y >= 0.2 for tcp") == []


def test_narrow_slab_is_reported_once_per_wall() -> None:
    text = "reach orange wall z >= 0.30 wall z >= 0.31 wall z <= 0.32"
    found = lint(parse(text))
    assert [d.code for d in found] == ["L301", "L302"]
    assert "10 mm" in found[1].message


def test_wall_rules_on_many_walls_report_each_redundant_wall_once() -> None:
    # How long this takes is measured in benchmarks/bench_lint.py, not asserted here.
    walls = "".join(f"wall y >= {i} cm " for i in range(102))  # 102 walls within 100 m
    found = lint(parse("reach orange " + walls))
    assert len(found) == 101


def test_target_without_a_sphere_geom_is_an_error() -> None:
    import numpy as np

    from reactive_dsl.robot.facts import SceneObject

    base = scene_facts()
    crate = SceneObject("crate", np.array([0.45, 0.35, 0.05]), None)
    facts = dataclasses.replace(base, objects={**base.objects, "crate": crate})
    found = lint(parse("grasp crate"), facts)
    assert [d.code for d in found] == ["L316"]
    assert found[0].severity == "error" and "`crate` has no sphere geom" in found[0].message
    assert "`orange`" in found[0].hint
    designated = dataclasses.replace(facts, designated_object="crate")
    assert [d.code for d in lint(parse("reach object"), designated)] == ["L316"]
    assert lint(parse("grasp orange"), facts) == []
