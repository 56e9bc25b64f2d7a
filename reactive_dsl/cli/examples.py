"""``rtask examples``: the example programs that ship in the package, and where they are."""

from __future__ import annotations

from rich.table import Table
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
    table = Table(title=f"bundled examples ({where})", title_justify="left", show_lines=False)
    table.add_column("name", style="bold", no_wrap=True)
    table.add_column("program")
    table.add_column("what it shows")
    for name, path in programs.items():
        text = path.read_text("utf-8")
        body = " ".join(
            line.split("#", 1)[0].strip() for line in text.splitlines() if line.split("#", 1)[0]
        )
        table.add_row(Text(name), Text(" ".join(body.split())), Text(describe(text)))
    stdout.print(table)
    stdout.print(Text("run one: rtask run example:NAME   copy one: rtask init --from NAME"))
