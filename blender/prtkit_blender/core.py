"""The add-on's numpy side: Blender's frame to prtkit's, the world HDRI to an SH light, transfer <-> attributes.

Frames.  Blender is Z up, right-handed; prtkit works in the glTF frame, Y up (docs/conventions.md), as
Blender's glTF exporter writes it: glTF (x, y, z) = Blender (x, z, -y).  The bake uses world-space
positions (the object's matrix_world applied), so the transfer is a function of world light directions.

Environment.  Cycles' Environment Texture (equirectangular, the default Vector: the world direction b)
reads the image at u = 0.5 - atan2(b_y, b_x) / (2 pi), v = 1 - acos(b_z) / pi, with v = 0 the bottom row
(intern/cycles/kernel/camera/projection.h, direction_to_equirectangular); ``image.pixels`` holds the rows
bottom-up, so pixel (row r, column c) is the direction at u = (c + 1/2) / W, v = (r + 1/2) / H.  The
rotation slider turns the environment by ``angle`` about the up axis (Blender +Z = glTF +Y, the same
right-handed rotation): the light seen from world direction b is the image's at R_z(-angle) b.  Each pixel
weighs its solid angle (2 pi / W)(pi / H) sin(theta); the light is L_k = sum_i w_i f_i Y_k(d_i)
(prtkit.sh.project).

Transfer is stored per vertex (POINT domain) as FLOAT_COLOR attributes ``_prt0``, ``_prt1``, ..., the
layout of prtkit's .glb (docs/format-bake.md: channel-major, then SH index, 4 per attribute, zero padded),
which Blender's glTF importer produces for a prtkit .glb too.
"""

from __future__ import annotations

import math

import numpy as np

#: Blender world (x, y, z) -> glTF (x, z, -y): rows of the matrix taking Blender vectors to prtkit's frame.
BLENDER_TO_GLTF = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
#: Environment maps are reduced to at most this width before projection (SH of order <= 8 needs no more).
MAX_ENV_WIDTH = 256


def to_gltf(vectors) -> np.ndarray:
    """(N, 3) Blender-frame vectors -> (N, 3) in prtkit's glTF frame."""
    return np.asarray(vectors, dtype=np.float64) @ BLENDER_TO_GLTF.T


def rotation_z(angle_deg: float) -> np.ndarray:
    """The right-handed rotation by ``angle_deg`` about Blender's +Z (3, 3)."""
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _reduce(pixels: np.ndarray) -> np.ndarray:
    """Box-filter an (H, W, C) map by an integer factor until W <= MAX_ENV_WIDTH (energy kept)."""
    h, w = pixels.shape[:2]
    f = 1
    while w // f > MAX_ENV_WIDTH and h % (2 * f) == 0 and w % (2 * f) == 0:
        f *= 2
    if f == 1:
        return pixels
    return pixels.reshape(h // f, f, w // f, f, -1).mean(axis=(1, 3))


def env_directions(h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    """Blender-frame directions (H*W, 3) and solid angles (H*W,) of an equirect image's pixels, rows bottom-up."""
    v = (np.arange(h) + 0.5) / h
    u = (np.arange(w) + 0.5) / w
    theta = np.pi - np.pi * v  # v = 1 - theta / pi
    phi = np.pi - 2 * np.pi * u  # u = 0.5 - phi / (2 pi)
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    d = np.stack(np.broadcast_arrays(st * np.cos(phi)[None], st * np.sin(phi)[None], ct), axis=-1).reshape(-1, 3)
    weights = np.repeat((2 * np.pi / w) * (np.pi / h) * np.sin(theta), w)
    return d, weights


def env_light(pixels, order: int, angle_deg: float = 0.0) -> np.ndarray:
    """SH light (order**2, 3) in prtkit's frame from a Blender equirect image's pixels (H, W, >= 3), rows bottom-up.

    The environment is turned by ``angle_deg`` about the up axis (see the module docstring).
    """
    from prtkit.sh import project

    px = np.asarray(pixels, dtype=np.float64)
    if px.ndim != 3 or px.shape[2] < 3 or px.shape[0] < 2 or px.shape[1] < 2:
        raise ValueError(f"environment image: expected (H, W, 3|4) pixels, got {px.shape}")
    px = _reduce(px[..., :3])
    d, w = env_directions(px.shape[0], px.shape[1])
    world = d @ rotation_z(angle_deg).T  # b = R_z(angle) d: the pixel's colour seen from world direction b
    return project(px.reshape(-1, 3), to_gltf(world), w, order)


def pack_transfer(transfer) -> list[np.ndarray]:
    """(V, C, n) transfer -> the (V, 4) float32 columns of ``_prt0``, ``_prt1``, ... (zero padded)."""
    t = np.asarray(transfer, dtype=np.float32)
    flat = t.reshape(len(t), -1)
    pad = (-flat.shape[1]) % 4
    flat = np.hstack([flat, np.zeros((len(t), pad), np.float32)])
    return [np.ascontiguousarray(flat[:, 4 * i : 4 * i + 4]) for i in range(flat.shape[1] // 4)]


def unpack_transfer(columns, channels: int, order: int) -> np.ndarray:
    """The inverse of :func:`pack_transfer`: (V, 4) columns -> (V, channels, order**2) float32."""
    flat = np.hstack([np.asarray(c, dtype=np.float32).reshape(-1, 4) for c in columns])
    n = channels * order * order
    if flat.shape[1] < n:
        raise ValueError(f"{flat.shape[1]} transfer values per vertex, expected {n}")
    return flat[:, :n].reshape(len(flat), channels, order * order)


def bake(positions, faces, *, mode: str, order: int, rays: int, channels: int = 1, seed: int = 0):
    """prtkit's diffuse bake of a world-space mesh (positions (V, 3) in Blender's frame, triangles (F, 3)).

    Returns the :class:`prtkit.kinds.sh.Bake` (positions in the glTF frame).
    """
    from prtkit.geometry import finish_mesh
    from prtkit.kinds.sh.build import bake_mesh
    from prtkit.transfer import BakeOptions

    mesh = finish_mesh("blender", to_gltf(positions), np.asarray(faces, dtype=np.int64))
    opts = BakeOptions(mode=mode, order=order, rays=rays, channels=channels, seed=seed, quiet=True)
    return bake_mesh(mesh, opts)


def relight(transfer, light, exposure: float = 0.0) -> np.ndarray:
    """Exit radiance (V, 3), linear, times 2**exposure: prtkit's T . L (prtkit.relight.relight)."""
    from prtkit.relight import relight as prt_relight

    return np.asarray(prt_relight(transfer, light), dtype=np.float64) * (2.0**exposure)
