"""Random mutations of valid programs, and the invariants every input must satisfy.

Shared by ``tests/language/test_fuzz.py`` (a few thousand inputs in the test run) and
``benchmarks/bench_fuzz.py`` (tens of thousands, timed). Everything is deterministic given
the ``random.Random`` passed in.
"""

from __future__ import annotations

import random
import re
from collections.abc import Callable
from pathlib import Path

from reactive_dsl.cli import check_source, decode_source
from reactive_dsl.errors import ReactiveDSLError
from reactive_dsl.language import CODES, Diagnostic, check, format_program, parse
from reactive_dsl.language.span import position
from reactive_dsl.lint import lint

ROOT = Path(__file__).resolve().parents[2]

#: Valid programs to mutate: the example programs plus the headline and a few dense ones.
SEEDS: list[str] = [p.read_text("utf-8") for p in sorted((ROOT / "programs").glob("*.task"))] + [
    "grasp orange keep_visible wall y>=0.2 compliant",
    "reach [50 cm, -100 mm, .4,] wall z>=-0 for tcp, elbow robust 0 2 px/s 1e-3 timeout 1 min",
    "track object speed 1.5E+2mm/s accel <= 2 m/s2 compliant 30 N*s/m 2 tolerance 0.5cm",
]

#: Words and symbols a mutation may insert: the vocabulary, near misses and foreign syntax.
VOCABULARY: list[str] = (  # noqa: SIM905 - one word list reads better than 100 lines
    "reach grasp track object keep_visible wall compliant robust speed accel timeout "
    "tolerance for x y z w X tcp elbow wrist orange m cm mm s ms min sec deg rad px px/s "
    "m/s cm/s mm/s m/s^2 mm/s2 kg g N*s/m Ns/m kg/s km mmm keep_visable rech wal fro "
    "compliannt Reach OBJECT None True __import__ eval exec os system lambda import "
    ">= <= > < = == != => [ ] , ; : ( ) { } * / ^ ^2 ^-1 + - . # \\ ' \" ` $ @ ! ? % & | ~"
).split()

NUMBERS: list[str] = [
    "0",
    "-0",
    "1",
    "-1",
    "0.2",
    ".5",
    "5.",
    "+3",
    "1e3",
    "1E-3",
    "1e999",
    "-1e999",
    "1e-400",
    "1e308",
    "1.7976931348623157e308",
    "5e-324",
    "1.2.3",
    "1e",
    "--1",
    "1_000",
    "0x10",
    "NaN",
    "inf",
    "-Infinity",
    "١٢",
]

UNICODE: list[str] = [
    "\u00a0",  # no-break space
    "\u200b",  # zero-width space
    "\u202e",  # right-to-left override
    "\ufeff",  # byte-order mark
    "\u2028",  # line separator
    "\u0085",  # next line
    "\x00",
    "\x0b",
    "\x0c",
    "\r",
    "\t",
    "é",
    "ø",
    "²",
    "µ",
    "ß",
    "\u0301",  # combining acute
    "а",  # Cyrillic a
    "ｒｅａｃｈ",  # fullwidth
    "😀",
    "≥",
    "≤",
    "−",  # minus sign
    "\U0010ffff",
]

_TOKEN = re.compile(r"\s+|#[^\n]*|[A-Za-z_][A-Za-z0-9_]*|[0-9.][0-9.eE+-]*|>=|<=|.", re.S)


def _tokens(text: str) -> list[str]:
    return _TOKEN.findall(text)


def _big_number(rng: random.Random) -> str:
    kind = rng.randrange(5)
    if kind == 0:
        return "9" * rng.randrange(300, 5000)
    if kind == 1:
        return "0." + "0" * rng.randrange(300, 3000) + "1"
    if kind == 2:
        return "1" + "0" * rng.randrange(300, 3000) + " min"
    if kind == 3:
        return f"{rng.choice('+-')}1e{rng.choice(['', '+', '-'])}{rng.randrange(300, 10**9)}"
    return rng.choice(NUMBERS)


# text mutations ----------------------------------------------------------------------------


def token_delete(rng: random.Random, text: str) -> str:
    toks = _tokens(text)
    if toks:
        del toks[rng.randrange(len(toks))]
    return "".join(toks)


def token_duplicate(rng: random.Random, text: str) -> str:
    toks = _tokens(text)
    if toks:
        i = rng.randrange(len(toks))
        toks[i:i] = toks[i : i + rng.randrange(1, 6)] * rng.randrange(1, 4)
    return "".join(toks)


def token_swap(rng: random.Random, text: str) -> str:
    toks = _tokens(text)
    if len(toks) > 1:
        i, j = rng.randrange(len(toks)), rng.randrange(len(toks))
        toks[i], toks[j] = toks[j], toks[i]
    return "".join(toks)


def token_replace(rng: random.Random, text: str) -> str:
    toks = _tokens(text)
    if toks:
        toks[rng.randrange(len(toks))] = rng.choice(VOCABULARY + NUMBERS)
    return "".join(toks)


def token_insert(rng: random.Random, text: str) -> str:
    toks = _tokens(text)
    word = rng.choice(VOCABULARY + NUMBERS)
    toks.insert(rng.randrange(len(toks) + 1), rng.choice(["", " "]) + word + rng.choice(["", " "]))
    return "".join(toks)


def number_replace(rng: random.Random, text: str) -> str:
    numbers = list(re.finditer(r"[+-]?[0-9.]+([eE][+-]?[0-9]+)?", text))
    if not numbers:
        return text + " " + _big_number(rng)
    m = rng.choice(numbers)
    return text[: m.start()] + _big_number(rng) + text[m.end() :]


def unicode_insert(rng: random.Random, text: str) -> str:
    i = rng.randrange(len(text) + 1)
    if rng.random() < 0.3:
        ch = chr(rng.randrange(0x110000))
        ch = ch if not 0xD800 <= ord(ch) <= 0xDFFF else "\ufffd"
    else:
        ch = rng.choice(UNICODE)
    return text[:i] + ch * rng.randrange(1, 4) + text[i:]


def deep_nesting(rng: random.Random, text: str) -> str:
    depth = rng.choice([10, 100, 1000, 10_000, 100_000])
    inner = rng.choice(["", "1", "0.5, 0, 0.4", "orange", "[]"])
    nest = "[" * depth + inner + "]" * depth * rng.randrange(2)
    head = rng.choice(["reach ", "grasp orange wall y >= ", "", "reach orange robust "])
    if rng.random() < 0.5:
        return head + nest
    i = rng.randrange(len(text) + 1)
    return text[:i] + nest + text[i:]


def repeat(rng: random.Random, text: str) -> str:
    """Many copies of a piece of the program (many modifiers, walls, parameters, lines)."""
    toks = _tokens(text)
    i = rng.randrange(len(toks) or 1)
    piece = "".join(toks[i : i + rng.randrange(1, 8)]) or " "
    copies = min(rng.choice([2, 50, 300, 1000]), (1 << 20) // len(piece) + 1)  # about 1 MB at most
    return "".join(toks[:i]) + piece * copies + "".join(toks[i:])


def megabyte(rng: random.Random, text: str) -> str:
    """About 1 MB of text: the program repeated, one long comment or line, or noise."""
    size = 1 << 20
    kind = rng.randrange(5)
    if kind == 0:
        return (text + "\n") * (size // (len(text) + 1) + 1)
    if kind == 1:
        return text + "\n#" + "x" * size
    if kind == 2:
        return rng.choice(["[", "9", " ", "\n", "a", "é", "#"]) * size
    if kind == 3:
        return "reach orange " + "keep_visible " * (size // 13)
    return "".join(chr(rng.randrange(32, 0x3000)) for _ in range(size // 64)) * 64


def near_limit(rng: random.Random, text: str) -> str:
    """Just under or over the size limits: long comments, many modifiers."""
    from reactive_dsl.language import MAX_SOURCE_CHARS, MAX_TOKENS

    kind = rng.randrange(3)
    if kind == 0:
        pad = MAX_SOURCE_CHARS - len(text) - 2 + rng.randrange(-2, 3)
        return "#" + "x" * max(0, pad) + "\n" + text
    if kind == 1:
        return "reach orange " + "wall y >= 0.1 " * ((MAX_TOKENS - 2) // 4 + rng.randrange(-1, 2))
    return "reach orange " + "keep_visible " * (MAX_TOKENS + rng.randrange(-3, 3))


def whitespace(rng: random.Random, text: str) -> str:
    toks = _tokens(text)
    for _ in range(rng.randrange(1, 5)):
        i = rng.randrange(len(toks) + 1)
        toks.insert(i, rng.choice([" ", "\n", "\t", "\r\n", "", "  # c\n", "#", "\n\n\n"]))
    return "".join(toks)


def truncate(rng: random.Random, text: str) -> str:
    return text[: rng.randrange(len(text) + 1)]


TEXT_MUTATIONS: list[Callable[[random.Random, str], str]] = [
    token_delete,
    token_duplicate,
    token_swap,
    token_replace,
    token_insert,
    number_replace,
    unicode_insert,
    whitespace,
    truncate,
    repeat,
    deep_nesting,
]
RARE_MUTATIONS: list[Callable[[random.Random, str], str]] = [megabyte, near_limit]


# byte mutations ----------------------------------------------------------------------------

_BAD_UTF8 = [b"\xff", b"\xc3", b"\xc0\xaf", b"\xed\xa0\x80", b"\xf4\x90\x80\x80", b"\x80"]


def mutate_bytes(rng: random.Random, data: bytes) -> bytes:
    """One byte-level change: a bit flip, an inserted/deleted/duplicated run, bad UTF-8."""
    buf = bytearray(data)
    kind = rng.randrange(5)
    i = rng.randrange(len(buf) + 1)
    if kind == 0 and buf:
        j = min(i, len(buf) - 1)
        buf[j] ^= 1 << rng.randrange(8)
    elif kind == 1:
        buf[i:i] = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 5)))
    elif kind == 2:
        del buf[i : i + rng.randrange(1, 10)]
    elif kind == 3:
        buf[i:i] = buf[i : i + rng.randrange(1, 20)] * rng.randrange(2, 5)
    else:
        buf[i:i] = rng.choice(_BAD_UTF8)
    return bytes(buf)


def mutant(rng: random.Random) -> bytes:
    """One random mutant of a random seed program, as the bytes of a file."""
    text = rng.choice(SEEDS)
    for _ in range(rng.choice([1, 1, 2, 3, 4])):
        mutation = rng.choice(RARE_MUTATIONS if rng.random() < 0.02 else TEXT_MUTATIONS)
        text = mutation(rng, text)
        if len(text) >= 1 << 20:
            break  # megabyte inputs are the largest; stacking more onto them adds nothing
    data = text.encode("utf-8")
    if rng.random() < 0.3:
        for _ in range(rng.randrange(1, 4)):
            data = mutate_bytes(rng, data)
    return data


# invariants --------------------------------------------------------------------------------


def assert_valid_diagnostic(d: Diagnostic, text: str) -> None:
    """A diagnostic a user can act on: a known code, a real place in the text, a message."""
    assert d.code in CODES, d
    assert d.severity == CODES[d.code].severity
    assert d.message and "Token(" not in d.message and "$END" not in d.message, d
    span = d.span
    assert 0 <= span.start <= span.end <= len(text), (span, len(text))
    assert (span.line, span.column) == position(text, span.start), d
    assert (span.end_line, span.end_column) == position(text, span.end), d
    d.render(text, "fuzz.task")
    assert set(d.to_dict()) == {
        "severity",
        "code",
        "message",
        "line",
        "column",
        "end_line",
        "end_column",
        "hint",
    }


def check_input(data: bytes) -> list[Diagnostic]:
    """Run ``data`` through what ``rtask check``/``lint``/``fmt`` and ``parse`` run; assert the
    invariants; return the diagnostics. Any exception escaping this is a bug."""
    src = decode_source("fuzz.task", data)
    program, diagnostics = check_source(src)
    for d in diagnostics:
        assert_valid_diagnostic(d, src.text)
    if program is None:
        assert any(d.is_error for d in diagnostics), "a failure without an error diagnostic"
        if src.readable:
            try:
                parse(src.text)
            except ReactiveDSLError as exc:
                assert exc.diagnostics, "a raised error without diagnostics"
            else:
                raise AssertionError("parse accepted what check rejected")
        return diagnostics
    assert not any(d.is_error for d in diagnostics)
    assert parse(src.text).content() == program.content()
    findings = lint(program)
    for d in findings:
        assert_valid_diagnostic(d, src.text)
    formatted = format_program(program)
    again, errors = check(formatted)
    assert again is not None and again.content() == program.content(), (formatted, errors)
    return diagnostics + findings
