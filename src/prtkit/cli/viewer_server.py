"""A small local web server for the real-time PRT viewer (docs/viewer.md).

``prtkit view BAKED.glb [--light MAP|light.json]`` runs :class:`ViewerServer`:
an :class:`http.server.ThreadingHTTPServer` bound to 127.0.0.1 only that
serves

==============================  ==============================================
URL                             content
==============================  ==============================================
``/`` and ``/assets/...``       the built viewer (package data ``prtkit/data/viewer``)
``/data/model.glb``             the bake given on the command line (a ``.npz``
                                bake is converted to ``.glb`` once, in memory;
                                a CPCA-compressed one stays compressed: the
                                page draws it from the compressed form)
``/data/light.json``            the light JSON given with ``--light``
``/data/env.<ext>``             the environment map given with ``--light``, as is
``/hdri/<file>``                the bundled HDRIs (``prtkit/data/hdri``), as is
``/env/index.json``             the environments the page can pick from
``/env/<name>/sh.json?order=N`` the SH projection of environment ``name`` by
                                :func:`prtkit.lights.project_environment`
                                (exact per-pixel solid angles), as a light JSON
``/env/<name>/pixels.f32``      its equirect radiance as read by prtkit
                                (negatives clamped; cube maps resampled the way
                                :mod:`prtkit.runtimes.gl` does), for the background
==============================  ==============================================

``name`` is ``user`` for the map given with ``--light`` or the stem of a
bundled HDRI.  The page thus shades with exactly the coefficients and pixels
``prtkit render`` would use; it only rotates them.  Nothing else is served:
the URL is matched against this fixed table (static files must resolve to a
regular file inside the built viewer), and a path that decodes to ``..``, a
backslash or NUL is refused with 403 whatever its encoding.  Requests whose
``Host`` header is not this server's loopback address are refused too (a
guard against DNS rebinding).  Error bodies never show a folder, and a client
gets ``request_timeout`` s to send its request (slowloris); see the attributes.

``pixels.f32`` layout: 16-byte header ``b"PRTE"``, then little-endian
uint32 width, height, channels (3), then width * height * 3 float32 values,
row 0 = the image's top row (the texture layout shaders/equirect.glsl expects).
"""

from __future__ import annotations

import contextlib
import errno
import io
import json
import os
import re
import socket
import struct
import sys
import threading
import time
from dataclasses import dataclass, field
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import parse_qs, quote, unquote

import numpy as np

from ..errors import PrtkitError
from ..resources import VIEWER_BUILD_HINT, VIEWER_DIST_ENV, bundled_hdris, viewer_dist

HOST = "127.0.0.1"
BUILD_HINT = VIEWER_BUILD_HINT
DIST_ENV = VIEWER_DIST_ENV
USER_ENV = "user"

_MIME = {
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


def find_dist(dist: str | os.PathLike | None = None) -> Path:
    """The built viewer folder (``dist``, ``$PRTKIT_VIEWER_DIST`` or the package's); PrtkitError if not built."""
    return viewer_dist(dist)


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


@dataclass
class _EnvSource:
    """An environment map the page can use: loaded, resampled and projected on first request."""

    name: str
    path: Path
    label: str
    raw_url: str | None
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _env: object = None
    _pixels: np.ndarray | None = None
    _sh: dict = field(default_factory=dict)

    def environment(self):
        from ..lights import load_environment

        with self._lock:
            if self._env is None:
                self._env = load_environment(self.path)
            return self._env

    def pixels_payload(self) -> bytes:
        env = self.environment()
        with self._lock:
            if self._pixels is None:
                if env.layout == "equirect":
                    px = env.pixels
                else:  # as prtkit.runtimes.gl draws cube maps: resampled to equirect at twice the face size
                    from ..lights import to_equirect

                    px = to_equirect(env, 2 * env.pixels.shape[1])
                self._pixels = np.ascontiguousarray(px, dtype="<f4")
            h, w = self._pixels.shape[:2]
            return b"PRTE" + struct.pack("<III", w, h, 3) + self._pixels.tobytes()

    def sh_payload(self, order: int) -> bytes:
        from ..lights import CONVENTION, project_environment

        env = self.environment()
        with self._lock:
            if order not in self._sh:
                c = project_environment(env, order)
                size = list(env.pixels.shape[:2]) if env.layout == "equirect" else list(env.pixels.shape[:3])
                doc = {
                    "format": "prtkit-light",
                    "version": 1,
                    "order": order,
                    "convention": CONVENTION,
                    "units": "radiance",
                    "source": {
                        "environment": {"path": self.path.name, "layout": env.layout, "size": size},
                        "projection": "prtkit.lights.project_environment (exact texel solid angles)",
                        "n_clamped": int(env.n_clamped),
                    },
                    "coefficients": [[float(v) for v in row] for row in np.asarray(c)],
                }
                self._sh[order] = json.dumps(doc).encode("utf-8")
            return self._sh[order]


class ViewerServer:
    """Serve the built viewer plus one bake and its light on 127.0.0.1 (see the module docstring).

    ``model``: a .glb (served as is) or .npz bake (converted to .glb).
    ``light``: None, a light JSON, or an environment map (anything
    :func:`prtkit.lights.load_environment` reads).  ``port`` 0 picks a free
    port.  Use :meth:`serve_forever` (blocking) or :meth:`start` (a daemon
    thread), then :meth:`close`.
    """

    #: Seconds to send the request line and headers (slowloris) and for each 64 KiB write to be read.
    request_timeout: float = 10.0
    #: The longest request line answered, in bytes; a longer one gets 414.
    max_request_line: int = 8192

    def __init__(self, model, light=None, *, port: int = 0, dist=None, hdri_dir=None):
        self.dist = find_dist(dist)
        self.model_path = Path(model)
        self._model_bytes: bytes | None = None
        if self.model_path.suffix.lower() == ".npz":
            self._model_bytes = _npz_as_glb(self.model_path)
        elif not self.model_path.is_file():
            raise PrtkitError(f"{self.model_path}: no such file")
        self.light_json: Path | None = None
        self.envs: dict[str, _EnvSource] = {}
        self.user_env_raw: tuple[str, Path] | None = None
        if light is not None:
            lp = Path(light)
            if lp.suffix.lower() == ".json":
                self.light_json = lp
            else:
                raw_url = None
                if lp.is_file():
                    raw_url = f"data/env{lp.suffix.lower()}"
                    self.user_env_raw = (f"/data/env{lp.suffix.lower()}", lp)
                self.envs[USER_ENV] = _EnvSource(USER_ENV, lp, f"{lp.name} (given)", raw_url)
        self.hdris = bundled_hdris(hdri_dir)
        for stem, p in self.hdris.items():
            if stem not in self.envs:
                self.envs[stem] = _EnvSource(stem, p, stem.replace("_", " "), f"hdri/{quote(p.name)}")
        try:
            self.httpd = ThreadingHTTPServer((HOST, int(port)), _make_handler(self))
        except OSError as exc:
            raise PrtkitError(
                f"cannot listen on {HOST}:{port} ({exc.strerror or exc}); pick another --port, or 0 for a free one"
            ) from None
        self.httpd.daemon_threads = True
        self._thread: threading.Thread | None = None

    # -- addresses

    @property
    def port(self) -> int:
        return int(self.httpd.server_address[1])

    @property
    def origin(self) -> str:
        return f"http://{HOST}:{self.port}"

    def page_url(self, **extra) -> str:
        """The viewer URL with model and light/environment query parameters (plus ``extra`` ones)."""
        q = {"model": "data/model.glb"}
        if self.light_json is not None:
            q["light"] = "data/light.json"
        elif USER_ENV in self.envs:
            q["env"] = USER_ENV
        q.update({k: str(v) for k, v in extra.items()})
        return f"{self.origin}/?" + "&".join(f"{k}={quote(v, safe=',/.-_')}" for k, v in q.items())

    # -- running

    def start(self) -> ViewerServer:
        self._thread = threading.Thread(target=self.httpd.serve_forever, name="prtkit-view", daemon=True)
        self._thread.start()
        return self

    def serve_forever(self) -> None:
        self.httpd.serve_forever()

    def close(self) -> None:
        if self._thread is not None:
            self.httpd.shutdown()
            self._thread.join(5)
            self._thread = None
        self.httpd.server_close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- routing

    def env_index(self) -> bytes:
        items = [
            {"name": e.name, "label": e.label, "file": e.path.name, "url": e.raw_url, "given": e.name == USER_ENV}
            for e in self.envs.values()
        ]
        return json.dumps(
            {"environments": items, "light": "data/light.json" if self.light_json is not None else None}
        ).encode()

    def resolve(self, path: str, query: dict) -> tuple[int, bytes | Path | None, str]:
        """(status, body: bytes, a file Path or None, content type) for a decoded URL path."""
        if path == "/data/model.glb":
            return 200, (self._model_bytes if self._model_bytes is not None else self.model_path), _MIME[".glb"]
        if path == "/data/light.json" and self.light_json is not None:
            return 200, self.light_json, _MIME[".json"]
        if self.user_env_raw is not None and path == self.user_env_raw[0]:
            p = self.user_env_raw[1]
            return 200, p, _MIME.get(p.suffix.lower(), "application/octet-stream")
        if path.startswith("/hdri/"):
            name = path[len("/hdri/") :]
            for p in self.hdris.values():
                if p.name == name:
                    return 200, p, _MIME.get(p.suffix.lower(), "application/octet-stream")
            return 404, None, ""
        if path == "/env/index.json":
            return 200, self.env_index(), _MIME[".json"]
        if path.startswith("/env/"):
            parts = path.split("/")
            if len(parts) != 4 or parts[2] not in self.envs:
                return 404, None, ""
            src = self.envs[parts[2]]
            if parts[3] == "pixels.f32":
                return 200, src.pixels_payload(), "application/octet-stream"
            if parts[3] == "sh.json":
                from ..lights import MAX_LIGHT_ORDER

                try:
                    order = int(query.get("order", ["3"])[0])
                except ValueError:
                    order = -1
                if not 1 <= order <= MAX_LIGHT_ORDER:
                    return 400, f"order: expected an integer in 1..{MAX_LIGHT_ORDER}\n".encode(), _MIME[".txt"]
                return 200, src.sh_payload(order), _MIME[".json"]
            return 404, None, ""
        if path.startswith("/data/"):
            return 404, None, ""
        # Static files of the built viewer.
        rel = "index.html" if path in ("", "/") else path.lstrip("/")
        target = Path(os.path.realpath(self.dist / rel))  # never raises: a name too long, a loop ... is no file
        if not target.is_relative_to(self.dist) or not os.path.isfile(target):
            return 404, None, ""
        return 200, target, _MIME.get(target.suffix.lower(), "application/octet-stream")


def _npz_as_glb(path: Path) -> bytes:
    """The .glb the page reads.  A compressed bake keeps ``bake.compressed``, which save_glb writes as the
    compressed .glb (cluster and stored weights per vertex, cluster tables; docs/compression.md)."""
    import tempfile

    from ..io.atomic import renames_at_once  # a scratch file read back at once: not renamed at the command's end
    from ..kinds.registry import load_any, save_bake

    bake = load_any(path)  # a texture or wavelet bake gets its own .glb layout (docs/format-bake.md)
    with tempfile.TemporaryDirectory(prefix="prtkit-view-") as d, renames_at_once():
        out = Path(d) / "model.glb"
        save_bake(out, bake)
        return out.read_bytes()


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


def _make_handler(server: ViewerServer):
    allowed_hosts = None

    class Handler(BaseHTTPRequestHandler):
        raw_requestline: bytes
        server_version = "prtkit-view"
        sys_version = ""
        error_message_format = "%(code)d %(explain)s\n"  # no echo of the request line
        error_content_type = _MIME[".txt"]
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
                ctype = _MIME[".txt"]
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
                return self._send(403, b"403 Forbidden: unexpected Host header\n", _MIME[".txt"], head)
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
                status, body, ctype = 500, f"500 {public_message(exc)}\n".encode(), _MIME[".txt"]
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


__all__ = ["ViewerServer", "find_dist", "bundled_hdris", "is_traversal", "BUILD_HINT", "HOST", "DIST_ENV"]
