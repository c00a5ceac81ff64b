"""A mesh drawn with per-vertex radiance computed elsewhere (the CPU relight of a wavelet bake)."""

from __future__ import annotations

import numpy as np

from .camera import Camera
from .gpu_mesh import GpuMesh


class ColorMesh(GpuMesh):
    """Positions (V, 3) and faces (F, 3); the "light" given at draw time is the exit radiance (V, 3).

    The radiance goes to a vertex buffer each frame and through ``prt.frag``'s tone map, so a
    pixel at a vertex equals :func:`prtkit.runtimes.gl.tone_map` of that vertex's radiance, as for SH.

    A pixel shows its vertices' radiance (here one colour, drawn in linear radiance):

    >>> from prtkit.runtimes.gl import OffscreenRenderer
    >>> p = np.array([[-9.0, -9, 0], [9, -9, 0], [9, 9, 0], [-9, 9, 0]])
    >>> cam = Camera((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), 4, 4)
    >>> with OffscreenRenderer(4, 4, samples=0) as r:
    ...     img = r.render(ColorMesh(r, p, [[0, 1, 2], [0, 2, 3]]), np.tile([0.25, 0.5, 4.0], (4, 1)), cam, linear=True)
    >>> img.reshape(-1, 3).min(0).tolist(), img.reshape(-1, 3).max(0).tolist()
    ([0.25, 0.5, 4.0], [0.25, 0.5, 4.0])
    """

    def __init__(self, renderer, positions, faces):
        super().__init__(renderer, positions, faces)
        ctx = renderer.ctx
        self.cbo = ctx.buffer(reserve=self.n_vertices * 12)
        self.textures.append(self.cbo)  # released with the mesh
        self.program = renderer.program("vertex_color.vert", "prt.frag")
        self.vao = ctx.vertex_array(
            self.program,
            [(self.vbo, "3f", "aPosition"), (self.cbo, "3f", "aColor")],
            index_buffer=self.ibo,
            index_element_size=4,
        )

    def draw(self, light, camera: Camera, exposure_scale: float, linear: bool) -> None:
        rad = np.asarray(light, dtype=np.float32)
        if rad.shape != (self.n_vertices, 3) or not np.all(np.isfinite(rad)):
            raise ValueError(f"radiance: expected finite ({self.n_vertices}, 3) values, got shape {rad.shape}")
        self.cbo.write(np.ascontiguousarray(rad).tobytes())
        prog = self.program
        prog["uViewProj"].write(camera.view_projection.T.astype(np.float32).tobytes())
        prog["uExposureScale"].value = exposure_scale
        prog["uOutputLinear"].value = int(linear)
        self.vao.render()
