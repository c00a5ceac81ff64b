"""Loading a mesh makes no whole-array temporaries (issue 19, docs/scale.md "The memory model").

A 10.8M-vertex .glb used to peak at 7.3 GB while loading, seven times the Mesh it makes.  Here a
generated .glb of 202k vertices (more than one slice of every chunked step) is loaded under
tracemalloc, which numpy reports its array allocations to, and the result is compared bit for bit with
the whole-array numpy computation written out below.
"""

import tracemalloc

import numpy as np
import pygltflib as g
import pytest

from prtkit.geometry import load_mesh
from prtkit.io.glb_builder import GlbBuilder

N = 450  # an N x N grid: 202k vertices, 403k triangles (more than one slice of each chunked step)


def _grid(rng):
    """A wavy N x N height field (float32), its normals with a few zeroed, uint32 faces with a few degenerate."""
    t = np.linspace(-1.0, 1.0, N)
    x, z = np.meshgrid(t, t, indexing="ij")
    y = 0.1 * np.sin(7 * x) * np.cos(5 * z) + 1e-3 * rng.standard_normal(x.shape)
    pos = np.stack([x.ravel(), y.ravel(), z.ravel()], 1).astype(np.float32)
    nrm = np.stack([-0.7 * np.cos(7 * x).ravel(), np.ones(x.size), 0.5 * np.sin(5 * z).ravel()], 1).astype(np.float32)
    nrm[rng.choice(len(nrm), 300, replace=False)] = 0.0  # replaced by the geometric normal
    idx = np.arange(N * N).reshape(N, N)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = np.vstack([np.stack([a, d, b], 1), np.stack([b, d, c], 1)]).astype(np.uint32)
    # Shuffled, each face's corners rotated: a vertex is the same corner of several faces in different
    # slices, so a sum that restarted at each slice (np.bincount per slice) would round differently.
    turn = (np.arange(3) + rng.integers(0, 3, len(faces))[:, None]) % 3
    faces = np.take_along_axis(faces, turn, axis=1)[rng.permutation(len(faces))]
    rows = rng.choice(len(faces), 50, replace=False)
    faces[rows, 2] = faces[rows, 0]  # degenerate: a repeated corner
    faces[7, 1] = faces[7, 0]  # certainly degenerate
    return pos, nrm, faces


def _write(path, pos, nrm, faces, node):
    b = GlbBuilder()
    attrs = g.Attributes(
        POSITION=b.add(pos, "VEC3", g.FLOAT, g.ARRAY_BUFFER, minmax=True),
        NORMAL=b.add(nrm, "VEC3", g.FLOAT, g.ARRAY_BUFFER),
    )
    indices = b.add(faces.reshape(-1, 1), "SCALAR", g.UNSIGNED_INT, g.ELEMENT_ARRAY_BUFFER)
    gltf = g.GLTF2(
        asset=g.Asset(version="2.0"),
        scene=0,
        scenes=[g.Scene(nodes=[0])],
        nodes=[node],
        meshes=[g.Mesh(primitives=[g.Primitive(attributes=attrs, indices=indices, mode=4)])],
    )
    path.write_bytes(b.finish(gltf))
    return path


def _traced_load(path, **kwargs):
    tracemalloc.start()
    try:
        mesh = load_mesh(path, **kwargs)
        return mesh, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


NODE = g.Node(mesh=0, translation=[0.5, -2.0, 3.0], rotation=[0.2, 0.1, -0.3, 0.9273618495495703])


@pytest.fixture(scope="module")
def big(tmp_path_factory):
    """The grid with zero normals and degenerate faces: (mesh, the arrays written, the node)."""
    pos, nrm, faces = _grid(np.random.default_rng(19))
    path = _write(tmp_path_factory.mktemp("big") / "grid.glb", pos, nrm, faces, NODE)
    return load_mesh(path), (pos, nrm, faces, NODE)


def test_load_peak_is_the_mesh_plus_slices(tmp_path):
    """The case of issue 19's benchmark: positions and (non-zero) normals float32, uint32 indices, a node."""
    pos, nrm, faces = _grid(np.random.default_rng(7))
    nrm[np.all(nrm == 0, axis=1)] = (0, 1, 0)
    path = _write(tmp_path / "grid.glb", pos, nrm, faces, NODE)
    mesh, peak = _traced_load(path)
    final = mesh.positions.nbytes + mesh.normals.nbytes + mesh.faces.nbytes
    # Whole-array loading held the file's buffer twice, float32 and uint32 copies, and (F, 3, 3) corner
    # positions for the face areas: 7x the Mesh.  Sliced, the temporaries are a few MB (7 MB, 0.37x here).
    assert peak < 1.5 * final, (peak / 1e6, final / 1e6, path.stat().st_size / 1e6)
    assert mesh.stats == {"degenerate_faces": 51, "normals": "from file"}


def test_computed_normals_peak(tmp_path):
    """Normals computed (angle-weighted): its sums add 24 bytes a vertex, the rest is slices (12 MB here)."""
    pos32, _, faces32 = _grid(np.random.default_rng(7))
    b = GlbBuilder()
    attrs = {"POSITION": b.add(pos32, "VEC3", g.FLOAT, g.ARRAY_BUFFER)}
    indices = b.add(faces32.reshape(-1, 1), "SCALAR", g.UNSIGNED_INT, g.ELEMENT_ARRAY_BUFFER)
    (tmp_path / "plain.glb").write_bytes(b.single_mesh(attrs, indices, {}))
    # 180: smooth across every edge, the plain angle-weighted normals (the grid's noise has creases over 40
    # degrees, which the default splits: tests/geometry/test_crease.py).
    mesh, peak = _traced_load(tmp_path / "plain.glb", crease_angle=180)
    final = mesh.positions.nbytes + mesh.normals.nbytes + mesh.faces.nbytes
    assert peak < 1.75 * final + 24 * mesh.n_vertices, (peak / 1e6, final / 1e6)
    pos, faces = pos32.astype(np.float64), faces32.astype(np.int64)
    degenerate = _degenerate(pos, faces)
    assert mesh.normals.tobytes() == _angle_weighted_whole(pos, faces[~degenerate]).tobytes()
    assert mesh.stats == {
        "degenerate_faces": int(degenerate.sum()),
        "normals": "computed (angle-weighted)",
        "crease_angle": 180.0,
    }


def _matrix(node):
    """(3x3, translation) of the node's world matrix, the identity times its T * R (glTF 2.0 section 3.5.3)."""
    x, y, z, w = np.asarray(node.rotation) / np.linalg.norm(node.rotation)
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = r, node.translation
    world = np.eye(4) @ m
    return world[:3, :3], world[:3, 3]


def _unit_face_normals(pos, faces):
    p = pos[faces]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    area2 = np.linalg.norm(n, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.where(area2[:, None] > 0, n / np.where(area2 > 0, area2, 1.0)[:, None], 0.0)
    return unit, 0.5 * area2


def _degenerate(pos, faces):
    return _unit_face_normals(pos, faces)[1] <= (1e-12 * np.linalg.norm(pos.max(0) - pos.min(0))) ** 2


def _angle_weighted_whole(pos, faces):
    """The whole-array angle-weighted normals: all corners at once, one np.bincount per corner and axis."""
    fn = _unit_face_normals(pos, faces)[0]
    p = pos[faces]
    out = np.zeros_like(pos)
    for c in range(3):
        e1 = p[:, (c + 1) % 3] - p[:, c]
        e2 = p[:, (c + 2) % 3] - p[:, c]
        denom = np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            cosang = np.where(denom > 0, np.einsum("ij,ij->i", e1, e2) / np.where(denom > 0, denom, 1), 1.0)
        w = fn * np.arccos(np.clip(cosang, -1.0, 1.0))[:, None]
        for k in range(3):
            out[:, k] += np.bincount(faces[:, c], weights=w[:, k], minlength=len(pos))
    norm = np.linalg.norm(out, axis=1)
    good = norm > 1e-30
    out[good] /= norm[good, None]
    out[~good] = (0.0, 1.0, 0.0)
    return out


def test_sliced_loading_gives_the_whole_array_bits(big):
    mesh, (pos32, nrm32, faces32, node) = big
    lin, t = _matrix(node)
    # The whole-array computation, as numpy writes it.
    pos = pos32.astype(np.float64) @ lin.T + t
    faces = faces32.astype(np.int64)
    degenerate = _degenerate(pos, faces)
    n = nrm32.astype(np.float64) @ np.linalg.inv(lin)
    n = n / np.maximum(np.abs(n).max(axis=1), 1e-300)[:, None]
    zero = np.linalg.norm(n, axis=1) < 1e-12
    n[zero] = _angle_weighted_whole(pos, faces[~degenerate])[zero]
    n = n / np.linalg.norm(n, axis=1)[:, None]

    assert mesh.positions.dtype == np.float64 and mesh.faces.dtype == np.int64 and mesh.normals.dtype == np.float64
    assert mesh.positions.tobytes() == pos.tobytes()  # bits, signed zeros included
    assert mesh.faces.tobytes() == faces.tobytes()
    assert mesh.normals.tobytes() == n.tobytes()
    assert 50 <= degenerate.sum() <= 51 and zero.sum() == 300
    assert mesh.stats == {
        "degenerate_faces": int(degenerate.sum()),
        "zero_normals_replaced": 300,
        "normals": "from file",
    }


def test_lazy_strided_accessors_read_in_slices(tmp_path):
    """An interleaved view (byteStride) of more elements than one slice: the lazy .glb reading, slice by
    slice from the file, gives what numpy's strided view of the whole buffer gives; a file truncated after
    loading is refused naming it."""
    from prtkit.errors import InputError
    from prtkit.io.gltf import load_gltf, read_accessor

    rng = np.random.default_rng(3)
    n = 150_001
    rows = np.zeros(n, [("p", "<f4", 3), ("c", "<u2", 2), ("i", "<u4")])  # 20-byte elements
    rows["p"] = rng.standard_normal((n, 3))
    rows["c"] = rng.integers(0, 65536, (n, 2))
    rows["i"] = rng.integers(0, 2**32, n, dtype=np.uint64)
    blob = rows.tobytes()
    gltf = g.GLTF2(
        asset=g.Asset(version="2.0"),
        bufferViews=[g.BufferView(buffer=0, byteOffset=0, byteLength=len(blob), byteStride=20)],
        accessors=[
            g.Accessor(bufferView=0, byteOffset=0, componentType=g.FLOAT, count=n, type="VEC3"),
            g.Accessor(
                bufferView=0, byteOffset=12, componentType=g.UNSIGNED_SHORT, count=n, type="VEC2", normalized=True
            ),
            g.Accessor(bufferView=0, byteOffset=16, componentType=g.UNSIGNED_INT, count=n, type="SCALAR"),
        ],
        buffers=[g.Buffer(byteLength=len(blob))],
    )
    gltf.set_binary_blob(blob)
    path = tmp_path / "strided.glb"
    path.write_bytes(b"".join(gltf.save_to_bytes()))
    lazy, eager = load_gltf(path, lazy=True), load_gltf(path)
    assert eager.binary_blob() == blob and lazy.binary_blob() is None
    expect = [rows["p"].astype(np.float64), rows["c"] / 65535.0, rows["i"]]
    for k, want in enumerate(expect):
        for got in (read_accessor(lazy, path, k, {}), read_accessor(eager, path, k, {})):
            assert got.dtype == want.dtype and got.tobytes() == want.tobytes()
    assert read_accessor(lazy, path, 2, {}, integers_as=np.int64).tobytes() == rows["i"].astype(np.int64).tobytes()
    with open(path, "r+b") as f:
        f.truncate(len(blob) // 2)
    with pytest.raises(InputError, match="changed while it was read"):
        read_accessor(lazy, path, 2, {})
