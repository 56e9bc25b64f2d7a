"""``parse`` and ``check``: program text in, typed program (or diagnostics) out.

The text is only ever tokenised and matched against the grammar; nothing in it is evaluated,
imported or executed.
"""

from __future__ import annotations

from lark import Token
from lark.exceptions import UnexpectedInput

from reactive_dsl.errors import ParseError, TypeCheckError
from reactive_dsl.language.builder import Builder
from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.formatter import format_program
from reactive_dsl.language.grammar import parser
from reactive_dsl.language.model import Program
from reactive_dsl.language.span import Span
from reactive_dsl.language.syntax import token_span, translate

#: Largest program text accepted, in characters. One instruction never comes close (comments
#: included); the limit turns a wrong file (a log, a binary) into one quick diagnostic.
MAX_SOURCE_CHARS = 65_536
#: Most tokens (words, numbers, symbols; comments and whitespace excluded) accepted. The
#: richest instruction has a few dozen; the limit bounds the parse, and so keeps every check
#: well under 100 ms whatever the input.
MAX_TOKENS = 512
#: At most this many diagnostics are reported for one program.
MAX_DIAGNOSTICS = 50


def check(text: str, path: str | None = None) -> tuple[Program | None, list[Diagnostic]]:
    """Parse and type-check ``text``; never raises for bad input.

    Args:
        text: The program source.
        path: Where it came from (kept on the program and shown in messages).

    Returns:
        ``(program, diagnostics)``: the program is None exactly when there is an error
        diagnostic (codes ``E1xx`` syntax, ``E2xx`` types/units/values).
    """
    if len(text) > MAX_SOURCE_CHARS:
        return None, [
            Diagnostic.make(
                "E110",
                f"the program is {len(text)} characters long; the limit is {MAX_SOURCE_CHARS}",
                Span.at_offset(text, MAX_SOURCE_CHARS),
                "a program is one instruction; is this the right file?",
            )
        ]
    excess = _token_beyond_limit(text)
    if excess is not None:
        return None, [
            Diagnostic.make(
                "E110",
                f"the program has more than {MAX_TOKENS} tokens; one instruction needs far fewer",
                token_span(excess),
                "a program is one instruction; is this the right file?",
            )
        ]
    try:
        tree = parser().parse(text)
    except UnexpectedInput as exc:
        return None, [translate(text, exc)]
    except RecursionError:  # pragma: no cover - the grammar does not nest
        return None, [
            Diagnostic.make("E101", "the program nests too deeply", Span.at_offset(text, 0))
        ]
    builder = Builder(text)
    instruction = builder.instruction(tree.children[0])
    diagnostics = builder.diagnostics[:MAX_DIAGNOSTICS]
    if instruction is None:
        return None, diagnostics
    program = Program(instruction=instruction, source=text, path=path)
    # `rtask fmt` writes every unit out and indents; what it writes must check too.
    canonical = format_program(program)
    if len(canonical) > MAX_SOURCE_CHARS:
        excess = f"is longer than {MAX_SOURCE_CHARS} characters"
    elif _token_beyond_limit(canonical) is not None:
        excess = f"has more than {MAX_TOKENS} tokens"
    else:
        return program, diagnostics
    return None, [
        Diagnostic.make(
            "E110",
            f"with every unit written out (as `rtask fmt` writes it) the program {excess}",
            instruction.span,
            "a program is one instruction; is this the right file?",
        )
    ]


def _token_beyond_limit(text: str) -> Token | None:
    """The first token past :data:`MAX_TOKENS`, lexing no further than that (or None)."""
    try:
        for count, tok in enumerate(parser().lex(text), start=1):
            if count > MAX_TOKENS:
                return tok
    except UnexpectedInput:
        pass  # the parser reports it, with the context the lexer lacks
    return None


def parse(text: str, path: str | None = None) -> Program:
    """Parse and type-check ``text``.

    Raises:
        ParseError: Syntax errors (``E1xx``); ``.diagnostics`` lists them.
        TypeCheckError: Type, unit or value errors (``E2xx``).
    """
    program, diagnostics = check(text, path)
    if program is not None:
        return program
    first = diagnostics[0]
    where = f"{path or '<input>'}:{first.span.line}:{first.span.column}"
    message = f"{where}: {first.code}: {first.message}"
    if any(d.code.startswith("E1") for d in diagnostics):
        raise ParseError(message, diagnostics)
    raise TypeCheckError(message, diagnostics)
