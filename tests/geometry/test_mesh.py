"""Mesh loading: formats, vertex order, normals, glTF transforms and Draco, bad input."""

import DracoPy
import numpy as np
import pygltflib as g
import pytest
import trimesh

from meshes import icosphere
from prtkit.errors import InputError
from prtkit.geometry import angle_weighted_normals, load_mesh


def write_glb(path, positions, faces, node=None, draco=False, colors=None, base_color=None):
    """A minimal glTF writer for tests, independent of prtkit's own writer."""
    pos = np.asarray(positions, np.float32)
    idx = np.asarray(faces, np.uint32)
    blob = bytearray()
    views, accs = [], []

    def add(arr, kind, ctype):
        while len(blob) % 4:
            blob.append(0)
        views.append(g.BufferView(buffer=0, byteOffset=len(blob), byteLength=arr.nbytes))
        blob.extend(arr.tobytes())
        accs.append(
            g.Accessor(
                bufferView=len(views) - 1,
                componentType=ctype,
                count=len(arr),
                type=kind,
                min=[float(x) for x in arr.min(0)] if kind == "VEC3" else None,
                max=[float(x) for x in arr.max(0)] if kind == "VEC3" else None,
            )
        )
        return len(accs) - 1

    ext = None
    if draco:
        data = DracoPy.encode(pos, idx, preserve_order=True, quantization_bits=16)
        views.append(g.BufferView(buffer=0, byteOffset=0, byteLength=len(data)))
        blob.extend(data)
        accs = [
            g.Accessor(componentType=g.FLOAT, count=len(pos), type="VEC3", min=[-1] * 3, max=[1] * 3),
            g.Accessor(componentType=g.UNSIGNED_INT, count=idx.size, type="SCALAR"),
        ]
        attrs = g.Attributes(POSITION=0)
        indices = 1
        ext = {"KHR_draco_mesh_compression": {"bufferView": 0, "attributes": {"POSITION": 0}}}
    else:
        attrs = g.Attributes(POSITION=add(pos, "VEC3", g.FLOAT))
        if colors is not None:
            attrs.COLOR_0 = add(np.asarray(colors, np.float32), "VEC3", g.FLOAT)
        indices = add(idx.reshape(-1, 1), "SCALAR", g.UNSIGNED_INT)
    mats = [g.Material(pbrMetallicRoughness=g.PbrMetallicRoughness(baseColorFactor=base_color))] if base_color else []
    prim = g.Primitive(attributes=attrs, indices=indices, extensions=ext, material=0 if mats else None)
    gl = g.GLTF2(
        asset=g.Asset(version="2.0"),
        scene=0,
        scenes=[g.Scene(nodes=[0])],
        nodes=[node or g.Node(mesh=0)],
        meshes=[g.Mesh(primitives=[prim])],
        materials=mats,
        accessors=accs,
        bufferViews=views,
        buffers=[g.Buffer(byteLength=len(blob))],
        extensionsUsed=["KHR_draco_mesh_compression"] if draco else [],
    )
    gl.set_binary_blob(bytes(blob))
    gl.save_binary(str(path))


@pytest.fixture
def sphere():
    return icosphere(1)


@pytest.mark.parametrize("suffix", [".ply", ".obj", ".off", ".glb"])
def test_formats_keep_vertex_order(tmp_path, sphere, suffix, rng):
    perm = rng.permutation(sphere.n_vertices)
    inv = np.argsort(perm)
    pos, faces = sphere.positions[perm], inv[sphere.faces]
    path = tmp_path / f"m{suffix}"
    if suffix == ".glb":
        write_glb(path, pos, faces)
    else:
        trimesh.Trimesh(pos, faces, process=False).export(path)
    m = load_mesh(path)
    assert np.allclose(m.positions, pos, atol=1e-6)
    assert np.array_equal(m.faces, faces)


def test_stl_loads(tmp_path, sphere):
    path = tmp_path / "m.stl"
    trimesh.Trimesh(sphere.positions, sphere.faces, process=False).export(path)
    m = load_mesh(path)
    assert m.n_faces == sphere.n_faces and m.n_vertices >= sphere.n_vertices


def test_angle_weighted_normals_of_sphere(sphere):
    n = angle_weighted_normals(sphere.positions, sphere.faces)
    radial = sphere.positions / np.linalg.norm(sphere.positions, axis=1, keepdims=True)
    assert np.min(np.sum(n * radial, axis=1)) > 0.99


def test_angle_weighting_independent_of_triangulation():
    # A cube corner: 3 faces, one of them split into 2 triangles. Angle weights give (1,1,1)/sqrt3 regardless.
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0]], float)

    n = angle_weighted_normals(v, np.array([[0, 2, 4], [0, 4, 1], [0, 3, 2], [0, 1, 3]]))
    assert np.allclose(n[0], -np.ones(3) / np.sqrt(3), atol=1e-12)


def test_gltf_node_transform_and_colours(tmp_path, sphere):
    node = g.Node(mesh=0, translation=[1.0, 2.0, 3.0], scale=[2.0, 2.0, 2.0], rotation=[0, 0.7071068, 0, 0.7071068])
    col = np.tile([0.5, 0.25, 1.0], (sphere.n_vertices, 1))
    write_glb(tmp_path / "t.glb", sphere.positions, sphere.faces, node=node, colors=col, base_color=[0.5, 1, 1, 1])
    m = load_mesh(tmp_path / "t.glb")
    R = trimesh.transformations.quaternion_matrix([0.7071068, 0, 0.7071068, 0])[:3, :3]  # wxyz
    expect = 2.0 * sphere.positions @ R.T + [1, 2, 3]
    assert np.allclose(m.positions, expect, atol=1e-5)
    assert np.allclose(m.albedo, [0.25, 0.25, 1.0])
    radial = (m.positions - [1, 2, 3]) / np.linalg.norm(m.positions - [1, 2, 3], axis=1, keepdims=True)
    assert np.min(np.sum(m.normals * radial, axis=1)) > 0.99


def test_draco_gltf(tmp_path, sphere):
    write_glb(tmp_path / "d.glb", sphere.positions, sphere.faces, draco=True)
    m = load_mesh(tmp_path / "d.glb")
    assert m.n_vertices == sphere.n_vertices
    assert np.allclose(m.positions, sphere.positions, atol=1e-3)  # 16-bit quantisation


def test_vertex_colours_ply_are_linearised(tmp_path, sphere):
    col = np.tile([188, 188, 188, 255], (sphere.n_vertices, 1)).astype(np.uint8)
    trimesh.Trimesh(sphere.positions, sphere.faces, vertex_colors=col, process=False).export(tmp_path / "c.ply")
    m = load_mesh(tmp_path / "c.ply")
    assert np.allclose(m.albedo, ((188 / 255 + 0.055) / 1.055) ** 2.4, atol=1e-6)  # sRGB decode


def test_degenerate_faces_counted(tmp_path, sphere):
    f = np.vstack([sphere.faces, [[0, 0, 1], [2, 2, 2]]])
    trimesh.Trimesh(sphere.positions, f, process=False).export(tmp_path / "z.ply")
    m = load_mesh(tmp_path / "z.ply")
    assert m.stats["degenerate_faces"] == 2


def test_bad_meshes(tmp_path, sphere):
    cases = {}
    (tmp_path / "empty.obj").write_text("# nothing\n")
    cases["empty.obj"] = "no"
    (tmp_path / "nan.obj").write_text("v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n")
    cases["nan.obj"] = "NaN"
    pos = sphere.positions.astype(np.float32)
    write_glb(tmp_path / "range.glb", pos, np.vstack([sphere.faces, [[0, 1, 9999]]]))
    cases["range.glb"] = "out of range"
    (tmp_path / "trunc.glb").write_bytes((tmp_path / "range.glb").read_bytes()[:200])
    cases["trunc.glb"] = "trunc.glb"
    (tmp_path / "junk.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 10\n")
    cases["junk.ply"] = "junk.ply"
    (tmp_path / "m.xyz").write_text("1 2 3\n")
    cases["m.xyz"] = "unknown mesh format"
    cases["missing.obj"] = "no such file"
    for name, match in cases.items():
        with pytest.raises(InputError, match=match) as exc:
            load_mesh(tmp_path / name)
        assert name in str(exc.value) and "\n" not in str(exc.value)
