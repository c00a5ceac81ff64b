"""Offscreen rendering of a CPCA-compressed diffuse bake without decompressing it.

The GPU holds only the compressed data (each vertex's cluster and M weights, as
stored -- quantised integers are uploaded as their integer values); each
frame the CPU forms the K * (M + 1) per-cluster light products and uploads
them, and the vertex shader ``prt_cpca.vert`` does M multiply-adds per colour
(Sloan et al. 2003, eq. 4).  Used by ``prtkit render`` for compressed files.
"""

from __future__ import annotations

import math

import numpy as np

from .gl import Camera, bounding_sphere, transfer_texture


class CpcaPrtMesh:
    """A compressed bake on the GPU of an :class:`prtkit.render.gl.OffscreenRenderer`."""

    def __init__(self, renderer, positions, faces, compressed):
        ct = compressed
        if len(ct.shape) != 2:
            raise ValueError(
                "compressed: only vector (diffuse) transfer renders this way; matrices use the glossy path"
            )
        p = np.asarray(positions, dtype=np.float32)
        f = np.asarray(faces)
        if ct.n_vertices != len(p):
            raise ValueError(f"compressed: {ct.n_vertices} vertices, the mesh has {len(p)}")
        ctx = renderer.ctx
        self.renderer = renderer
        self.ct = ct
        self.order = int(round(math.sqrt(ct.shape[1])))
        self.channels = int(ct.shape[0])
        self.n_vertices = len(p)
        self.bounds = bounding_sphere(p)
        m = ct.n_components
        self.vquads = -(-(m + 1) // 4)
        per_vertex = np.zeros((len(p), 4 * self.vquads), np.float32)
        per_vertex[:, 0] = ct.labels
        per_vertex[:, 1 : m + 1] = ct.weights  # raw stored values; scales live in the cluster products
        self.program = renderer.program("prt_cpca.vert", "prt.frag", {"PRT_PCA": m, "PRT_VQUADS": self.vquads})
        self.texture, self.tex_width = transfer_texture(ctx, per_vertex.reshape(-1, 4), f"{len(p)} vertices")
        self.cluster_texture = None
        self.vbo = ctx.buffer(p.tobytes())
        self.ibo = ctx.buffer(f.astype(np.uint32).tobytes())
        self.vao = ctx.vertex_array(
            self.program, [(self.vbo, "3f", "aPosition")], index_buffer=self.ibo, index_element_size=4
        )

    def draw(self, light, camera: Camera, exposure_scale: float, linear: bool) -> None:
        mean_l, basis_l = self.ct.cluster_light(light)  # (K, 3), (K, M, 3): the per-frame CPU work
        k, m = mean_l.shape[0], basis_l.shape[1]
        texels = np.zeros((k, m + 1, 4), np.float32)
        texels[:, 0, :3] = mean_l
        texels[:, 1:, :3] = basis_l
        if self.cluster_texture is not None:
            self.cluster_texture.release()
        self.cluster_texture, width = transfer_texture(self.renderer.ctx, texels.reshape(-1, 4), "cluster light")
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

    def release(self) -> None:
        for o in (self.vao, self.vbo, self.ibo, self.texture, self.cluster_texture):
            if o is not None:
                o.release()
