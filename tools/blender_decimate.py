"""Decimate a mesh with Blender's Decimate modifier (collapse) and write it as a binary PLY with normals.

    .venv-blender/bin/python tools/blender_decimate.py IN.ply OUT.ply FACES

How ``src/prtkit/data/meshes/bunny_5k.ply`` was made from ``assets/meshes/bunny.ply`` (FACES 5000; provenance
in that folder's README.md).  IN is a binary little-endian PLY of float vertex properties (x, y, z first)
and uchar-counted int triangles, as assets/meshes/bunny.ply; its positions and triangles (no axis change)
are decimated to about FACES triangles (edge collapse, triangulated) and written in that layout with
Blender's smooth vertex normals (a PLY that declares normals keeps its vertices in prtkit: smooth normals,
no split at creases, as for the source).
"""

from __future__ import annotations

import sys

import bpy
import numpy as np


def read_ply(path: str) -> tuple[np.ndarray, np.ndarray]:
    """Positions (V, 3) and triangles (F, 3) of a binary little-endian PLY of float vertex properties."""
    with open(path, "rb") as fh:
        data = fh.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    lines = data[:end].decode("ascii").splitlines()
    assert "format binary_little_endian 1.0" in lines, "binary little-endian PLY only"
    n_vert = n_face = n_props = 0
    for ln in lines:
        w = ln.split()
        if w[:2] == ["element", "vertex"]:
            n_vert, current = int(w[2]), "vertex"
        elif w[:2] == ["element", "face"]:
            n_face, current = int(w[2]), "face"
        elif w[:1] == ["property"] and current == "vertex":
            assert w[1] == "float", ln
            n_props += 1
        elif w[:1] == ["property"] and current == "face":
            assert w[1:4] == ["list", "uchar", "int"], ln
    verts = np.frombuffer(data, "<f4", n_vert * n_props, end).reshape(n_vert, n_props)
    rows = np.frombuffer(data, [("n", "u1"), ("v", "<i4", (3,))], n_face, end + verts.nbytes)
    assert (rows["n"] == 3).all(), "triangles only"
    return verts[:, :3].astype(np.float64), rows["v"].astype(np.int64)


def decimate(positions: np.ndarray, faces: np.ndarray, target_faces: int):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    me = bpy.data.meshes.new("mesh")
    me.from_pydata(positions.tolist(), [], faces.tolist())
    me.validate()
    obj = bpy.data.objects.new("mesh", me)
    bpy.context.scene.collection.objects.link(obj)
    mod = obj.modifiers.new("decimate", "DECIMATE")
    mod.decimate_type = "COLLAPSE"
    mod.ratio = target_faces / len(faces)
    mod.use_collapse_triangulate = True
    out = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).to_mesh()
    out.calc_loop_triangles()
    co = np.empty(len(out.vertices) * 3, np.float32)
    out.vertices.foreach_get("co", co)
    nrm = np.empty(len(out.vertices) * 3, np.float32)
    out.vertices.foreach_get("normal", nrm)
    tris = np.empty(len(out.loop_triangles) * 3, np.int32)
    out.loop_triangles.foreach_get("vertices", tris)
    return co.reshape(-1, 3), nrm.reshape(-1, 3), tris.reshape(-1, 3)


def write_ply(path: str, positions: np.ndarray, normals: np.ndarray, faces: np.ndarray, comment: str) -> None:
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"comment {comment}\n"
        f"element vertex {len(positions)}\n"
        + "".join(f"property float {c}\n" for c in ("x", "y", "z", "nx", "ny", "nz"))
        + f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    verts = np.hstack([positions, normals]).astype("<f4")
    rows = np.empty(len(faces), dtype=[("n", "u1"), ("v", "<i4", (3,))])
    rows["n"], rows["v"] = 3, faces
    with open(path, "wb") as fh:
        fh.write(header.encode("ascii"))
        fh.write(verts.tobytes())
        fh.write(rows.tobytes())


def main(src: str, dst: str, target: str) -> int:
    positions, faces = read_ply(src)
    co, nrm, tris = decimate(positions, faces, int(target))
    write_ply(dst, co, nrm, tris, f"decimated to {len(tris)} triangles with Blender's Decimate (collapse)")
    print(f"{dst}: {len(co)} vertices, {len(tris)} triangles")
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:4]))
