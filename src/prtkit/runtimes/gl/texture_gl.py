"""A texture bake on the GPU: per-pixel diffuse PRT from transfer textures (shaders/prt_texture.*).

The transfer texture (H, W, C, order**2) with its dilated gutters
(:func:`prtkit.kinds.texture.transfer_image`) becomes a 2D texture array of
C * ceil(order**2 / 4) RGBA16F layers -- the .glb's half floats, filterable
in WebGL2 without extensions -- sampled with GL_LINEAR at each pixel's UV;
the fragment shader takes the dot product with the light.  The same GLSL
serves the web viewer.
"""

from __future__ import annotations

import numpy as np

from ...kinds.texture.model import TextureBake, transfer_image
from ...lights.checks import check_light
from .camera import Camera
from .gpu_mesh import GpuMesh
from .textures import pack_light, quads_of

_LINEAR, _CLAMP = 0x2601, 0x812F


def transfer_layers(image: np.ndarray) -> np.ndarray:
    """(H, W, C, n) -> (C * ceil(n / 4), H, W, 4) float16: layer c * Q + j holds coefficients 4j..4j+3 of channel c.

    Two channels of 9 coefficients: 3 layers of 4 each per channel, the last padded with zeros:

    >>> image = np.arange(2 * 1 * 2 * 9, dtype=np.float32).reshape(2, 1, 2, 9)  # (H, W, C, n)
    >>> layers = transfer_layers(image)
    >>> layers.shape, layers.dtype, layers[2, 0, 0].tolist(), layers[3, 1, 0].tolist()
    ((6, 2, 1, 4), dtype('float16'), [8.0, 0.0, 0.0, 0.0], [27.0, 28.0, 29.0, 30.0])
    """
    h, w, c, n = image.shape
    q = quads_of(n)
    padded = np.zeros((h, w, c, 4 * q), np.float32)
    padded[..., :n] = image
    return np.ascontiguousarray(padded.reshape(h, w, c, q, 4).transpose(2, 3, 0, 1, 4).reshape(c * q, h, w, 4)).astype(
        np.float16
    )


class TexturePrtMesh(GpuMesh):
    """A :class:`prtkit.kinds.texture.TextureBake` on the GPU; the light given at draw time is (order**2, 3).

    A flat quad's texels all hold one transfer vector T (unshadowed), so every pixel is T . L:

    >>> from prtkit.geometry import finish_mesh
    >>> from prtkit.kinds.texture.model import bake_texture_mesh
    >>> from prtkit.runtimes.gl import OffscreenRenderer
    >>> from prtkit.transfer.options import BakeOptions
    >>> corners = np.array([[-9, 0, -9], [9, 0, -9], [9, 0, 9], [-9, 0, 9.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> b = bake_texture_mesh(quad, 16, BakeOptions(mode="unshadowed", order=2))
    >>> L, cam = np.outer([1.0, 0.0, 0.5, 0.0], [1.0, 2.0, 3.0]), Camera((0.0, 3.0, 1.0), (0.0, 0.0, 0.0), 4, 4)
    >>> with OffscreenRenderer(4, 4, samples=0) as r:
    ...     img = r.render(TexturePrtMesh(r, b), L, cam, linear=True)
    >>> bool(np.allclose(img, b.transfer[0, 0] @ L, rtol=2e-3)), bool(np.allclose(b.transfer, b.transfer[0]))
    (True, True)
    """

    def __init__(self, renderer, bake: TextureBake) -> None:
        super().__init__(renderer, bake.positions, bake.faces)
        self.order = bake.order
        self.channels = bake.channels
        self.quads = quads_of(bake.order**2)
        ctx = renderer.ctx
        layers = transfer_layers(transfer_image(bake))
        w, h = bake.texture_size
        self.texture = ctx.texture_array((w, h, len(layers)), 4, layers.tobytes(), dtype="f2")
        self.texture.filter = (_LINEAR, _LINEAR)
        self.texture.repeat_x = False  # CLAMP_TO_EDGE, as the CPU twin prtkit.geometry.texels.bilinear
        self.texture.repeat_y = False
        self.textures.append(self.texture)
        self.uvbo = ctx.buffer(np.asarray(bake.uvs, np.float32).tobytes())
        self.textures.append(self.uvbo)
        self.program = renderer.program(
            "prt_texture.vert", "prt_texture.frag", {"PRT_CHANNELS": self.channels, "PRT_QUADS": self.quads}
        )
        self.vao = ctx.vertex_array(
            self.program,
            [(self.vbo, "3f", "aPosition"), (self.uvbo, "2f", "aUV")],
            index_buffer=self.ibo,
            index_element_size=4,
        )

    def draw(self, light, camera: Camera, exposure_scale: float, linear: bool) -> None:
        L = check_light(light, self.order)
        prog = self.program
        prog["uViewProj"].write(camera.view_projection.T.astype(np.float32).tobytes())
        prog["uLight"].write(pack_light(L, self.quads).tobytes())
        prog["uExposureScale"].value = exposure_scale
        prog["uOutputLinear"].value = int(linear)
        prog["uTransfer"].value = 0
        self.texture.use(0)
        self.vao.render()


__all__ = ["TexturePrtMesh", "transfer_layers"]
