"""``rtask lsp``: the language server, on standard input and output."""

from __future__ import annotations

from typing import Annotated

import typer

from reactive_dsl.cli.common import fail


def lsp_cmd(
    stdio: Annotated[
        bool,
        typer.Option("--stdio", help="Speak on standard input/output (the default and only way)."),
    ] = True,
) -> None:
    """Run the language server for `.task` files (diagnostics, completion, hover, fixes, fmt).

    Editors start it themselves; the robot for lint is the bundled arm unless the client's
    initializationOptions name one ({"robot": FILE}) or the workspace root holds one
    <stem>.robot.toml beside its robot file.

    Example: `rtask lsp` (started by an editor over stdio; see the editors/ folder).
    """
    try:
        from reactive_dsl.lsp.server import serve
    except ImportError as e:
        raise fail(
            f"the language server needs pygls ({e.name} is missing): "
            "pip install 'reactive-dsl[lsp]'"
        ) from None
    serve()
