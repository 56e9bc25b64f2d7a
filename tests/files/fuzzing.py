"""Random mutations of the files a user hands us, and the invariant every one must satisfy.

Scenario TOML, ``<stem>.robot.toml`` and robot MJCF files are mutated from valid seeds; each
mutant is written to a folder and read the way ``rtask`` reads it. The invariant: the reader
either returns a usable object or raises the stage's own error (``ScenarioError``,
``RobotModelError``) with a message naming the file; any other exception is a defect.
Shared by ``tests/files/test_fuzz_files.py`` (a bounded run by default, a longer one marked
slow). Everything is deterministic given the ``random.Random`` passed in.
"""

from __future__ import annotations

import math
import random
import re
import shutil
from pathlib import Path

import numpy as np

from reactive_dsl.errors import RobotModelError, ScenarioError
from reactive_dsl.robot.bundled import SCENE_PATH
from reactive_dsl.robot.choice import choose_robot, read_frames
from reactive_dsl.robot.facts import facts_for
from reactive_dsl.sim.scenario import BUILTIN_DIR, MAX_PUSH_N, load_scenario

SCENARIO_SEEDS: list[str] = [p.read_text("utf-8") for p in sorted(BUILTIN_DIR.glob("*.toml"))] + [
    'name = "two"\n[[push]]\nstart_s = 0.3\nduration_s = 1\nbody = "hand"\nforce_N = [0, -40, 0]\n'
    'ramp_s = 0.2\n[[push]]\nstart_s = 2\nduration_s = 0.5\nbody = "link4"\n'
    "force_N = [10.5, 0, -3]\n",
]
SIDECAR_SEEDS: list[str] = [
    '[frames]\ntcp = "tcp"\nelbow = "elbow"\ncamera = "camera"\n',
    '[frames]\ntcp = "tcp"\nelbow = "elbow"\n',
]

#: TOML pieces a mutation may insert: values of every type, near misses, structure.
TOML_PIECES: list[str] = [
    "true", "false", '"0.3"', '""', "nan", "inf", "-inf", "+inf", "1e308", "-1e308", "1e999",
    "0", "-0", "-1", "0.0", "5e-324", "1_000", "0x10", "0o7", "1979-05-27", "[", "]", "{", "}",
    "[]", "{}", "[[push]]", "[push]", "[errors]", "[frames]", "=", "==", ",", ".", '"hand"',
    '"world"', '"no_such_body"', "force_N", "start_s", "duration_s", "ramp_s", "body", "name",
    "tcp", "elbow", "camera", "#", "\n", "'''", '"""', "\\", "\x00", "\u202e", "é",
    "[" * 40 + "]" * 40, "[" * 2000 + "]" * 2000, "{a={b={c={d=1}}}}", "x" * 5000,
]  # fmt: skip

#: Attribute values a mutation may put into MJCF.
XML_VALUES: list[str] = [
    "nan", "inf", "-inf", "nan inf", "1e308", "-1e308", "1e999", "0", "-1", "", "abc",
    "1 2", "1 2 3 4 5 6 7 8", "0 0", "1 -1", "-3 3", "/etc/passwd", "../outside.xml",
    "panda_arm.xml", "true", "false", "auto", "hinge", "ball", "free", "slide", "0 0 0 0",
]  # fmt: skip

_TOKEN = re.compile(rb'"[^"\n]*"|[A-Za-z_][A-Za-z0-9_]*|[-+]?[0-9][0-9eE.+_-]*|\S')


def _mutate_toml(rng: random.Random, text: str) -> bytes:
    data = text.encode("utf-8")
    for _ in range(rng.randint(1, 4)):
        tokens = list(_TOKEN.finditer(data))
        op = rng.random()
        if not tokens or op < 0.1:
            cut = rng.randint(0, len(data))
            data = data[:cut] + rng.choice([b"\xff", b"\xc3", b"\x80", b"\r", b"\n"]) + data[cut:]
            continue
        t = rng.choice(tokens)
        piece = rng.choice(TOML_PIECES).encode("utf-8")
        if op < 0.55:
            data = data[: t.start()] + piece + data[t.end() :]
        elif op < 0.7:
            data = data[: t.start()] + data[t.end() :]
        elif op < 0.85:
            data = data[: t.start()] + piece + b" " + data[t.start() :]
        elif op < 0.95:  # duplicate a line (a key given twice, a second table)
            lines = data.split(b"\n")
            i = rng.randrange(len(lines))
            lines.insert(i, lines[i])
            data = b"\n".join(lines)
        else:
            data = data[: rng.randint(0, len(data))]
    return data


def scenario_mutant(rng: random.Random) -> bytes:
    """A mutated scenario file's bytes."""
    return _mutate_toml(rng, rng.choice(SCENARIO_SEEDS))


def sidecar_mutant(rng: random.Random) -> bytes:
    """A mutated ``<stem>.robot.toml``'s bytes."""
    return _mutate_toml(rng, rng.choice(SIDECAR_SEEDS))


def check_scenario(path: Path) -> str:
    """Load a scenario file; ``"ok"`` or ``"error"``; raises on a broken invariant."""
    try:
        s = load_scenario(path)
    except ScenarioError as e:
        assert str(path) in str(e) or "unknown scenario" in str(e), str(e)
        return "error"
    for p in s.push:
        assert all(math.isfinite(v) for v in (p.start_s, p.duration_s, p.ramp_s, *p.force_N))
        assert isinstance(p.body, str) and p.body
        assert p.peak_N <= MAX_PUSH_N
        assert 0.0 <= p.scale(p.start_s + 0.5 * p.duration_s) <= 1.0
        s.where("push", 0, "body")
    assert math.isfinite(s.max_push_N)
    return "ok"


def check_sidecar(folder: Path, data: bytes) -> str:
    """Read frames from a mutated sidecar beside a robot file; ``"ok"`` or ``"error"``."""
    (folder / "scene.robot.toml").write_bytes(data)
    try:
        frames = read_frames(folder / "scene.xml")
    except RobotModelError as e:
        assert "scene.robot.toml" in str(e), str(e)
        return "error"
    assert set(frames) == {"tcp", "elbow", "camera"}
    assert all(v is None or isinstance(v, str) for v in frames.values())
    return "ok"


def model_folder(folder: Path) -> Path:
    """A copy of the bundled scene (scene.xml including panda_arm.xml) in ``folder``."""
    for f in SCENE_PATH.parent.iterdir():
        shutil.copy(f, folder / f.name)
    return folder / "scene.xml"


_ATTR = re.compile(r'(\w+)="([^"]*)"')
_NUMBERS = re.compile(r"\s*[-+0-9.eE]+(\s+[-+0-9.eE]+)*\s*")
#: Ways to change one number of an attribute (a limit, a mass, a gain, a position).
NUMBER_FORMS = [
    lambda v: "nan", lambda v: "inf", lambda v: "-inf", lambda v: "0", lambda v: repr(-v),
    lambda v: repr(v * 1e6), lambda v: repr(v * 1e-9), lambda v: "1e308", lambda v: "-1e308",
    lambda v: repr(v + 10.0), lambda v: "5e-324",
]  # fmt: skip


def mjcf_mutant(rng: random.Random, folder: Path) -> str:
    """Mutate the arm or scene file in ``folder`` (a :func:`model_folder`); what was done."""
    name = rng.choice(["panda_arm.xml", "panda_arm.xml", "scene.xml"])
    path = folder / name
    text = path.read_text("utf-8")
    done = []
    for _ in range(rng.randint(1, 3)):
        attrs = list(_ATTR.finditer(text))
        op = rng.random()
        numeric = [a for a in attrs if _NUMBERS.fullmatch(a[2])]
        if op < 0.6 and numeric:  # same count of numbers, extreme values: past the parser
            a = rng.choice(numeric)
            parts = a[2].split()
            j = rng.randrange(len(parts))
            parts[j] = rng.choice(NUMBER_FORMS)(float(parts[j]))
            value = " ".join(parts)
            text = text[: a.start(2)] + value + text[a.end(2) :]
            done.append(f"{name}: {a[1]}={value!r}")
        elif op < 0.75 and attrs:
            a = rng.choice(attrs)
            value = rng.choice(XML_VALUES)
            text = text[: a.start(2)] + value + text[a.end(2) :]
            done.append(f"{name}: {a[1]}={value!r}")
        elif op < 0.9:
            lines = text.split("\n")
            i = rng.randrange(len(lines))
            done.append(f"{name}: drop line {i + 1}")
            del lines[i]
            text = "\n".join(lines)
        else:
            cut = rng.randint(0, len(text))
            done.append(f"{name}: truncate at {cut}")
            text = text[:cut]
    path.write_text(text, "utf-8")
    return "; ".join(done)


def check_robot(scene: Path) -> str:
    """Load a (mutated) robot file as ``--robot`` does; ``"ok"`` or ``"error"``."""
    try:
        choice = choose_robot(scene)
    except RobotModelError as e:
        assert str(scene.parent) in str(e) or "robot has no frame" in str(e), str(e)
        return "error"
    r = choice.robot
    assert r.n >= 1
    for a in (r.dq_max, r.ddq_max, r.tau_max):
        assert np.all(np.isfinite(a)) and np.all(a > 0), a
    assert not np.any(np.isnan(r.q_min)) and not np.any(np.isnan(r.q_max))
    assert np.all(r.q_min <= r.q_max)
    facts = facts_for(r, choice.scene)  # what `rtask lint --robot` computes next
    assert np.isfinite(facts.reach_m) or facts.reach_m == np.inf
    return "ok"
