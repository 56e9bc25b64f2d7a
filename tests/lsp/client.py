"""A minimal Language Server Protocol client: JSON-RPC with Content-Length framing over a pipe.

It spawns ``python -m reactive_dsl.cli lsp`` and frames every message by hand, as an editor
does, so the tests check the bytes on the wire rather than a library's view of them.
"""

from __future__ import annotations

import json
import os
import queue
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any

#: How long a test waits for one message before it fails (the server answers in well under a
#: second on an idle machine; the margin is for a loaded one, never a performance assertion).
WAIT_S = 60.0


class Client:
    """Speaks to one server process; ``request`` waits for the response to its id."""

    def __init__(self, cwd: Path | None = None) -> None:
        env = dict(os.environ)
        root = Path(__file__).resolve().parents[2]
        env["PYTHONPATH"] = str(root) + os.pathsep + env.get("PYTHONPATH", "")
        # The server's stderr goes to a file: a pipe nobody reads could fill and block it.
        self.log = tempfile.TemporaryFile()  # noqa: SIM115 - closed in close()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "reactive_dsl.cli", "lsp", "--stdio"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self.log,
            cwd=cwd,
            env=env,
        )
        self._next = 0
        self.inbox: queue.Queue[dict[str, Any]] = queue.Queue()
        self.notifications: list[dict[str, Any]] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        out = self.proc.stdout
        assert out is not None
        while True:
            headers: dict[str, str] = {}
            while True:
                line = out.readline()
                if not line:
                    return
                line = line.decode("ascii").strip()
                if not line:
                    break
                key, _, value = line.partition(":")
                headers[key.strip().lower()] = value.strip()
            body = out.read(int(headers["content-length"]))
            self.inbox.put(json.loads(body.decode("utf-8")))

    def send(self, message: dict[str, Any]) -> None:
        body = json.dumps({"jsonrpc": "2.0", **message}).encode("utf-8")
        assert self.proc.stdin is not None
        self.proc.stdin.write(f"Content-Length: {len(body)}\r\n\r\n".encode("ascii") + body)
        self.proc.stdin.flush()

    def notify(self, method: str, params: Any) -> None:
        self.send({"method": method, "params": params})

    def request(self, method: str, params: Any) -> Any:
        self._next += 1
        rid = self._next
        self.send({"id": rid, "method": method, "params": params})
        while True:
            msg = self.inbox.get(timeout=WAIT_S)
            if msg.get("id") == rid and "method" not in msg:
                assert "error" not in msg, msg
                return msg.get("result")
            self._other(msg)

    def _other(self, msg: dict[str, Any]) -> None:
        if "method" in msg and "id" in msg:  # a request from the server: answer it
            self.send({"id": msg["id"], "result": None})
        else:
            self.notifications.append(msg)

    def wait_notification(self, method: str, uri: str | None = None) -> dict[str, Any]:
        """The next notification ``method`` (for ``uri``), earlier ones first."""
        for i, msg in enumerate(self.notifications):
            if msg.get("method") == method and (uri is None or msg["params"].get("uri") == uri):
                return self.notifications.pop(i)["params"]
        while True:
            msg = self.inbox.get(timeout=WAIT_S)
            if msg.get("method") == method and (uri is None or msg["params"].get("uri") == uri):
                return msg["params"]
            self._other(msg)

    def initialize(self, root: Path, options: Any = None) -> dict[str, Any]:
        result = self.request(
            "initialize",
            {
                "processId": os.getpid(),
                "rootUri": root.as_uri(),
                "capabilities": {},
                "initializationOptions": options,
            },
        )
        self.notify("initialized", {})
        return result

    def open(self, uri: str, text: str, version: int = 1) -> dict[str, Any]:
        self.notify(
            "textDocument/didOpen",
            {"textDocument": {"uri": uri, "languageId": "task", "version": version, "text": text}},
        )
        return self.wait_notification("textDocument/publishDiagnostics", uri)

    def close(self) -> int:
        """shutdown, exit; the server's exit code."""
        assert self.request("shutdown", None) is None
        self.notify("exit", None)
        try:
            return self.proc.wait(timeout=WAIT_S)
        finally:
            for stream in (self.proc.stdin, self.proc.stdout, self.log):
                if stream is not None:
                    stream.close()

    def stderr(self) -> str:
        self.log.seek(0)
        return self.log.read().decode("utf-8", "replace")

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
