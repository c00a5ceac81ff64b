"""Texel packing for the shaders: transfer and light coefficients as RGBA32F texels and vec4 uniforms.

One layout (prtkit.io.vec4.pack_vec4) for the offscreen renderer and the web
viewer; shaders/prt_*.vert fetch texel ``index`` at (index % width, index / width).
"""

from __future__ import annotations

import numpy as np

from ...errors import PrtkitError
from ...io.vec4 import pack_vec4

#: Width in texels of the transfer texture: WebGL2 guarantees 2048.
TRANSFER_TEXTURE_WIDTH = 2048


def quads_of(n: int) -> int:
    """Number of vec4 groups holding ``n`` coefficients."""
    return -(-int(n) // 4)


def pack_light(light, quads: int) -> np.ndarray:
    """(order**2, 3) -> (3 * quads, 4) float32: row c * quads + j = L[4j .. 4j+3, c], zero padded."""
    return pack_vec4(np.asarray(light, dtype=np.float64).T, quads)


def pack_transfer(transfer, quads: int) -> np.ndarray:
    """(V, C, n) vectors or (V, C, n, n) matrices -> (V * C [* n] * quads, 4) float32 texels, each row of
    ``n`` coefficients zero-padded to ``quads`` texels (the layout of prt_diffuse.vert and prt_glossy.vert)."""
    return pack_vec4(transfer, quads)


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
