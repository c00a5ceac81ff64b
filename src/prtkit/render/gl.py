"""Offscreen OpenGL rendering of PRT results (docs/rendering.md).

A headless EGL context through moderngl (Mesa llvmpipe on a CPU-only
machine) draws a baked mesh whose **vertex shader** evaluates the seed's
per-vertex dot product

    B[v, c] = sum_k T[v, c', k] L[k, c]      (Sloan, Kautz & Snyder 2002, eq. 2)

with the transfer T (V, C, order**2) in an RGBA32F texture indexed by
``gl_VertexID`` and the light L (order**2, 3) in a uniform array; the
fragment shader tone-maps the interpolated radiance to sRGB.  It is the GPU
twin of :func:`prtkit.render.relight.relight`: a pixel on a vertex shows that
vertex's relit colour after :func:`tone_map`.

Conventions
-----------
* Frame: glTF, +Y up (docs/conventions.md).  The camera looks at the centre
  of the mesh's bounding sphere with +Y up.
* Camera angles (:func:`orbit_camera`): YAW degrees about +Y, 0 = the camera
  on +Z looking toward -Z, positive yaw moves it toward +X (the convention's
  right-handed yaw); PITCH degrees of elevation, positive = above the centre
  looking down; DIST in units of the bounding radius.
* Matrices are OpenGL's: column vectors, right-handed eye space looking down
  -Z, clip z in [-w, w], window depth (z_ndc + 1) / 2.  Pixel (row i from the
  top, column j from the left) has its centre at window (j + 1/2, H - i - 1/2).
* Tone map: display = srgb(clamp(radiance * 2**EV, 0, 1)), the same as
  ``prtkit relight -o x.ply``; 8-bit output rounds to nearest.
* Background: an equirect environment looked up per pixel along the camera
  ray ``w``, at ``R^T w`` when the light was rotated by R (so the background
  turns with the SH light); or a solid display-space colour.

The GLSL lives in ``prtkit/shaders`` with no ``#version`` line; see
:func:`shader_source`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import PrtkitError
from ..io.images import linear_to_srgb, srgb_to_linear

#: Width in texels of the transfer texture: WebGL2 guarantees 2048.
TRANSFER_TEXTURE_WIDTH = 2048
#: Default vertical field of view (degrees).
DEFAULT_FOV = 35.0
#: Margin of the "auto" camera: the bounding sphere fills 1/MARGIN of the shorter side.
AUTO_MARGIN = 1.08
#: Default camera angles of "auto": a little above, from the front.
AUTO_YAW, AUTO_PITCH = 0.0, 15.0

_TARGETS = {
    "gl330": "#version 330 core\n",
    # WebGL2 / GLSL ES 3.00; a desktop GL 4.3+ context (ARB_ES3_compatibility) compiles it too.
    "es300": "#version 300 es\nprecision highp float;\nprecision highp int;\nprecision highp sampler2D;\n",
}
_INCLUDE = re.compile(r'^[ \t]*#include[ \t]+"([^"]+)"[ \t]*$', re.M)


# --------------------------------------------------------------------------- shaders


def _shader_file(name: str) -> str:
    try:
        return resources.files("prtkit.shaders").joinpath(name).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise PrtkitError(f"shader {name!r} is missing from prtkit/shaders") from None


def resolve_includes(name: str) -> str:
    """Text of shader file ``name`` with each ``#include "f.glsl"`` line replaced by that file, recursively.

    Each file is included at most once per program (later includes of it,
    direct or nested, become a comment), the way ``#pragma once`` works, so
    include cycles end too.
    """
    done: set[str] = set()

    def expand(fname: str) -> str:
        done.add(fname)

        def sub(m):
            inc = m.group(1)
            if inc in done:
                return f"// (already included: {inc})"
            return f"// begin {inc}\n{expand(inc)}\n// end {inc}"

        return _INCLUDE.sub(sub, _shader_file(fname))

    return expand(name)


def shader_source(name: str, target: str = "gl330", defines: dict | None = None) -> str:
    """Complete GLSL for shader file ``name``: ``#version`` for ``target``, ``#define``s, includes resolved.

    ``target`` is "gl330" (desktop core profile) or "es300" (WebGL2 / GLSL
    ES 3.00).  ``defines`` maps macro names to values, e.g. for
    prt_diffuse.vert ``{"PRT_CHANNELS": 3, "PRT_QUADS": 4}``.
    """
    if target not in _TARGETS:
        raise ValueError(f"target: expected one of {', '.join(_TARGETS)}, got {target!r}")
    head = _TARGETS[target] + "".join(f"#define {k} {v}\n" for k, v in (defines or {}).items())
    # #line keeps compiler messages pointing at the file's own line numbers (roughly, past includes).
    return head + "#line 1\n" + resolve_includes(name)


# ---------------------------------------------------------------------------- camera


def bounding_sphere(positions) -> tuple[np.ndarray, float]:
    """(centre (3,), radius) of positions (V, 3): the box centre and the farthest vertex from it.

    Not the minimal enclosing sphere (it can be a little larger), but cheap,
    deterministic, and what "auto" framing and DIST units refer to.
    """
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) == 0:
        raise ValueError(f"positions: expected shape (V, 3) with V > 0, got {p.shape}")
    c = 0.5 * (p.min(0) + p.max(0))
    r = float(np.sqrt(((p - c) ** 2).sum(1).max()))
    return c, (r if r > 0 else 1.0)


def look_at(eye, target, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """OpenGL view matrix (4, 4): world -> eye space, the eye looking down -Z with ``up`` on screen up."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    f = target - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    n = np.linalg.norm(s)
    if n < 1e-9:
        raise ValueError("camera: the view direction is parallel to up (+Y); use |pitch| < 90")
    s /= n
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL projection matrix (4, 4) (gluPerspective): clip z in [-w, w] between near and far."""
    t = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = t / aspect, t
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


@dataclass(frozen=True)
class Camera:
    """A perspective pinhole camera for a width x height image, looking from ``eye`` at ``target``, +Y up.

    ``fov_y`` is the vertical field of view in degrees; ``near``/``far`` are
    eye-space distances.  The matrices are float64 (uploaded as float32).
    """

    eye: tuple
    target: tuple
    width: int
    height: int
    fov_y: float = DEFAULT_FOV
    near: float = 0.01
    far: float = 100.0

    @property
    def view(self) -> np.ndarray:
        return look_at(self.eye, self.target)

    @property
    def projection(self) -> np.ndarray:
        return perspective(self.fov_y, self.width / self.height, self.near, self.far)

    @property
    def view_projection(self) -> np.ndarray:
        return self.projection @ self.view

    def project(self, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Project world points (N, 3): (pixel_xy (N, 2), window depth (N,), in_front (N,) bool).

        pixel_xy is (x from the left edge, y from the top edge) in pixels, so
        the pixel in row i, column j covers [j, j+1) x [i, i+1); depth is the
        GL window depth in [0, 1] the depth buffer holds.
        """
        p = np.asarray(points, dtype=np.float64)
        clip = np.c_[p, np.ones(len(p))] @ self.view_projection.T
        w = clip[:, 3]
        ndc = clip[:, :3] / w[:, None]
        x = (ndc[:, 0] + 1.0) * 0.5 * self.width
        y = (1.0 - ndc[:, 1]) * 0.5 * self.height
        return np.c_[x, y], (ndc[:, 2] + 1.0) * 0.5, w > 0


def orbit_camera(
    positions,
    width: int,
    height: int,
    yaw: float = AUTO_YAW,
    pitch: float = AUTO_PITCH,
    dist: float | None = None,
    fov_y: float = DEFAULT_FOV,
) -> Camera:
    """A camera on a sphere around the mesh's bounding sphere (centre c, radius r), looking at c, +Y up.

    eye = c + dist r (sin(yaw) cos(pitch), sin(pitch), cos(yaw) cos(pitch)),
    angles in degrees (yaw 0 = on +Z; pitch = elevation).  ``dist`` None
    frames the bounding sphere: r / sin(half the smaller field of view),
    times :data:`AUTO_MARGIN`.
    """
    if not (-90.0 < pitch < 90.0):
        raise ValueError(f"camera: pitch must be in (-90, 90) degrees, got {pitch:g}")
    c, r = bounding_sphere(positions)
    if dist is None:
        half_y = math.radians(fov_y) / 2.0
        half_x = math.atan(math.tan(half_y) * width / height)
        dist = AUTO_MARGIN / math.sin(min(half_x, half_y))
    if not (dist > 0 and math.isfinite(dist)):
        raise ValueError(f"camera: distance must be positive, got {dist:g}")
    y, p = math.radians(yaw), math.radians(pitch)
    d = np.array([math.sin(y) * math.cos(p), math.sin(p), math.cos(y) * math.cos(p)])
    eye = c + dist * r * d
    # Depth range around the sphere, with room so nothing on the sphere is clipped.
    near = max((dist - 1.0) * r * 0.9, dist * r * 1e-3)
    far = (dist + 1.0) * r * 1.1
    return Camera(tuple(eye), tuple(c), int(width), int(height), fov_y, near, far)


def parse_camera(text: str) -> tuple[float, float, float | None]:
    """``"auto"`` or ``"YAW,PITCH[,DIST]"`` -> (yaw, pitch, dist or None); ValueError naming --camera."""
    t = (text or "").strip().lower()
    if t == "auto":
        return AUTO_YAW, AUTO_PITCH, None
    try:
        vals = [float(v) for v in t.split(",")]
    except ValueError:
        vals = []
    if len(vals) not in (2, 3) or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"--camera: expected auto or YAW,PITCH[,DIST] (degrees, bounding radii), got {text!r}")
    if not -90.0 < vals[1] < 90.0:
        raise ValueError(f"--camera: pitch must be in (-90, 90) degrees, got {vals[1]:g}")
    if len(vals) == 3 and vals[2] <= 0:
        raise ValueError(f"--camera: DIST must be positive (units of the bounding radius), got {vals[2]:g}")
    return vals[0], vals[1], (vals[2] if len(vals) == 3 else None)


def parse_size(text: str, lo: int = 16, hi: int = 8192) -> tuple[int, int]:
    """``"WxH"`` or ``"N"`` (square) -> (width, height), each in lo..hi; ValueError naming --size."""
    m = re.fullmatch(r"\s*(\d+)\s*(?:[xX]\s*(\d+))?\s*", text or "")
    if m:
        w = int(m.group(1))
        h = int(m.group(2)) if m.group(2) else w
        if lo <= w <= hi and lo <= h <= hi:
            return w, h
    raise ValueError(f"--size: expected WxH with W and H in {lo}..{hi}, got {text!r}")


# ------------------------------------------------------------------------- tone map


def tone_map(radiance, exposure: float = 0.0) -> np.ndarray:
    """Display values uint8 (..., 3) of linear radiance: round(255 srgb(clamp(radiance 2**EV, 0, 1))).

    The numpy twin of shaders/tonemap.glsl.
    """
    v = linear_to_srgb(np.asarray(radiance, dtype=np.float64) * 2.0 ** float(exposure))
    return np.round(v * 255.0).astype(np.uint8)


def _pack_light(light, quads: int) -> np.ndarray:
    """(order**2, 3) -> (3 * quads, 4) float32: row c * quads + j = L[4j .. 4j+3, c], zero padded."""
    L = np.asarray(light, dtype=np.float64)
    out = np.zeros((3, quads * 4))
    out[:, : L.shape[0]] = L.T
    return out.reshape(3 * quads, 4).astype(np.float32)


def _pack_transfer(transfer, quads: int) -> np.ndarray:
    """(V, C, order**2) -> (V * C * quads, 4) float32 texels in the layout of prt_diffuse.vert."""
    t = np.asarray(transfer, dtype=np.float32)
    v, c, n2 = t.shape
    out = np.zeros((v, c, quads * 4), np.float32)
    out[:, :, :n2] = t
    return out.reshape(v * c * quads, 4)


# ------------------------------------------------------------------------- renderer


def transfer_texture(ctx, texels, what: str = "transfer"):
    """Upload texels (N, 4) float32 as an RGBA32F texture read row-major by index: (texture, width in texels).

    Width :data:`TRANSFER_TEXTURE_WIDTH` (or the GL maximum if more rows are needed); NEAREST filtering.
    """
    width = TRANSFER_TEXTURE_WIDTH
    max_size = int(ctx.info["GL_MAX_TEXTURE_SIZE"])
    if -(-len(texels) // width) > max_size:
        width = max_size
    rows = -(-len(texels) // width)
    if rows > max_size:
        raise PrtkitError(f"transfer of {what} does not fit a {max_size}^2 texture")
    data = np.zeros((rows * width, 4), np.float32)
    data[: len(texels)] = texels
    texture = ctx.texture((width, rows), 4, data.tobytes(), dtype="f4")
    texture.filter = (0x2600, 0x2600)  # GL_NEAREST: texels are fetched by index, never filtered
    return texture, width


def create_context():
    """A standalone (headless) moderngl context on EGL, OpenGL >= 3.3; PrtkitError saying what to install."""
    try:
        import moderngl
    except ImportError:
        raise PrtkitError("offscreen rendering needs the moderngl package (pip install moderngl)") from None
    try:
        return moderngl.create_standalone_context(require=330, backend="egl")
    except Exception as exc:  # moderngl raises plain Exception subclasses for EGL failures
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise PrtkitError(
            f"cannot create a headless OpenGL context through EGL ({msg}); install "
            f"libegl1 libegl-mesa0 libgl1-mesa-dri (Mesa llvmpipe works without a GPU)"
        ) from None


class PrtMesh:
    """A bake's mesh and one transfer set on the GPU of an :class:`OffscreenRenderer`.

    ``positions`` (V, 3), ``faces`` (F, 3) int, ``transfer`` (V, C, order**2)
    with C in (1, 3).  The light given at draw time must be (order**2, 3).
    """

    def __init__(self, renderer: OffscreenRenderer, positions, faces, transfer):
        t = np.asarray(transfer)
        p = np.asarray(positions, dtype=np.float32)
        f = np.asarray(faces)
        if t.ndim != 3 or t.shape[1] not in (1, 3) or t.shape[0] != len(p):
            raise ValueError(f"transfer: expected shape ({len(p)}, 1|3, order**2), got {t.shape}")
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(f"positions: expected shape (V, 3), got {p.shape}")
        if f.ndim != 2 or f.shape[1] != 3 or (f.size and (f.min() < 0 or f.max() >= len(p))):
            raise ValueError(f"faces: expected (F, 3) indices into {len(p)} vertices")
        ctx = renderer.ctx
        self.renderer = renderer
        self.order = int(round(math.sqrt(t.shape[2])))
        if self.order**2 != t.shape[2]:
            raise ValueError(f"transfer: last axis {t.shape[2]} is not a square order**2")
        self.channels = int(t.shape[1])
        self.quads = -(-t.shape[2] // 4)
        self.n_vertices = len(p)
        self.bounds = bounding_sphere(p)
        self.program = renderer.program(
            "prt_diffuse.vert", "prt.frag", {"PRT_CHANNELS": self.channels, "PRT_QUADS": self.quads}
        )
        self.texture, self.tex_width = transfer_texture(
            ctx, _pack_transfer(t, self.quads), f"{len(p)} vertices x {self.channels * self.quads} texels"
        )
        self.vbo = ctx.buffer(p.tobytes())
        self.ibo = ctx.buffer(f.astype(np.uint32).tobytes())
        self.vao = ctx.vertex_array(
            self.program, [(self.vbo, "3f", "aPosition")], index_buffer=self.ibo, index_element_size=4
        )

    def draw(self, light, camera: Camera, exposure_scale: float, linear: bool) -> None:
        L = np.asarray(light)
        if L.ndim != 2 or L.shape[1] != 3:
            raise ValueError(f"light: expected shape (order**2, 3), got {L.shape}")
        if L.shape[0] != self.order**2:
            raise ValueError(
                f"light: order {int(round(math.sqrt(L.shape[0])))} does not match the transfer's "
                f"order {self.order}; re-project it with 'prtkit light SOURCE --order {self.order}'"
            )
        prog = self.program
        prog["uViewProj"].write(camera.view_projection.T.astype(np.float32).tobytes())
        prog["uLight"].write(_pack_light(L, self.quads).tobytes())
        prog["uTexWidth"].value = self.tex_width
        prog["uExposureScale"].value = exposure_scale
        prog["uOutputLinear"].value = int(linear)
        prog["uTransfer"].value = 0
        self.texture.use(0)
        self.vao.render()

    def release(self) -> None:
        for o in (self.vao, self.vbo, self.ibo, self.texture):
            o.release()


class OffscreenRenderer:
    """Headless renderer of a fixed image size (width, height); reuse it for many frames.

    ``samples`` > 1 renders with that many MSAA samples per pixel (smoother
    silhouettes; a pixel then averages its samples instead of showing its
    centre).  Use as a context manager or call :meth:`release`.
    """

    def __init__(self, width: int, height: int, *, samples: int = 4):
        self.width, self.height = int(width), int(height)
        self.ctx = create_context()
        self.samples = max(0, int(samples)) if samples and samples > 1 else 0
        if self.samples:
            self.samples = min(self.samples, int(self.ctx.info.get("GL_MAX_SAMPLES", 4)))
        self._programs: dict = {}
        self._fbos: dict = {}
        self._env_cache: tuple | None = None
        self._bg_vao = None

    # -- resources

    def program(self, vert: str, frag: str, defines: dict | None = None):
        key = (vert, frag, tuple(sorted((defines or {}).items())))
        if key not in self._programs:
            try:
                self._programs[key] = self.ctx.program(
                    vertex_shader=shader_source(vert, "gl330", defines),
                    fragment_shader=shader_source(frag, "gl330", defines),
                )
            except Exception as exc:
                raise PrtkitError(
                    f"shader {vert}/{frag} failed to compile: {' '.join(str(exc).split())[:300]}"
                ) from None
        return self._programs[key]

    def mesh(self, positions, faces, transfer) -> PrtMesh:
        """Upload a mesh and its transfer (V, C, order**2)."""
        return PrtMesh(self, positions, faces, transfer)

    def _fbo(self, linear: bool, depth: bool):
        key = (linear, depth)
        if key not in self._fbos:
            ctx, size = self.ctx, (self.width, self.height)
            dtype = "f4" if linear else "f1"
            if self.samples and not depth:
                ms = ctx.framebuffer(
                    ctx.renderbuffer(size, 4, samples=self.samples, dtype=dtype),
                    ctx.depth_renderbuffer(size, samples=self.samples),
                )
            else:
                ms = None
            resolve = ctx.framebuffer(ctx.texture(size, 4, dtype=dtype), ctx.depth_texture(size))
            self._fbos[key] = (ms, resolve)
        return self._fbos[key]

    def _env_texture(self, env_pixels: np.ndarray):
        # Keep the last environment on the GPU: turntables and grids reuse it every frame.
        if self._env_cache is not None and self._env_cache[0] is env_pixels:
            return self._env_cache[1]
        if self._env_cache is not None:
            self._env_cache[1].release()
        h, w = env_pixels.shape[:2]
        rgba = np.ones((h, w, 4), np.float32)
        rgba[..., :3] = env_pixels
        tex = self.ctx.texture((w, h), 4, np.ascontiguousarray(rgba).tobytes(), dtype="f4")
        tex.filter = (0x2600, 0x2600)  # GL_NEAREST: the shader filters by hand
        self._env_cache = (env_pixels, tex)
        return tex

    # -- drawing

    def render(
        self,
        mesh: PrtMesh | None,
        light,
        camera: Camera,
        *,
        exposure: float = 0.0,
        background=(0.2, 0.2, 0.2),
        env_rotation=None,
        linear: bool = False,
        depth: bool = False,
    ):
        """One frame: (H, W, 3) uint8 sRGB, or float32 radiance * 2**EV when ``linear``; row 0 at the top.

        ``background``: an (H, 2H, 3) equirect radiance array (or an
        :class:`prtkit.lights.Environment`) drawn along each pixel's camera
        ray at ``env_rotation^T w`` (``env_rotation`` is the 3x3 rotation the
        light was turned by, default identity); or R,G,B display values in
        [0, 1] (converted to linear for ``linear`` output, not exposed).
        ``depth`` also returns the window depth (H, W) float32 (1 = empty),
        rendered without MSAA.
        """
        if camera.width != self.width or camera.height != self.height:
            raise ValueError(f"camera is {camera.width}x{camera.height} but the renderer is {self.width}x{self.height}")
        ctx = self.ctx
        ms, resolve = self._fbo(linear, depth)
        target = ms or resolve
        target.use()
        ctx.viewport = (0, 0, self.width, self.height)
        scale = float(2.0 ** float(exposure))
        env = _env_pixels(background)
        if env is None:
            rgb = np.asarray(background, dtype=np.float64).reshape(3)
            if linear:
                rgb = srgb_to_linear(np.clip(rgb, 0, 1))
            target.clear(float(rgb[0]), float(rgb[1]), float(rgb[2]), 1.0, depth=1.0)
        else:
            target.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
            ctx.disable(ctx.DEPTH_TEST)
            prog = self.program("background.vert", "background.frag")
            rot = np.eye(3) if env_rotation is None else np.asarray(env_rotation, dtype=np.float64)
            # GLSL reads matrices column-major, so R's rows written in order arrive as R^T.
            prog["uEnvFromWorld"].write(np.ascontiguousarray(rot, dtype=np.float32).tobytes())
            prog["uInvViewProj"].write(np.linalg.inv(camera.view_projection).T.astype(np.float32).tobytes())
            prog["uEye"].value = tuple(float(v) for v in camera.eye)
            prog["uExposureScale"].value = scale
            prog["uOutputLinear"].value = int(linear)
            prog["uEnv"].value = 0
            self._env_texture(env).use(0)
            if self._bg_vao is None:
                self._bg_vao = ctx.vertex_array(prog, [])
            self._bg_vao.render(vertices=3)
        if mesh is not None:
            ctx.enable(ctx.DEPTH_TEST)
            mesh.draw(light, camera, scale, linear)
            ctx.disable(ctx.DEPTH_TEST)
        if ms is not None:
            ctx.copy_framebuffer(resolve, ms)
        if linear:
            img = np.frombuffer(resolve.read(components=3, dtype="f4"), np.float32)
        else:
            img = np.frombuffer(resolve.read(components=3, dtype="f1"), np.uint8)
        img = img.reshape(self.height, self.width, 3)[::-1].copy()
        if not depth:
            return img
        d = np.frombuffer(resolve.read(components=1, attachment=-1, dtype="f4"), np.float32)
        return img, d.reshape(self.height, self.width)[::-1].copy()

    def release(self) -> None:
        for ms, res in self._fbos.values():
            for fb in (ms, res):
                if fb is not None:
                    for a in list(fb.color_attachments) + [fb.depth_attachment]:
                        a.release()
                    fb.release()
        self._fbos.clear()
        if self._env_cache is not None:
            self._env_cache[1].release()
            self._env_cache = None
        for p in self._programs.values():
            p.release()
        self._programs.clear()
        self.ctx.release()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()


def _env_pixels(background):
    """An equirect (H, 2H, 3) float32 array from ``background`` if it is an environment, else None."""
    from ..lights.envmap import Environment

    if isinstance(background, Environment):
        if background.layout == "equirect":
            return background.pixels
        # Cube maps: resampled once to equirect at twice the face size, enough to keep their detail.
        return _cube_as_equirect(background)
    a = np.asarray(background) if not isinstance(background, (tuple, list)) else None
    if a is not None and a.ndim == 3:
        if a.shape[2] != 3 or a.shape[1] != 2 * a.shape[0]:
            raise ValueError(f"background: expected an equirect (H, 2H, 3) array, got {a.shape}")
        return np.ascontiguousarray(a, dtype=np.float32)
    return None


_CUBE_CACHE: dict = {}


def _cube_as_equirect(env):
    from ..lights.envmap import to_equirect

    key = id(env)
    if key not in _CUBE_CACHE or _CUBE_CACHE[key][0] is not env:
        _CUBE_CACHE.clear()
        _CUBE_CACHE[key] = (env, to_equirect(env, 2 * env.pixels.shape[1]))
    return _CUBE_CACHE[key][1]


# ------------------------------------------------------------------ grids, turntables


def compare_grid(images, labels, columns: int | None = None, label_height: int | None = None) -> np.ndarray:
    """Lay uint8 images (each (H, W, 3), the same size) side by side with a label strip under each.

    ``columns`` defaults to all in one row up to 4, then wrapping.  Labels
    are drawn with PIL's default font on a dark strip.
    """
    from PIL import Image, ImageDraw, ImageFont

    imgs = [np.asarray(i, dtype=np.uint8) for i in images]
    if not imgs or len(labels) != len(imgs):
        raise ValueError("compare_grid: need one label per image and at least one image")
    h, w = imgs[0].shape[:2]
    if any(i.shape != imgs[0].shape for i in imgs):
        raise ValueError("compare_grid: images differ in size")
    cols = columns or min(len(imgs), 4)
    rows = -(-len(imgs) // cols)
    fs = max(10, min(w // 24, 28))
    lh = label_height or fs + 10
    canvas = Image.new("RGB", (cols * w, rows * (h + lh)), (24, 24, 24))
    draw = ImageDraw.Draw(canvas)
    try:
        font = ImageFont.load_default(size=fs)
    except TypeError:  # Pillow < 10.1 has only the fixed bitmap font
        font = ImageFont.load_default()
    for n, (img, text) in enumerate(zip(imgs, labels)):
        x, y = (n % cols) * w, (n // cols) * (h + lh)
        canvas.paste(Image.fromarray(img, "RGB"), (x, y))
        draw.text((x + 6, y + h + (lh - fs) // 2 - 1), str(text), fill=(235, 235, 235), font=font)
    return np.asarray(canvas)


def turntable_yaws(n: int, start: float = 0.0) -> list[float]:
    """Camera yaws (degrees) of an n-frame turntable: start + 360 i / n, i = 0 .. n-1 (one full turn, no repeat)."""
    if n < 1:
        raise ValueError(f"turntable: need at least 1 frame, got {n}")
    return [start + 360.0 * i / n for i in range(n)]


ANIMATION_SUFFIXES = (".gif", ".mp4")


def check_animation_writer(path) -> None:
    """Fail early when ``path``'s format cannot be written here (.gif always; .mp4 needs imageio-ffmpeg)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".gif":
        return
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise PrtkitError(
                f"{path}: writing .mp4 needs the imageio-ffmpeg package, which is not installed; write a .gif instead"
            ) from None
        return
    raise PrtkitError(f"{path}: unknown animation format {suffix!r} (use .gif or .mp4)")


def write_animation(path, frames, fps: float = 24.0) -> None:
    """Write uint8 frames (N, H, W, 3) as a looping GIF (or .mp4 via imageio-ffmpeg), atomically."""
    import imageio.v3 as iio

    from ..io.atomic import atomic_path

    check_animation_writer(path)
    frames = np.asarray(frames, dtype=np.uint8)
    with atomic_path(path) as tmp:
        if Path(path).suffix.lower() == ".gif":
            # GIF delays are whole centiseconds; duration is in milliseconds for the pillow plugin.
            iio.imwrite(tmp, frames, extension=".gif", duration=int(round(1000.0 / fps)), loop=0)
        else:
            iio.imwrite(tmp, frames, extension=".mp4", fps=fps)


__all__ = [
    "Camera",
    "OffscreenRenderer",
    "PrtMesh",
    "bounding_sphere",
    "look_at",
    "perspective",
    "orbit_camera",
    "parse_camera",
    "parse_size",
    "tone_map",
    "shader_source",
    "resolve_includes",
    "create_context",
    "transfer_texture",
    "compare_grid",
    "turntable_yaws",
    "check_animation_writer",
    "write_animation",
    "TRANSFER_TEXTURE_WIDTH",
    "ANIMATION_SUFFIXES",
]
