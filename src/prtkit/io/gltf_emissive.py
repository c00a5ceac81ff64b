"""Emissive glTF materials: what each triangle of a mesh emits, for source radiance fields.

glTF 2.0 (section 3.9.5): a material's ``emissiveFactor`` (linear RGB, each in [0, 1], default 0),
scaled by ``KHR_materials_emissive_strength``'s ``emissiveStrength`` (>= 0, default 1), is the radiance
its surface emits; ``doubleSided`` (default false) says whether the back of a triangle shows (and emits)
too.  An ``emissiveTexture`` multiplies the factor: it is sampled at each vertex's texture coordinates
(its ``texCoord`` set, sRGB decoded to linear, the sampler's wrap and filter: :mod:`.emissive_texture`),
and the emission is then per corner, linear across each triangle.  The triangles are those
:func:`prtkit.io.gltf_scene.read_mesh_local` returns, in its order (triangle primitives only), so row f
here is its face f.

Errors are InputError naming the file, one line each.

Example
-------
>>> import json, struct, tempfile
>>> import numpy as np
>>> from pathlib import Path
>>> from prtkit.io.gltf_scene import NodeSpec, read_scene, scene_glb
>>> glb = scene_glb([NodeSpec("lamp", np.eye(3), [[0, 1, 2]])])
>>> n = struct.unpack_from("<I", glb, 12)[0]
>>> doc = json.loads(glb[20 : 20 + n])
>>> doc["materials"][0].update(emissiveFactor=[1.0, 0.5, 0.0], extensions={"KHR_materials_emissive_strength":
...     {"emissiveStrength": 4.0}})
>>> text = json.dumps(doc).encode().ljust((len(json.dumps(doc)) + 3) // 4 * 4)
>>> rest = glb[20 + n :]
>>> with tempfile.TemporaryDirectory() as d:
...     _ = (Path(d) / "s.glb").write_bytes(b"glTF" + struct.pack("<II", 2, 20 + len(text) + len(rest))
...         + struct.pack("<I", len(text)) + b"JSON" + text + rest)
...     emission, two = mesh_emission(read_scene(Path(d) / "s.glb"), 0)
>>> emission.tolist(), two.tolist()
([[4.0, 2.0, 0.0]], [False])
"""

from __future__ import annotations

import math

import numpy as np
import pygltflib as g

from ..errors import InputError
from .emissive_texture import sample_texture, texture_image
from .gltf import gltf_index, read_accessor
from .gltf_indices import read_faces
from .gltf_scene import GltfScene

STRENGTH = "KHR_materials_emissive_strength"


def _number(value) -> float | None:
    """``value`` as a float when it is a real number (not a bool), else None."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value)


def material_emission(path, gltf, index: int) -> tuple[np.ndarray, bool]:
    """(radiance (3,) float64, double_sided) of material ``index``: emissiveFactor x emissiveStrength.

    InputError naming ``path`` for a factor that is not three finite numbers in [0, 1], or a strength that is
    not a finite number >= 0 (NaN, negative, text).

    >>> import pygltflib as g
    >>> gl = g.GLTF2(materials=[g.Material(emissiveFactor=[1, 1, 1], extensions={STRENGTH: {"emissiveStrength": -2}})])
    >>> material_emission("lamp.glb", gl, 0)
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: lamp.glb: material 0: emissiveStrength must be a finite number >= 0, got -2
    """
    mat = gltf.materials[index]
    what = f"material {index}" + (f" ({mat.name})" if isinstance(mat.name, str) and mat.name else "")
    factor = mat.emissiveFactor if mat.emissiveFactor is not None else [0.0, 0.0, 0.0]
    values = [_number(v) for v in factor] if isinstance(factor, (list, tuple)) else []
    if len(values) != 3 or any(v is None or not (math.isfinite(v) and 0.0 <= v <= 1.0) for v in values):
        raise InputError(path, f"{what}: emissiveFactor must be three numbers in [0, 1], got {factor!r}")
    strength = 1.0
    ext = mat.extensions.get(STRENGTH) if isinstance(mat.extensions, dict) else None
    if ext is not None:
        if not isinstance(ext, dict):
            raise InputError(path, f"{what}: {STRENGTH} must be a JSON object, got {ext!r}")
        raw = ext.get("emissiveStrength", 1.0)
        s = _number(raw)
        if s is None or not (math.isfinite(s) and s >= 0.0):
            raise InputError(path, f"{what}: emissiveStrength must be a finite number >= 0, got {raw!r}")
        strength = s
    two = mat.doubleSided is True
    return np.asarray(values, dtype=np.float64) * strength, two


def _triangles(path, gltf, prim, mesh_index: int) -> int:
    """How many triangles of primitive ``prim`` read_mesh_local takes (from its accessors' counts)."""
    if prim.indices is not None:
        count = gltf.accessors[gltf_index(path, prim.indices, gltf.accessors, "accessor")].count
    else:
        attrs = prim.attributes
        if attrs is None or attrs.POSITION is None:
            raise InputError(path, f"mesh {mesh_index}: a primitive has no POSITION attribute")
        count = gltf.accessors[gltf_index(path, attrs.POSITION, gltf.accessors, "accessor")].count
    if isinstance(count, bool) or not isinstance(count, int) or count < 0:
        raise InputError(path, f"mesh {mesh_index}: an accessor's count is {count!r}")
    return count // 3


def _texcoords(path, gltf, prim, mesh_index: int, set_index: int, n: int, cache: dict) -> np.ndarray:
    """TEXCOORD_<set_index> (n, 2) float64 of a primitive (float, or normalized unsigned integers)."""
    index = getattr(prim.attributes, f"TEXCOORD_{set_index}", None)
    if index is None:
        raise InputError(path, f"mesh {mesh_index}: its emissiveTexture reads TEXCOORD_{set_index}, which is missing")
    acc = gltf.accessors[gltf_index(path, index, gltf.accessors, "accessor")]
    # glTF 2.0, 3.7.2.1: FLOAT, or UNSIGNED_BYTE / UNSIGNED_SHORT with normalized (read_accessor scales those)
    if not (acc.componentType == 5126 or (acc.componentType in (5121, 5123) and acc.normalized)):
        raise InputError(
            path, f"mesh {mesh_index}: TEXCOORD_{set_index} must be FLOAT or normalized UNSIGNED_BYTE/SHORT"
        )
    uv = read_accessor(gltf, path, index, cache)
    if uv.shape != (n, 2):
        raise InputError(path, f"mesh {mesh_index}: TEXCOORD_{set_index} must be VEC2, one per vertex")
    uv = np.asarray(uv, np.float64)
    if not np.all(np.isfinite(uv)):
        raise InputError(path, f"mesh {mesh_index}: TEXCOORD_{set_index} is not finite")
    return uv


def _corner_emission(path, gltf, prim, mesh_index: int, material: int, radiance, cache: dict):
    """(F, 3, 3) emission at each corner of a primitive with an emissiveTexture, or None without one."""
    info = gltf.materials[material].emissiveTexture
    if info is None or not radiance.any():
        return None
    what = f"material {material}: emissiveTexture"
    if isinstance(info, dict):  # pygltflib leaves an object it could not type as a dict
        info = g.TextureInfo(**{k: v for k, v in info.items() if k in ("index", "texCoord", "extensions")})
    if not isinstance(info, g.TextureInfo):
        raise InputError(path, f"{what} must be a JSON object, got {info!r}"[:200])
    if isinstance(info.extensions, dict) and info.extensions.get("KHR_texture_transform") is not None:
        raise InputError(path, f"{what}: KHR_texture_transform is not read")
    set_index = info.texCoord if info.texCoord is not None else 0
    if isinstance(set_index, bool) or not isinstance(set_index, int) or set_index < 0:
        raise InputError(path, f"{what}: texCoord must be an integer >= 0, got {set_index!r}")
    image, wrap, nearest = texture_image(path, gltf, info.index, cache, what)
    n = gltf.accessors[gltf_index(path, prim.attributes.POSITION, gltf.accessors, "accessor")].count
    uv = _texcoords(path, gltf, prim, mesh_index, set_index, n, cache)
    per_vertex = radiance[None, :] * sample_texture(image, uv, wrap, nearest)
    if prim.indices is not None:
        faces = read_faces(gltf, path, prim.indices, cache)
    else:
        faces = np.arange(n - n % 3).reshape(-1, 3)
    if faces.size and (faces.min() < 0 or faces.max() >= n):
        raise InputError(path, f"mesh {mesh_index}: face index out of range")
    out: np.ndarray = per_vertex[faces]
    return out


def mesh_emission(scene: GltfScene, mesh_index: int) -> tuple[np.ndarray, np.ndarray]:
    """(emission, double_sided (F,) bool) per triangle of mesh ``mesh_index``, in the order of
    :func:`~prtkit.io.gltf_scene.read_mesh_local`'s faces; zero rows for triangles without an emissive
    material (or without a material).  The emission is (F, 3) float64, one linear RGB radiance per triangle,
    unless a material has an ``emissiveTexture``: then (F, 3, 3), the radiance at each triangle's three
    corners (face, corner, channel), to be interpolated linearly across it.  InputError naming the file as
    :func:`material_emission` says, or for a texture that cannot be read.
    """
    p, gltf = scene.path, scene.gltf
    rows, sides = [], []
    cache: dict = {}
    for prim in gltf.meshes[mesh_index].primitives or []:
        if (prim.mode if prim.mode is not None else 4) != 4:
            continue
        n = _triangles(p, gltf, prim, mesh_index)
        radiance, two, corners = np.zeros(3), False, None
        if prim.material is not None:
            m = gltf_index(p, prim.material, gltf.materials, "material")
            radiance, two = material_emission(p, gltf, m)
            corners = _corner_emission(p, gltf, prim, mesh_index, m, radiance, cache)
        rows.append(np.broadcast_to(radiance, (n, 3, 3)).copy() if corners is None else corners)
        sides.append(np.full(n, two))
    if not rows:
        return np.zeros((0, 3)), np.zeros(0, bool)
    emission = np.concatenate(rows)
    flat = bool(np.all(emission == emission[:, :1]))  # no texture varies it: one radiance per triangle
    return (emission[:, 0].copy() if flat else emission), np.concatenate(sides)


__all__ = ["STRENGTH", "material_emission", "mesh_emission"]
