"""``rtask examples``: the example programs that ship in the package, and where they are."""

from __future__ import annotations

from rich.text import Text

from reactive_dsl.cli.common import EXIT_BAD_INPUT, fail, stdout


def describe(text: str) -> str:
    """An example's description: its leading comment block, joined into one line."""
    lines = []
    for line in text.splitlines():
        stripped = line.strip()
        if not stripped.startswith("#"):
            break
        body = stripped.lstrip("#").strip()
        if not body:
            break
        lines.append(body)
    return " ".join(lines)


def examples_cmd() -> None:
    """List the bundled example programs; run one with `rtask run example:NAME`.

    Example: `rtask examples`, then `rtask run example:case_study` or
    `rtask lint example:corridor`.
    """
    from reactive_dsl.resources import example_programs, examples_dir

    try:
        programs = example_programs()
        where = examples_dir()
    except FileNotFoundError as exc:
        raise fail(str(exc), EXIT_BAD_INPUT) from None
    stdout.print(Text(f"bundled examples, in {where}:", style="bold"))
    width = max((len(name) for name in programs), default=0) + 2
    for name, path in programs.items():
        text = path.read_text("utf-8")
        code = " ".join(line.split("#", 1)[0].strip() for line in text.splitlines())
        stdout.print(Text(name.ljust(width), style="bold") + Text(" ".join(code.split())))
        about = describe(text)
        if about:
            stdout.print(Text(" " * width + about, style="dim"))
    stdout.print(Text("run one: rtask run example:NAME   copy one: rtask init --from NAME"))
