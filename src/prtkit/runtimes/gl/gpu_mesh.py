"""The part every PRT mesh on the GPU shares: checked geometry in vertex and index buffers.

Subclasses (:class:`~prtkit.runtimes.gl.PrtMesh`, :class:`~prtkit.runtimes.gl.GlossyPrtMesh`,
:class:`~prtkit.runtimes.gl.CpcaPrtMesh`) add their transfer textures and program
and implement ``draw(light, camera, exposure_scale, linear)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .camera import bounding_sphere


class GpuMesh:
    """Positions (V, 3) (and normals (V, 3) when given) in a vertex buffer, faces (F, 3) in an index buffer.

    Indices are checked before anything goes to the GPU:

    >>> GpuMesh(None, np.zeros((3, 3)), [[0, 1, 3]])
    Traceback (most recent call last):
    ValueError: faces: expected (F, 3) indices into 3 vertices
    """

    def __init__(self, renderer, positions, faces, normals=None) -> None:
        p = np.asarray(positions, dtype=np.float32)
        f = np.asarray(faces)
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(f"positions: expected shape (V, 3), got {p.shape}")
        if f.ndim != 2 or f.shape[1] != 3 or (f.size and (f.min() < 0 or f.max() >= len(p))):
            raise ValueError(f"faces: expected (F, 3) indices into {len(p)} vertices")
        columns = [p]
        if normals is not None:
            nrm = np.asarray(normals, dtype=np.float32)
            if nrm.shape != p.shape:
                raise ValueError(f"normals {nrm.shape} do not match positions {p.shape}")
            columns.append(nrm)
        self.renderer = renderer
        self.with_normals = normals is not None
        self.n_vertices = len(p)
        self.bounds = bounding_sphere(p)
        self.textures: list = []
        ctx = renderer.ctx
        self.vbo = ctx.buffer(np.hstack(columns).astype(np.float32).tobytes())
        self.ibo = ctx.buffer(f.astype(np.uint32).tobytes())
        # moderngl has no type stubs: its objects are typed Any.
        self.vao: Any = None
        self.program: Any = None

    def bind(self, program) -> None:
        """Make the vertex array of ``program`` (attributes aPosition, and aNormal when normals were given)."""
        layout = (self.vbo, "3f 3f", "aPosition", "aNormal") if self.with_normals else (self.vbo, "3f", "aPosition")
        self.program = program
        self.vao = self.renderer.ctx.vertex_array(program, [layout], index_buffer=self.ibo, index_element_size=4)

    def release(self) -> None:
        for o in [self.vao, self.vbo, self.ibo, *self.textures]:
            if o is not None:
                o.release()
        self.textures = []
