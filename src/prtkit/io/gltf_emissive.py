"""Emissive glTF materials: what each triangle of a mesh emits, for source radiance fields.

glTF 2.0 (section 3.9.5): a material's ``emissiveFactor`` (linear RGB, each in [0, 1], default 0),
scaled by ``KHR_materials_emissive_strength``'s ``emissiveStrength`` (>= 0, default 1), is the radiance
its surface emits; ``doubleSided`` (default false) says whether the back of a triangle shows (and emits)
too.  ``emissiveTexture`` is not read: the factor alone stands for the material (the texture would
multiply it).  The triangles are those :func:`prtkit.io.gltf_scene.read_mesh_local` returns, in its
order (triangle primitives only), so row f here is its face f.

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

from ..errors import InputError
from .gltf import gltf_index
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


def mesh_emission(scene: GltfScene, mesh_index: int) -> tuple[np.ndarray, np.ndarray]:
    """(emission (F, 3) float64, double_sided (F,) bool) per triangle of mesh ``mesh_index``, in the order of
    :func:`~prtkit.io.gltf_scene.read_mesh_local`'s faces; zero rows for triangles without an emissive
    material (or without a material).  InputError naming the file as :func:`material_emission` says.
    """
    p, gltf = scene.path, scene.gltf
    rows, sides = [], []
    for prim in gltf.meshes[mesh_index].primitives or []:
        if (prim.mode if prim.mode is not None else 4) != 4:
            continue
        n = _triangles(p, gltf, prim, mesh_index)
        radiance, two = np.zeros(3), False
        if prim.material is not None:
            radiance, two = material_emission(p, gltf, gltf_index(p, prim.material, gltf.materials, "material"))
        rows.append(np.tile(radiance, (n, 1)))
        sides.append(np.full(n, two))
    if not rows:
        return np.zeros((0, 3)), np.zeros(0, bool)
    return np.vstack(rows), np.concatenate(sides)


__all__ = ["STRENGTH", "material_emission", "mesh_emission"]
