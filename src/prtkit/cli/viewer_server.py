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
                                page draws it from the compressed form); 404
                                when none was given (the page then waits for
                                a bake dropped or picked in it)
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
The request handler (those checks, HTTP only) is :mod:`prtkit.cli.viewer_http`.

``pixels.f32`` layout: 16-byte header ``b"PRTE"``, then little-endian
uint32 width, height, channels (3), then width * height * 3 float32 values,
row 0 = the image's top row (the texture layout shaders/equirect.glsl expects).
"""

from __future__ import annotations

import json
import os
import struct
import threading
from dataclasses import dataclass, field
from http.server import ThreadingHTTPServer
from pathlib import Path
from urllib.parse import quote

import numpy as np

from ..errors import PrtkitError
from ..resources import VIEWER_BUILD_HINT, VIEWER_DIST_ENV, bundled_hdris, viewer_dist
from .viewer_http import HOST, is_traversal, make_handler
from .viewer_http import MIME as _MIME

BUILD_HINT = VIEWER_BUILD_HINT
DIST_ENV = VIEWER_DIST_ENV
USER_ENV = "user"


def find_dist(dist: str | os.PathLike | None = None) -> Path:
    """The built viewer folder (``dist``, ``$PRTKIT_VIEWER_DIST`` or the package's); PrtkitError if not built."""
    return viewer_dist(dist)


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

    ``model``: a .glb (served as is) or .npz bake (converted to .glb), or None: the page opens empty
    (``model=`` in :meth:`page_url`) and waits for a bake dropped or picked in it.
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
        self.model_path = None if model is None else Path(model)
        self._model_bytes: bytes | None = None
        if self.model_path is None:
            pass
        elif self.model_path.suffix.lower() == ".npz":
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
            self.httpd = ThreadingHTTPServer((HOST, int(port)), make_handler(self))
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
        """The viewer URL with model and light/environment query parameters (plus ``extra`` ones); ``model=``
        is empty without a bake (the page's "drop a bake" state, viewer/src/core/bake_files.ts)."""
        q = {"model": "" if self.model_path is None else "data/model.glb"}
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
        if path == "/data/model.glb" and self.model_path is not None:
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


__all__ = ["ViewerServer", "find_dist", "bundled_hdris", "is_traversal", "BUILD_HINT", "HOST", "DIST_ENV"]
