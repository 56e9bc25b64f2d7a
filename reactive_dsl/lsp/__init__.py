"""The language server behind ``rtask lsp``: diagnostics, completion, hover, quick fixes and
formatting for ``.task`` files in any editor that speaks the Language Server Protocol.

:mod:`reactive_dsl.lsp.analysis` computes on text and offsets (no protocol);
:mod:`reactive_dsl.lsp.server` speaks the protocol (pygls); :mod:`reactive_dsl.lsp.robot`
chooses the robot the documents are linted against. Importing this package imports neither
pygls nor the robot model.
"""
