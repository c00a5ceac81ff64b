"""The request handler of prtkit view's server (:mod:`prtkit.cli.viewer_server`): HTTP only, no numpy.

:func:`make_handler` answers GET and HEAD with what ``server.resolve(path, query)`` gives, after the
checks that do not depend on the content: the ``Host`` header must be the server's loopback address
(DNS rebinding), a path that decodes to ``..``, a backslash or NUL is 403 whatever its encoding
(:func:`is_traversal`), the request line is at most ``server.max_request_line`` bytes (414), and it
must arrive within ``server.request_timeout`` s of the connection opening (slowloris).  Error bodies
never show a folder (:func:`public_message`).
"""

from __future__ import annotations

import contextlib
import errno
import io
import re
import socket
import sys
import time
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler
from pathlib import Path
from urllib.parse import parse_qs, unquote

HOST = "127.0.0.1"

MIME = {
    ".html": "text/html; charset=utf-8",
    ".js": "text/javascript; charset=utf-8",
    ".mjs": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".json": "application/json; charset=utf-8",
    ".map": "application/json; charset=utf-8",
    ".svg": "image/svg+xml",
    ".png": "image/png",
    ".jpg": "image/jpeg",
    ".ico": "image/x-icon",
    ".wasm": "application/wasm",
    ".glb": "model/gltf-binary",
    ".gltf": "model/gltf+json",
    ".exr": "image/x-exr",
    ".hdr": "image/vnd.radiance",
    ".txt": "text/plain; charset=utf-8",
}


def public_message(exc: BaseException) -> str:
    """The first line of ``exc``'s message with every absolute path cut to its base name (for a response body)."""
    return re.sub(r"(?<![^\s'\"(=])(?:[A-Za-z]:)?[\\/](?:[^\s'\"\\/]+[\\/])*", "", (str(exc).splitlines() or [""])[0])


def _decode_fully(path: str, rounds: int = 4) -> str:
    """Percent-decode repeatedly (so %252e%252e is seen as ..) for the traversal check."""
    for _ in range(rounds):
        nxt = unquote(path)
        if nxt == path:
            break
        path = nxt
    return path


def is_traversal(raw_path: str) -> bool:
    """True if the URL path, decoded any number of times, holds a '..' segment, a backslash or NUL."""
    p = _decode_fully(raw_path)
    if "\\" in p or "\x00" in p:
        return True
    return ".." in p.split("/")


def _log(msg: str) -> None:
    print(f"prtkit view: {msg}", file=sys.stderr, flush=True)


class _HeadReader(socket.SocketIO):
    """Socket input that times out ``timeout`` s after the connection opened, however slowly bytes trickle in."""

    def __init__(self, sock: socket.socket, timeout: float) -> None:
        super().__init__(sock, "rb")
        self.sock, self.timeout, self.deadline = sock, timeout, time.monotonic() + timeout

    def readinto(self, b) -> int:
        if (left := self.deadline - time.monotonic()) <= 0:
            raise TimeoutError("request not received in time")
        self.sock.settimeout(min(left, self.timeout))  # Handler._send sets it back for its writes
        return super().readinto(b) or 0


def make_handler(server):
    allowed_hosts = None

    class Handler(BaseHTTPRequestHandler):
        raw_requestline: bytes
        server_version = "prtkit-view"
        sys_version = ""
        error_message_format = "%(code)d %(explain)s\n"  # no echo of the request line
        error_content_type = MIME[".txt"]
        default_request_version = "HTTP/1.0"  # so a line without a version is answered with a status line

        def log_message(self, fmt, *args):  # quiet: the terminal shows only the URL and errors
            pass

        def setup(self) -> None:  # one request per connection (HTTP/1.0): the deadline covers it
            super().setup()
            self.rfile.close()
            self.rfile = io.BufferedReader(_HeadReader(self.connection, server.request_timeout))

        def handle(self) -> None:
            with contextlib.suppress(ConnectionError, TimeoutError):  # the client went away or stopped reading
                super().handle()

        def parse_request(self) -> bool:
            if len(self.raw_requestline) <= server.max_request_line:
                return super().parse_request()
            self.requestline = self.request_version = self.command = ""
            self.send_error(414)
            return False

        def _send(self, status: int, body: bytes | Path | None, ctype: str, head: bool) -> None:
            if body is None:
                body = f"{status} {HTTPStatus(status).phrase}\n".encode()
                ctype = MIME[".txt"]
            data = memoryview(body.read_bytes() if isinstance(body, Path) else body)
            self.send_response(status)
            self.send_header("Content-Type", ctype)
            self.send_header("Content-Length", str(len(data)))
            self.send_header("Cache-Control", "no-store")
            self.send_header("X-Content-Type-Options", "nosniff")
            self.end_headers()
            if not head:
                self.connection.settimeout(server.request_timeout)
                try:  # in chunks: request_timeout bounds each one, not the whole (large bakes, slow pages)
                    for i in range(0, len(data), 1 << 16):
                        self.wfile.write(data[i : i + (1 << 16)])
                except (ConnectionError, TimeoutError):
                    self.close_connection = True

        def _handle(self, head: bool) -> None:
            nonlocal allowed_hosts
            if allowed_hosts is None:
                allowed_hosts = {f"{HOST}:{server.port}", f"localhost:{server.port}"}
            host = (self.headers.get("Host") or "").strip().lower()
            if host not in allowed_hosts:
                return self._send(403, b"403 Forbidden: unexpected Host header\n", MIME[".txt"], head)
            # Split by hand: urlsplit would read "//host/x" as a network location.
            raw_path, _, query = self.path.split("#", 1)[0].partition("?")
            if not raw_path.startswith("/") or is_traversal(raw_path):
                return self._send(403, None, "", head)
            path = unquote(raw_path)
            try:
                status, body, ctype = server.resolve(path, parse_qs(query))
                if isinstance(body, Path):
                    body = body.read_bytes()
            except Exception as exc:  # a given file gone or unreadable, a broken map (PrtkitError): no folder shown
                _log(f"{path!a}: {type(exc).__name__}: {exc}")
                status, body, ctype = 500, f"500 {public_message(exc)}\n".encode(), MIME[".txt"]
                if isinstance(exc, OSError):
                    status, body, ctype = (403 if exc.errno == errno.EACCES else 404), None, ""
            self._send(status, body, ctype, head)

        def do_GET(self):
            self._handle(False)

        def do_HEAD(self):
            self._handle(True)

        def _refuse(self):
            self.send_response(405)
            self.send_header("Allow", "GET, HEAD")
            self.send_header("Content-Length", "0")
            self.end_headers()

        do_POST = do_PUT = do_DELETE = do_PATCH = do_OPTIONS = _refuse

    return Handler


__all__ = ["HOST", "MIME", "is_traversal", "make_handler", "public_message"]
