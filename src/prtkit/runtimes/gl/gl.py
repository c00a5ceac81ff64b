"""Offscreen OpenGL rendering of PRT results (docs/rendering.md).

A headless OpenGL context through moderngl (EGL on Linux, Mesa llvmpipe on a
CPU-only machine; moderngl's default standalone context on macOS and Windows;
:func:`context_backend`) draws a baked mesh whose **vertex shader** evaluates the seed's
per-vertex dot product

    B[v, c] = sum_k T[v, c', k] L[k, c]      (Sloan, Kautz & Snyder 2002, eq. 2)

with the transfer T (V, C, order**2) in an RGBA32F texture indexed by
``gl_VertexID`` and the light L (order**2, 3) in a uniform array; the
fragment shader tone-maps the interpolated radiance to sRGB.  It is the GPU
twin of :func:`prtkit.relight.relight`: a pixel on a vertex shows that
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

The GLSL lives in ``prtkit/runtimes/glsl`` with no ``#version`` line; see
:func:`prtkit.runtimes.gl.shader_source`.  Cameras are in :mod:`.camera`, texel
packing in :mod:`.textures`, the glossy and compressed meshes in
:mod:`.glossy_gl` and :mod:`.cpca_gl`.
"""

from __future__ import annotations

import os
import sys
from typing import Any

import numpy as np

from ...errors import PrtkitError
from ...io.images import srgb_to_linear
from ...lights.checks import check_light
from ...lights.envmap import Environment, to_equirect
from ...limits import check_limit
from ...sh import order_of
from .camera import Camera
from .gpu_mesh import GpuMesh
from .shaders import shader_source
from .textures import pack_light, pack_transfer, quads_of, transfer_texture

#: Environment variable that overrides the context's backend: ``egl``, ``default`` (moderngl's own standalone
#: context for the platform: CGL on macOS, WGL on Windows, GLX/X11 on Linux) or ``auto`` (the choice below).
GL_BACKEND_ENV = "PRTKIT_GL_BACKEND"
GL_BACKENDS = ("auto", "egl", "default")


def context_backend(platform: str | None = None, environ=None) -> str | None:
    """The moderngl backend of the offscreen context: ``"egl"``, or None for moderngl's platform default.

    ``auto`` (the default): EGL on Linux, which needs no display server (Mesa llvmpipe renders on a CPU);
    elsewhere (macOS, Windows) moderngl's default standalone context, since EGL is not there.
    ``$PRTKIT_GL_BACKEND`` (:data:`GL_BACKEND_ENV`) overrides it; an unknown value is a PrtkitError.
    ``platform`` and ``environ`` default to ``sys.platform`` and ``os.environ``.

    >>> context_backend("linux", {}), context_backend("darwin", {}), context_backend("darwin", {GL_BACKEND_ENV: "egl"})
    ('egl', None, 'egl')
    >>> context_backend("linux", {GL_BACKEND_ENV: "vulkan"})
    Traceback (most recent call last):
    prtkit.errors.PrtkitError: $PRTKIT_GL_BACKEND='vulkan': expected one of auto, egl, default
    """
    env = os.environ if environ is None else environ
    choice = (env.get(GL_BACKEND_ENV) or "auto").strip().lower()
    if choice not in GL_BACKENDS:
        raise PrtkitError(f"${GL_BACKEND_ENV}={choice!r}: expected one of {', '.join(GL_BACKENDS)}")
    if choice == "auto":
        plat = sys.platform if platform is None else platform
        choice = "egl" if plat.startswith("linux") else "default"
    return "egl" if choice == "egl" else None


def create_context():
    """A standalone (headless) moderngl context, OpenGL >= 3.3, on the backend of :func:`context_backend`.

    PrtkitError saying what to install (or which override to try) when it cannot be made.

    >>> ctx = create_context()
    >>> ctx.version_code >= 330
    True
    >>> ctx.release()
    """
    try:
        import moderngl
    except ImportError:
        raise PrtkitError("offscreen rendering needs the moderngl package (pip install moderngl)") from None
    backend = context_backend()
    try:
        if backend is None:
            return moderngl.create_standalone_context(require=330)
        return moderngl.create_standalone_context(require=330, backend=backend)
    except Exception as exc:  # moderngl raises plain Exception subclasses for context failures
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if backend == "egl":
            raise PrtkitError(
                f"cannot create a headless OpenGL context through EGL ({msg}); install "
                f"libegl1 libegl-mesa0 libgl1-mesa-dri (Mesa llvmpipe works without a GPU), "
                f"or set {GL_BACKEND_ENV}=default to try moderngl's default context"
            ) from None
        raise PrtkitError(
            f"cannot create moderngl's default standalone OpenGL 3.3 context on {sys.platform} ({msg}); "
            f"on Linux set {GL_BACKEND_ENV}=egl (docs/rendering.md)"
        ) from None


class PrtMesh(GpuMesh):
    """A bake's mesh and one transfer set on the GPU of an :class:`OffscreenRenderer`.

    ``positions`` (V, 3), ``faces`` (F, 3) int, ``transfer`` (V, C, order**2)
    with C in (1, 3).  The light given at draw time must be (order**2, 3).

    The transfer's shape is checked before anything goes to the GPU:

    >>> PrtMesh(None, np.zeros((3, 3)), [[0, 1, 2]], np.zeros((3, 1, 5)))
    Traceback (most recent call last):
    ValueError: transfer: last axis 5 is not a square order**2
    """

    def __init__(self, renderer: OffscreenRenderer, positions, faces, transfer):
        t = np.asarray(transfer)
        if t.ndim != 3 or t.shape[1] not in (1, 3) or t.shape[0] != len(positions):
            raise ValueError(f"transfer: expected shape ({len(positions)}, 1|3, order**2), got {t.shape}")
        try:
            self.order = order_of(t.shape[2])
        except ValueError:
            raise ValueError(f"transfer: last axis {t.shape[2]} is not a square order**2") from None
        super().__init__(renderer, positions, faces)
        self.channels = int(t.shape[1])
        self.quads = quads_of(t.shape[2])
        self.bind(
            renderer.program("prt_diffuse.vert", "prt.frag", {"PRT_CHANNELS": self.channels, "PRT_QUADS": self.quads})
        )
        self.texture, self.tex_width = transfer_texture(
            renderer.ctx, pack_transfer(t, self.quads), f"{len(t)} vertices x {self.channels * self.quads} texels"
        )
        self.textures.append(self.texture)

    def draw(self, light, camera: Camera, exposure_scale: float, linear: bool) -> None:
        L = check_light(light, self.order)
        prog = self.program
        prog["uViewProj"].write(camera.view_projection.T.astype(np.float32).tobytes())
        prog["uLight"].write(pack_light(L, self.quads).tobytes())
        prog["uTexWidth"].value = self.tex_width
        prog["uExposureScale"].value = exposure_scale
        prog["uOutputLinear"].value = int(linear)
        prog["uTransfer"].value = 0
        self.texture.use(0)
        self.vao.render()


class OffscreenRenderer:
    """Headless renderer of a fixed image size (width, height); reuse it for many frames.

    ``samples`` > 1 renders with that many MSAA samples per pixel (smoother
    silhouettes; a pixel then averages its samples instead of showing its
    centre).  Use as a context manager or call :meth:`release`.  ``width * height`` is checked against the
    limit ``render_pixels`` before a context is made (docs/limits.md), and a framebuffer the driver cannot
    make is a PrtkitError.

    With no mesh, every pixel is the background:

    >>> from prtkit.runtimes.gl.camera import Camera
    >>> with OffscreenRenderer(8, 4, samples=0) as r:
    ...     img = r.render(None, np.zeros((1, 3)), Camera((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), 8, 4), background=(1, 0, 0))
    >>> img.shape, img.dtype, img[0, 0].tolist(), bool((img == img[0, 0]).all())
    ((4, 8, 3), dtype('uint8'), [255, 0, 0], True)
    """

    def __init__(self, width: int, height: int, *, samples: int = 4):
        self.width, self.height = int(width), int(height)
        check_limit("render_pixels", self.width * self.height, f"an image of {self.width} x {self.height}")
        self.ctx = create_context()
        self.samples = max(0, int(samples)) if samples and samples > 1 else 0
        if self.samples:
            self.samples = min(self.samples, int(self.ctx.info.get("GL_MAX_SAMPLES", 4)))
        self._programs: dict = {}
        self._fbos: dict = {}
        self._env_cache: tuple | None = None
        self._bg_vao: Any = None  # moderngl.VertexArray of the background pass, made on first use

    # -- resources

    def program(self, vert: str, frag: str, defines: dict | None = None):
        """The compiled program of shaders ``vert`` and ``frag`` with ``defines``, compiled once and kept.

        Examples
        --------
        >>> with OffscreenRenderer(4, 4, samples=0) as r:
        ...     print(r.program("vertex_color.vert", "prt.frag") is r.program("vertex_color.vert", "prt.frag"))
        True
        """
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
        """Upload a mesh and its transfer (V, C, order**2).

        >>> with OffscreenRenderer(4, 4, samples=0) as r:
        ...     m = r.mesh(np.eye(3), [[0, 1, 2]], np.ones((3, 3, 9)))
        ...     print(m.order, m.channels, m.n_vertices)
        3 3 3
        """
        return PrtMesh(self, positions, faces, transfer)

    def _fbo(self, linear: bool, depth: bool):
        key = (linear, depth)
        if key not in self._fbos:
            ctx, size = self.ctx, (self.width, self.height)
            dtype = "f4" if linear else "f1"
            samples = self.samples if self.samples and not depth else 0
            try:
                if samples:
                    ms = ctx.framebuffer(
                        ctx.renderbuffer(size, 4, samples=samples, dtype=dtype),
                        ctx.depth_renderbuffer(size, samples=samples),
                    )
                else:
                    ms = None
                resolve = ctx.framebuffer(ctx.texture(size, 4, dtype=dtype), ctx.depth_texture(size))
            except Exception as exc:  # moderngl.Error: the driver could not make it (memory, its size limits)
                msg = " ".join(str(exc).split())[:200] or type(exc).__name__
                raise PrtkitError(
                    f"the OpenGL driver cannot make a {self.width} x {self.height} framebuffer"
                    f"{f' with {samples} samples' if samples else ''} ({msg}); render a smaller image"
                    f"{' or with fewer samples' if samples else ''}"
                ) from None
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

        A quad filling the view, transfer 1 in c_0, under the light c_0 = (0.5, 1, 2): radiance T . L everywhere:

        >>> from prtkit.runtimes.gl.camera import Camera
        >>> p = np.array([[-9.0, -9, 0], [9, -9, 0], [9, 9, 0], [-9, 9, 0]])
        >>> cam = Camera((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), 4, 4)
        >>> with OffscreenRenderer(4, 4, samples=0) as r:
        ...     m = r.mesh(p, np.array([[0, 1, 2], [0, 2, 3]]), np.ones((4, 1, 1)))
        ...     img = r.render(m, np.array([[0.5, 1.0, 2.0]]), cam, linear=True)
        >>> img.dtype, img.reshape(-1, 3).min(0).tolist(), img.reshape(-1, 3).max(0).tolist()
        (dtype('float32'), [0.5, 1.0, 2.0], [0.5, 1.0, 2.0])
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
    key = id(env)
    if key not in _CUBE_CACHE or _CUBE_CACHE[key][0] is not env:
        _CUBE_CACHE.clear()
        _CUBE_CACHE[key] = (env, to_equirect(env, 2 * env.pixels.shape[1]))
    return _CUBE_CACHE[key][1]
