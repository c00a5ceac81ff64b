"""The triangles of a glTF scene as arrays, for :func:`prtkit.geometry.load_mesh`.

Node transforms, vertex colours and material base colours are applied as the glTF 2.0 spec says; Draco
primitives are decoded with DracoPy.  A 10M-vertex .glb (issue 19, docs/scale.md) is read without holding
its BIN chunk (``load_gltf(p, lazy=True)``) or a second copy of any array: positions and normals are read
straight into float64, indices into int64, and transformed in place.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.gltf import gltf_index, read_accessor, view_bytes
from ..io.gltf_nodes import node_matrix
from ..limits import check_limit

#: Rows transformed at a time.
_ROWS = 1 << 15


def gltf_arrays(gltf, p: Path):
    """(positions (V, 3) float64, faces (F, 3) int64, normals or None, linear albedo or None, uvs or None)
    of the triangle primitives of ``gltf``'s scene (file ``p``), node transforms applied, each array
    made once: accessors are read into their final dtype and transformed in place, slice by slice."""
    cache: dict = {}
    parts_pos, parts_faces, parts_nrm, parts_col, parts_uv = [], [], [], [], []
    any_normals_missing = False
    any_colour = False
    base = 0
    seen: set[int] = set()

    def visit(ni, parent: np.ndarray):
        nonlocal base, any_normals_missing, any_colour
        gltf_index(p, ni, gltf.nodes, "node")
        if ni in seen:
            # glTF nodes form trees (spec 3.5.3): a node reached twice is a cycle, or a shared child
            # that would multiply the mesh (2**depth copies from a few bytes of JSON).
            raise InputError(p, f"node {ni} is reached twice: the node hierarchy is cyclic or not a tree")
        seen.add(ni)
        node = gltf.nodes[ni]
        world = parent @ node_matrix(p, node, ni)
        if not np.all(np.isfinite(world)):
            raise InputError(p, f"node {ni} has a NaN or Inf transform")
        if node.mesh is not None:
            gltf_index(p, node.mesh, gltf.meshes, f"node {ni}: mesh")
            prims = gltf.meshes[node.mesh].primitives
            if not isinstance(prims, list) or not prims:
                raise InputError(p, f"mesh {node.mesh} has no primitives")
            for prim in prims:
                mode = 4 if prim.mode is None else prim.mode
                if mode != 4:
                    continue  # points/lines carry no surface to bake
                pos, faces, nrm, col = _read_primitive(gltf, p, prim, cache, base)
                parts_uv.append(_texcoord0(gltf, p, prim, cache, len(pos)))
                if not np.all(np.isfinite(pos)):
                    bad = int(np.argmax(~np.all(np.isfinite(pos), axis=1)))
                    raise InputError(p, f"vertex {base + bad} has a NaN or Inf position")
                lin = world[:3, :3]
                with np.errstate(over="ignore"):  # an overflow to Inf is refused by finish_mesh, naming the vertex
                    _rows_times(pos, lin.T, world[:3, 3])  # pos @ lin.T + t
                det = np.linalg.det(lin)
                if nrm is not None:
                    # inverse transpose, applied to row vectors; a singular node has no normal map
                    with np.errstate(all="ignore"):  # NaN normals are refused by finish_mesh
                        nrm = _rows_times(nrm, np.linalg.inv(lin)) if abs(det) > 1e-300 else None
                if det < 0:  # mirrored node: keep the front faces outward
                    for a in range(0, len(faces), _ROWS):
                        faces[a : a + _ROWS] = faces[a : a + _ROWS, ::-1].copy()
                if base:
                    faces += base
                parts_pos.append(pos)
                parts_faces.append(faces)
                parts_nrm.append(nrm)
                any_normals_missing |= nrm is None
                parts_col.append(col)
                any_colour |= col is not None
                base += len(pos)
        children = node.children or []
        if not isinstance(children, list):
            raise InputError(p, f"node {ni}: children is not a list")
        for child in children:
            visit(child, world)

    if not gltf.scenes:
        roots = list(range(len(gltf.nodes or [])))
    else:
        scene_index = gltf_index(p, 0 if gltf.scene is None else gltf.scene, gltf.scenes, "scene")
        roots = gltf.scenes[scene_index].nodes or []
        if not isinstance(roots, list):
            raise InputError(p, f"scene {scene_index}: nodes is not a list")
    for r in roots:
        visit(r, np.eye(4))
    if not parts_pos:
        raise InputError(p, "glTF scene holds no triangle mesh")
    normals = None if any_normals_missing else _stack(parts_nrm)
    albedo = None
    if any_colour:
        albedo = _stack([c if c is not None else np.ones((len(q), 3)) for c, q in zip(parts_col, parts_pos)])
    uvs = None if any(u is None for u in parts_uv) else _stack([u for u in parts_uv if u is not None])
    pos = _stack(parts_pos)
    parts_pos.clear()
    return pos, _stack(parts_faces), normals, albedo, uvs


def _stack(parts: list) -> np.ndarray:
    """``np.vstack(parts)``, without the copy when there is one C-contiguous part."""
    return parts[0] if len(parts) == 1 and parts[0].flags.c_contiguous else np.vstack(parts)


def _rows_times(a: np.ndarray, m: np.ndarray, t: np.ndarray | None = None) -> np.ndarray:
    """``a = a @ m (+ t)`` in place, ``_ROWS`` rows at a time (a matrix product's rows do not depend on the
    others: the same bits as the whole product); returns ``a``."""
    for s in range(0, len(a), _ROWS):
        chunk = a[s : s + _ROWS] @ m
        if t is not None:
            chunk += t
        a[s : s + _ROWS] = chunk
    return a


def _texcoord0(gltf, p: Path, prim, cache, n: int) -> np.ndarray | None:
    """TEXCOORD_0 (n, 2) of a plain primitive (float or normalized integers), None when absent or Draco."""
    attrs = prim.attributes
    index = getattr(attrs, "TEXCOORD_0", None) if attrs is not None else None
    if index is None or (prim.extensions or {}).get("KHR_draco_mesh_compression") is not None:
        return None
    uv = _attribute(gltf, p, index, "TEXCOORD_0", n, (2,), cache)
    if uv.dtype.kind in "ui":  # normalized UNSIGNED_BYTE/SHORT (glTF 2.0, 3.7.2.1)
        uv = uv / float(np.iinfo(uv.dtype).max)
    return np.asarray(uv, dtype=float)


def _attribute(gltf, p: Path, index, name: str, n: int | None, widths: tuple[int, ...], cache) -> np.ndarray:
    """Attribute accessor ``name`` as (count, width) with width in ``widths`` and count ``n`` (if given).

    The count is compared with ``n`` before the accessor is read: an accessor without a bufferView (zeros)
    costs no bytes in the file, so its claim is refused before it is allocated."""
    gltf_index(p, index, gltf.accessors, "accessor")
    count = gltf.accessors[index].count
    if n is not None and isinstance(count, int) and not isinstance(count, bool) and count != n:
        raise InputError(p, f"attribute {name} has {count} elements, POSITION has {n}")
    arr = read_accessor(gltf, p, index, cache)
    if arr.ndim != 2 or arr.shape[1] not in widths:
        raise InputError(p, f"attribute {name} (accessor {index}) must be {' or '.join(f'VEC{w}' for w in widths)}")
    if n is not None and len(arr) != n:
        raise InputError(p, f"attribute {name} has {len(arr)} elements, POSITION has {n}")
    return arr


def _check_elements(gltf, p: Path, index, what: str, base: int) -> None:
    """The mesh, with ``base`` vertices or indices so far, may grow by accessor ``index``'s count.

    An accessor without a bufferView is all zeros (spec 3.6.2.4; sparse ones are refused): as positions
    or indices it makes only degenerate triangles, from no bytes of the file, so it is refused before
    its zeros are allocated (a few bytes of JSON could otherwise ask for gigabytes within the limits)."""
    gltf_index(p, index, gltf.accessors, "accessor")
    acc = gltf.accessors[index]
    if isinstance(acc.count, int):
        check_limit("mesh_elements", base + acc.count, f"mesh ({what}, all primitives and nodes)", p)
    if acc.bufferView is None and acc.sparse is None:
        raise InputError(p, f"the {what} (accessor {index}) have no bufferView: every triangle would be degenerate")


def _read_primitive(gltf, p: Path, prim, cache, base: int = 0):
    ext = (prim.extensions or {}).get("KHR_draco_mesh_compression")
    attrs = prim.attributes
    if ext is not None:
        import DracoPy

        if not isinstance(ext, dict) or "bufferView" not in ext:
            raise InputError(p, "a KHR_draco_mesh_compression extension has no bufferView")
        data, off, length, _ = view_bytes(gltf, p, ext["bufferView"], cache)
        try:
            dm = DracoPy.decode(data[off : off + length])
        except Exception:
            raise InputError(p, "cannot decode the Draco-compressed mesh") from None
        pos = np.asarray(dm.points, dtype=float).reshape(-1, 3)
        faces = np.asarray(dm.faces, dtype=np.int64).reshape(-1, 3)
        check_limit("mesh_elements", base + len(pos), "mesh (vertices, all primitives and nodes)", p)
        nrm = (
            np.asarray(dm.normals, dtype=float).reshape(-1, 3)
            if getattr(dm, "normals", None) is not None and len(dm.normals)
            else None
        )
        if nrm is not None and nrm.shape != pos.shape:
            raise InputError(p, "the Draco mesh's normals do not match its vertices")
        col = None
        colours = getattr(dm, "colors", None)
        if colours is not None and len(colours):
            c = np.asarray(colours)
            if c.size % len(pos) or c.size // len(pos) < 3:
                raise InputError(p, "the Draco mesh's colours do not match its vertices")
            c = c.reshape(len(pos), -1)[:, :3]
            col = c / 255.0 if c.dtype == np.uint8 else c.astype(float)
    else:
        if attrs is None or attrs.POSITION is None:
            raise InputError(p, "a mesh primitive has no POSITION attribute")
        _check_elements(gltf, p, attrs.POSITION, "vertices", base)
        pos = _attribute(gltf, p, attrs.POSITION, "POSITION", None, (3,), cache)
        nrm = _attribute(gltf, p, attrs.NORMAL, "NORMAL", len(pos), (3,), cache) if attrs.NORMAL is not None else None
        if prim.indices is not None:
            _check_elements(gltf, p, prim.indices, "indices", 0)
            idx = read_accessor(gltf, p, prim.indices, cache, integers_as=np.int64)
            if idx.ndim != 1 or not np.issubdtype(idx.dtype, np.integer):
                raise InputError(p, f"indices (accessor {prim.indices}) must be unsigned integer SCALARs")
            if idx.size % 3:
                raise InputError(p, "triangle index count is not a multiple of 3")
            faces = idx.reshape(-1, 3)
        else:
            if len(pos) % 3:
                raise InputError(p, "non-indexed triangle vertex count is not a multiple of 3")
            faces = np.arange(len(pos)).reshape(-1, 3)
        col = None
        if attrs.COLOR_0 is not None:
            col = _attribute(gltf, p, attrs.COLOR_0, "COLOR_0", len(pos), (3, 4), cache)[:, :3]
    if faces.size and (faces.min() < 0 or faces.max() >= len(pos)):
        raise InputError(p, f"face index out of range (indices {faces.min()}..{faces.max()}, {len(pos)} vertices)")
    # glTF colours are linear; the material's base colour factor multiplies them.
    factor = None
    if prim.material is not None:
        material = gltf.materials[gltf_index(p, prim.material, gltf.materials, "material")]
        pbr = material.pbrMetallicRoughness
        if pbr is not None and pbr.baseColorFactor is not None:
            factor = np.asarray(pbr.baseColorFactor, dtype=float)
            if factor.shape != (4,) or not np.all(np.isfinite(factor)):
                raise InputError(p, f"material {prim.material}: baseColorFactor must be 4 finite numbers")
            factor = factor[:3]
    if factor is not None:
        col = (np.ones((len(pos), 3)) if col is None else col) * factor
    return pos, faces, nrm, col


__all__ = ["gltf_arrays"]
