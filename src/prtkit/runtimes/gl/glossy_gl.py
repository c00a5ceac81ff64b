"""Glossy transfer matrices on the GPU: view-dependent PRT in a vertex shader (shaders/prt_glossy.vert).

The GPU twin of :func:`prtkit.relight.relight_glossy` (Sloan, Kautz & Snyder
2002, section 6): per vertex, M L, then the clamped cosine at n and the lobe at
the reflection of the direction toward ``camera.eye``.
"""

from __future__ import annotations

import numpy as np

from ...lights.checks import check_light
from ...relight.glossy import check_matrices
from ...sh import order_of
from ...transfer.material import GlossyMaterial
from .gpu_mesh import GpuMesh
from .textures import pack_light, pack_transfer, quads_of, transfer_texture


class GlossyPrtMesh(GpuMesh):
    """A glossy bake's mesh on the GPU of an :class:`~prtkit.runtimes.gl.OffscreenRenderer`.

    ``positions``, ``normals`` (V, 3), ``faces`` (F, 3), ``transfer``
    (V, C, n2, n2), ``material``.  Drawn by ``renderer.render(mesh, light,
    camera, ...)`` like a diffuse :class:`~prtkit.runtimes.gl.PrtMesh`; the view
    direction of each vertex is toward ``camera.eye``.

    The shapes are checked before anything goes to the GPU:

    >>> GlossyPrtMesh(None, np.zeros((3, 3)), np.zeros((3, 3)), [[0, 1, 2]], np.zeros((2, 1, 4, 4)), GlossyMaterial())
    Traceback (most recent call last):
    ValueError: transfer (2, 1, 4, 4) and positions (3, 3) do not agree
    """

    def __init__(self, renderer, positions, normals, faces, transfer, material: GlossyMaterial):
        t = check_matrices(transfer)
        if t.shape[0] != len(positions):
            raise ValueError(f"transfer {t.shape} and positions {np.shape(positions)} do not agree")
        try:
            self.order = order_of(t.shape[2])
        except ValueError:
            raise ValueError(f"transfer: {t.shape[2]} is not a square order**2") from None
        super().__init__(renderer, positions, faces, normals)
        self.material = material
        self.channels = int(t.shape[1])
        self.quads = quads_of(t.shape[2])
        self.bind(
            renderer.program(
                "prt_glossy.vert",
                "prt.frag",
                {"PRT_CHANNELS": self.channels, "PRT_QUADS": self.quads, "PRT_ORDER": self.order},
            )
        )
        self.texture, self.tex_width = transfer_texture(
            renderer.ctx, pack_transfer(t, self.quads), f"{len(t)} vertices x {self.channels} matrices"
        )
        self.textures.append(self.texture)

    def draw(self, light, camera, exposure_scale: float, linear: bool) -> None:
        L = check_light(light, self.order)
        prog, m = self.program, self.material
        prog["uViewProj"].write(camera.view_projection.T.astype(np.float32).tobytes())
        prog["uLight"].write(pack_light(L, self.quads).tobytes())
        prog["uTexWidth"].value = self.tex_width
        prog["uEye"].value = tuple(float(x) for x in camera.eye)
        prog["uDiffuseFactors"].write(m.diffuse_factors(self.order).astype(np.float32).tobytes())
        prog["uLobeFactors"].write(m.lobe_factors(self.order).astype(np.float32).tobytes())
        prog["uDiffuse"].value = tuple(m.diffuse)
        prog["uSpecular"].value = tuple(m.specular)
        prog["uExposureScale"].value = exposure_scale
        prog["uOutputLinear"].value = int(linear)
        prog["uTransfer"].value = 0
        self.texture.use(0)
        self.vao.render()
