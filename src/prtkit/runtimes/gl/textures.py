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
    """Number of vec4 groups holding ``n`` coefficients.

    Examples
    --------
    >>> from prtkit.runtimes.gl.textures import quads_of
    >>> quads_of(9), quads_of(16), quads_of(17)
    (3, 4, 5)
    """
    return -(-int(n) // 4)


def pack_light(light, quads: int) -> np.ndarray:
    """(order**2, 3) -> (3 * quads, 4) float32: row c * quads + j = L[4j .. 4j+3, c], zero padded.

    Examples
    --------
    Row c * quads + j holds coefficients 4j .. 4j+3 of colour c, zero padded.

    >>> import numpy as np
    >>> from prtkit.runtimes.gl.textures import pack_light
    >>> L = np.arange(27.0).reshape(9, 3)  # L[k, c] = 3k + c
    >>> t = pack_light(L, 3)
    >>> t.shape, t[0].tolist(), t[2].tolist(), t[3].tolist()
    ((9, 4), [0.0, 3.0, 6.0, 9.0], [24.0, 0.0, 0.0, 0.0], [1.0, 4.0, 7.0, 10.0])
    """
    return pack_vec4(np.asarray(light, dtype=np.float64).T, quads)


def pack_transfer(transfer, quads: int) -> np.ndarray:
    """(V, C, n) vectors or (V, C, n, n) matrices -> (V * C [* n] * quads, 4) float32 texels, each row of
    ``n`` coefficients zero-padded to ``quads`` texels (the layout of prt_diffuse.vert and prt_glossy.vert).

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.runtimes.gl.textures import pack_transfer
    >>> t = pack_transfer(np.arange(10.0).reshape(2, 1, 5), 2)  # 5 coefficients: 2 texels a vector
    >>> t.shape, t[:2].tolist()
    ((4, 4), [[0.0, 1.0, 2.0, 3.0], [4.0, 0.0, 0.0, 0.0]])
    """
    return pack_vec4(transfer, quads)


def transfer_texture(ctx, texels, what: str = "transfer"):
    """Upload texels (N, 4) float32 as an RGBA32F texture read row-major by index: (texture, width in texels).

    Width :data:`TRANSFER_TEXTURE_WIDTH` (or the GL maximum if more rows are needed); NEAREST filtering.

    >>> from prtkit.runtimes.gl.gl import create_context
    >>> ctx = create_context()
    >>> tex, width = transfer_texture(ctx, np.ones((5, 4), np.float32))
    >>> width == TRANSFER_TEXTURE_WIDTH, tex.size == (width, 1)
    (True, True)
    >>> ctx.release()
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
