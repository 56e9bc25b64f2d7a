"""Diagnostics for CI tools: GitHub workflow commands and SARIF 2.1.0 (code scanning).

Both come from the same :class:`~reactive_dsl.language.Diagnostic` objects as the text and
JSON output. Formats: GitHub's ``::error file=F,line=L,col=C,endLine=..,endColumn=..,
title=CODE::message`` workflow command, and the OASIS SARIF 2.1.0 log (one run, one rule per
code used).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from reactive_dsl import __version__
from reactive_dsl.language import Diagnostic
from reactive_dsl.language.codes import lookup

SARIF_SCHEMA = "https://json.schemastore.org/sarif-2.1.0.json"


def _escape_data(text: str) -> str:
    return text.replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")


def _escape_property(text: str) -> str:
    return _escape_data(text).replace(":", "%3A").replace(",", "%2C")


def _message(d: Diagnostic) -> str:
    return f"{d.message} (hint: {d.hint})" if d.hint else d.message


def github_line(file: str, d: Diagnostic) -> str:
    """One GitHub Actions workflow command annotating ``file`` at the diagnostic's span."""
    s = d.span
    props = {
        "file": file,
        "line": s.line,
        "col": s.column,
        "endLine": s.end_line,
        "endColumn": s.end_column,
        "title": f"{d.code} {lookup(d.code).name}",
    }
    head = ",".join(f"{k}={_escape_property(str(v))}" for k, v in props.items())
    return f"::{d.severity} {head}::{_escape_data(f'{d.code}: {_message(d)}')}"


def sarif_log(results: list[tuple[str, list[Diagnostic]]]) -> dict[str, Any]:
    """A SARIF 2.1.0 log of every file's diagnostics (``results``: ``(file, diagnostics)``)."""
    codes = sorted({d.code for _, ds in results for d in ds})
    rules = []
    for code in codes:
        c = lookup(code)
        rules.append(
            {
                "id": code,
                "name": c.name,
                "shortDescription": {"text": c.summary},
                "defaultConfiguration": {"level": c.severity},
            }
        )
    out = []
    for file, diagnostics in results:
        for d in diagnostics:
            s = d.span
            out.append(
                {
                    "ruleId": d.code,
                    "ruleIndex": codes.index(d.code),
                    "level": d.severity,
                    "message": {"text": _message(d)},
                    "locations": [
                        {
                            "physicalLocation": {
                                "artifactLocation": {"uri": Path(file).as_posix()},
                                "region": {
                                    "startLine": s.line,
                                    "startColumn": s.column,
                                    "endLine": s.end_line,
                                    "endColumn": s.end_column,
                                },
                            }
                        }
                    ],
                }
            )
    driver = {"name": "rtask", "version": __version__, "rules": rules}
    run = {"tool": {"driver": driver}, "results": out}
    return {"version": "2.1.0", "$schema": SARIF_SCHEMA, "runs": [run]}
