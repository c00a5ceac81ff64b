"""Offscreen rendering of a CPCA-compressed diffuse bake without decompressing it.

The GPU holds only the compressed data (each vertex's cluster and M weights, as
stored -- quantised integers are uploaded as their integer values); each
frame the CPU forms the K * (M + 1) per-cluster light products and uploads
them, and the vertex shader ``prt_cpca.vert`` does M multiply-adds per colour
(Sloan et al. 2003, eq. 4).  Used by ``prtkit render`` for compressed files.
"""

from __future__ import annotations

import numpy as np

from ...sh import order_of
from .camera import Camera
from .gpu_mesh import GpuMesh
from .textures import quads_of, transfer_texture


class CpcaPrtMesh(GpuMesh):
    """A compressed bake on the GPU of an :class:`~prtkit.runtimes.gl.OffscreenRenderer`.

    One cluster whose mean is 1 in c_0 (pure VQ) on a quad filling the view: every pixel is the light's c_0:

    >>> from prtkit.compress import CompressedTransfer
    >>> from prtkit.runtimes.gl import OffscreenRenderer
    >>> p, f = np.array([[-9.0, -9, 0], [9, -9, 0], [9, 9, 0], [-9, 9, 0]]), [[0, 1, 2], [0, 2, 3]]
    >>> ct = CompressedTransfer(np.zeros(4, np.int64), np.zeros((4, 0)), np.eye(1, 4), np.zeros((1, 0, 4)), (1, 4))
    >>> cam = Camera((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), 4, 4)
    >>> with OffscreenRenderer(4, 4, samples=0) as r:
    ...     img = r.render(CpcaPrtMesh(r, p, f, ct), np.outer([1.0, 0, 0, 0], [0.5, 1.0, 2.0]), cam, linear=True)
    >>> img.reshape(-1, 3).min(0).tolist(), img.reshape(-1, 3).max(0).tolist()
    ([0.5, 1.0, 2.0], [0.5, 1.0, 2.0])
    """

    def __init__(self, renderer, positions, faces, compressed):
        ct = compressed
        if len(ct.shape) != 2:
            raise ValueError(
                "compressed: only vector (diffuse) transfer renders this way; matrices use the glossy path"
            )
        if ct.n_vertices != len(positions):
            raise ValueError(f"compressed: {ct.n_vertices} vertices, the mesh has {len(positions)}")
        super().__init__(renderer, positions, faces)
        self.ct = ct
        self.order = order_of(ct.shape[1])
        self.channels = int(ct.shape[0])
        m = ct.n_components
        self.vquads = quads_of(m + 1)
        per_vertex = np.zeros((self.n_vertices, 4 * self.vquads), np.float32)
        per_vertex[:, 0] = ct.labels
        per_vertex[:, 1 : m + 1] = ct.weights  # raw stored values; scales live in the cluster products
        self.bind(renderer.program("prt_cpca.vert", "prt.frag", {"PRT_PCA": m, "PRT_VQUADS": self.vquads}))
        self.texture, self.tex_width = transfer_texture(
            renderer.ctx, per_vertex.reshape(-1, 4), f"{self.n_vertices} vertices"
        )
        self.textures.append(self.texture)
        self.cluster_texture = None

    def draw(self, light, camera: Camera, exposure_scale: float, linear: bool) -> None:
        mean_l, basis_l = self.ct.cluster_light(light)  # (K, 3), (K, M, 3): the per-frame CPU work
        k, m = mean_l.shape[0], basis_l.shape[1]
        texels = np.zeros((k, m + 1, 4), np.float32)
        texels[:, 0, :3] = mean_l
        texels[:, 1:, :3] = basis_l
        if self.cluster_texture is not None:
            self.cluster_texture.release()
            self.textures.remove(self.cluster_texture)
        self.cluster_texture, width = transfer_texture(self.renderer.ctx, texels.reshape(-1, 4), "cluster light")
        self.textures.append(self.cluster_texture)
        prog = self.program
        prog["uViewProj"].write(camera.view_projection.T.astype(np.float32).tobytes())
        prog["uTexWidth"].value = self.tex_width
        prog["uClusterTexWidth"].value = width
        prog["uExposureScale"].value = exposure_scale
        prog["uOutputLinear"].value = int(linear)
        prog["uVertexData"].value = 0
        prog["uClusterLight"].value = 1
        self.texture.use(0)
        self.cluster_texture.use(1)
        self.vao.render()
