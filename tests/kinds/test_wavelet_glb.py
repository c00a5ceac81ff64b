"""Wavelet bakes as .glb (issue 14): round trip, the CLI, the Khronos validator, refusals."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pygltflib
import pytest
import trimesh

from gltf_validator import validate
from hostile import assert_refused, run_prtkit
from prtkit.geometry import finish_mesh
from prtkit.kinds.registry import load_any_bake, load_bake, save_bake
from prtkit.kinds.wavelet.build import bake_wavelet_mesh
from prtkit.transfer import BakeOptions

VIEWER = Path(__file__).resolve().parents[2] / "viewer"


def _mesh():
    m = trimesh.creation.icosphere(subdivisions=1)
    ground = np.array([[-2, -1.2, -2], [2, -1.2, -2], [2, -1.2, 2], [-2, -1.2, 2.0]])
    pos = np.vstack([m.vertices, ground])
    faces = np.vstack([m.faces, len(m.vertices) + np.array([[0, 2, 1], [0, 3, 2]])])
    return finish_mesh("ball", pos, faces)


@pytest.mark.parametrize("bits,channels", [(6, 1), (8, 3), (16, 1), (32, 3)])
def test_glb_round_trip_is_exact(tmp_path, bits, channels):
    b = bake_wavelet_mesh(_mesh(), BakeOptions(mode="shadowed", channels=channels), cube_size=4, rays=192, bits=bits)
    assert b.transfer.nnz > 0
    save_bake(tmp_path / "a.glb", b)
    c = load_any_bake(tmp_path / "a.glb")
    for f in ("indptr", "rows", "values", "step"):
        x, y = getattr(b.transfer, f), getattr(c.transfer, f)
        assert x.dtype == y.dtype and np.array_equal(x, y), f
    assert (c.cube_size, c.bits, c.channels, c.mode) == (4, bits, channels, "shadowed")
    assert c.meta["basis"] == "wavelet" and c.meta["bits"] == bits
    np.testing.assert_array_equal(c.positions, b.positions.astype(np.float32))
    np.testing.assert_array_equal(c.normals, b.normals.astype(np.float32))
    np.testing.assert_array_equal(c.faces, b.faces)
    save_bake(tmp_path / "b.glb", c)
    assert (tmp_path / "a.glb").read_bytes() == (tmp_path / "b.glb").read_bytes()
    # The .glb and the .npz hold the same bake.
    save_bake(tmp_path / "a.npz", b)
    d = load_any_bake(tmp_path / "a.npz")
    assert np.array_equal(d.transfer.to_dense(), c.transfer.to_dense())
    with pytest.raises(Exception, match="wavelet bake"):
        load_bake(tmp_path / "a.glb")  # the SH loader refuses it in one line


def _stripped(src: Path, dst: Path) -> None:
    """What a glTF tool that does not know PRTKIT_wavelet_transfer does: the extension dropped (the real tools:
    tests/io/test_gltf_tools_matrix.py)."""
    g = pygltflib.GLTF2().load(str(src))
    del g.meshes[0].primitives[0].extensions["PRTKIT_wavelet_transfer"]
    g.extensionsUsed = []
    dst.write_bytes(b"".join(g.save_to_bytes()))


def test_cli_bake_glb_info_and_stripped_file(tmp_path):
    m = _mesh()
    trimesh.Trimesh(m.positions, m.faces, process=False).export(tmp_path / "ball.ply")
    out = tmp_path / "ball.glb"
    r = run_prtkit(["bake", tmp_path / "ball.ply", "--basis", "wavelet", "--cube-size", 4, "--rays", 96,
                    "--mode", "shadowed", "--bits", 7, "--quiet", "-o", out])  # fmt: skip
    assert r.returncode == 0, r.stderr
    r = run_prtkit(["info", out, "--json"])
    assert r.returncode == 0, r.stderr
    assert '"wavelet"' in r.stdout and '"cube_size": 4' in r.stdout
    _stripped(out, tmp_path / "cut.glb")
    r = run_prtkit(["relight", tmp_path / "cut.glb", "--light", "lebombo_512", "-o", tmp_path / "r.npz"])
    assert_refused(r, tmp_path, [tmp_path / "r.npz"], "wavelet data missing: the primitive has no PRTKIT_wavelet")
    r = run_prtkit(["bake", tmp_path / "ball.ply", "--basis", "wavelet", "--glb-bits", 8, "-o", tmp_path / "x.glb"])
    assert_refused(r, tmp_path, [tmp_path / "x.glb"], "--glb-bits")


def test_khronos_validator(tmp_path):
    files = []
    for bits, c in ((7, 1), (32, 3)):
        b = bake_wavelet_mesh(_mesh(), BakeOptions(mode="shadowed", channels=c), cube_size=4, rays=96, bits=bits)
        files.append(tmp_path / f"w{bits}.glb")
        save_bake(files[-1], b)
    # The validator does not know prtkit's extension: it says so (UNSUPPORTED_EXTENSION) and sees nothing use the
    # transfer's four accessors (UNUSED_OBJECT), both infos (docs/format-bake.md); no error, no warning.
    for f, r in validate(files).items():
        assert r["errors"] == 0 and r["warnings"] == 0, (f, r)
        assert sorted(r["codes"]) == ["UNSUPPORTED_EXTENSION"] + ["UNUSED_OBJECT"] * 4, (f, r)


def test_layout_extension_and_vertex_numbers(tmp_path):
    """The transfer is the primitive's PRTKIT_wavelet_transfer (listed in extensionsUsed, not required), its arrays
    accessors of 4-byte elements; _prtkit_vertex numbers the vertices; the mesh's extras name the kind."""
    b = bake_wavelet_mesh(_mesh(), BakeOptions(mode="shadowed", channels=3), cube_size=4, rays=96, bits=8)
    save_bake(tmp_path / "a.glb", b)
    g = pygltflib.GLTF2().load(str(tmp_path / "a.glb"))
    assert g.extensionsUsed == ["PRTKIT_wavelet_transfer"] and not g.extensionsRequired
    info = g.meshes[0].extras["prtkit"]
    assert info["basis"] == "wavelet" and info["transfer"] == "PRTKIT_wavelet_transfer" and "wavelet" not in info
    prim = g.meshes[0].primitives[0]
    ext = prim.extensions["PRTKIT_wavelet_transfer"]
    t = b.transfer
    assert {k: ext[k] for k in ("cubeSize", "bits", "channels", "vertices", "nnz", "vertexAttribute")} == {
        "cubeSize": 4, "bits": 8, "channels": 3, "vertices": t.n_vertices, "nnz": t.nnz,
        "vertexAttribute": "_prtkit_vertex"}  # fmt: skip
    want = {"indptr": ("SCALAR", 5125, 6 * 16 + 1), "rows": ("SCALAR", 5125, t.nnz),
            "values": ("VEC4", 5120, -(-t.nnz // 4)), "step": ("SCALAR", 5126, 3 * t.n_vertices)}  # fmt: skip
    for name, (typ, comp, count) in want.items():
        acc = g.accessors[ext[name]]
        assert (acc.type, acc.componentType, acc.count) == (typ, comp, count), name
        assert g.bufferViews[acc.bufferView].target is None, name
    vid = g.accessors[prim.attributes._prtkit_vertex]
    assert (vid.type, vid.componentType, vid.count) == ("VEC2", 5123, t.n_vertices)


def _edited(src: Path, dst: Path, edit) -> None:
    g = pygltflib.GLTF2().load(str(src))
    edit(g)
    dst.write_bytes(b"".join(g.save_to_bytes()))


def test_vertex_numbers_follow_the_vertices_or_are_refused(tmp_path):
    """Vertices reordered with their _prtkit_vertex get their own rows; a missing or unfit attribute is refused."""
    b = bake_wavelet_mesh(_mesh(), BakeOptions(mode="shadowed", channels=1), cube_size=4, rays=96, bits=16)
    save_bake(tmp_path / "a.glb", b)
    g = pygltflib.GLTF2().load(str(tmp_path / "a.glb"))
    prim = g.meshes[0].primitives[0]
    perm = np.random.default_rng(0).permutation(b.n_vertices)  # file vertex j is vertex perm[j]
    blob = bytearray(g.binary_blob())
    for name, dt in (("POSITION", "<f4"), ("NORMAL", "<f4"), ("_prtkit_vertex", "<u2")):
        acc = g.accessors[getattr(prim.attributes, name)]
        view = g.bufferViews[acc.bufferView]
        a = np.frombuffer(blob, dt, acc.count * (3 if dt == "<f4" else 2), view.byteOffset).reshape(acc.count, -1)
        blob[view.byteOffset : view.byteOffset + a.nbytes] = a[perm].tobytes()
    inv = np.argsort(perm)
    idx = g.accessors[prim.indices]
    view = g.bufferViews[idx.bufferView]
    faces = np.frombuffer(blob, "<u4", idx.count, view.byteOffset)
    blob[view.byteOffset : view.byteOffset + faces.nbytes] = inv[faces].astype("<u4").tobytes()
    g.set_binary_blob(bytes(blob))
    (tmp_path / "p.glb").write_bytes(b"".join(g.save_to_bytes()))
    c = load_any_bake(tmp_path / "p.glb")
    np.testing.assert_array_equal(c.positions, b.positions[perm].astype(np.float32))
    np.testing.assert_array_equal(c.transfer.to_dense(), b.transfer.to_dense()[perm])
    np.testing.assert_array_equal(c.positions[c.faces], b.positions[b.faces].astype(np.float32))

    def drop(g):
        del g.meshes[0].primitives[0].attributes._prtkit_vertex

    _edited(tmp_path / "a.glb", tmp_path / "d.glb", drop)
    with pytest.raises(Exception, match="attribute _prtkit_vertex is missing"):
        load_any_bake(tmp_path / "d.glb")

    def normalized(g):
        g.accessors[g.meshes[0].primitives[0].attributes._prtkit_vertex].normalized = True
        g.extensionsUsed.append("KHR_mesh_quantization")

    _edited(tmp_path / "a.glb", tmp_path / "n.glb", normalized)
    with pytest.raises(Exception, match="_prtkit_vertex must hold one vertex number.*KHR_mesh_quantization") as exc:
        load_any_bake(tmp_path / "n.glb")
    assert "\n" not in str(exc.value)


def test_empty_transfer_round_trip(tmp_path):
    """A transfer with no stored coefficient: no rows or values accessor (glTF has no empty accessor)."""
    from prtkit.kinds.wavelet.model import WaveletBake
    from prtkit.wavelet import SparseTransfer

    m = _mesh()
    v = m.n_vertices
    t = SparseTransfer(
        4, v, 1, 8, np.zeros(97, np.int64), np.zeros(0, np.int32), np.zeros(0, np.int8), np.zeros(v, np.float32)
    )
    save_bake(tmp_path / "e.glb", WaveletBake(m.positions, m.normals, m.faces, t, "shadowed", {}))
    g = pygltflib.GLTF2().load(str(tmp_path / "e.glb"))
    assert set(g.meshes[0].primitives[0].extensions["PRTKIT_wavelet_transfer"]) >= {"indptr", "step"}
    assert "rows" not in g.meshes[0].primitives[0].extensions["PRTKIT_wavelet_transfer"]
    assert load_any_bake(tmp_path / "e.glb").transfer.nnz == 0


def test_node_translation_and_scale_are_applied(tmp_path):
    """quantize's node transform (translation, uniform scale) leaves directions alone: applied, not refused."""
    b = bake_wavelet_mesh(_mesh(), BakeOptions(mode="unshadowed"), cube_size=4, rays=96, bits=8)
    save_bake(tmp_path / "a.glb", b)

    def move(g):
        g.nodes[0].translation, g.nodes[0].scale = [1.0, 2.0, 3.0], [2.0, 2.0, 2.0]

    _edited(tmp_path / "a.glb", tmp_path / "m.glb", move)
    c = load_any_bake(tmp_path / "m.glb")
    np.testing.assert_allclose(c.positions, b.positions * 2 + [1, 2, 3], atol=1e-5)
    np.testing.assert_array_equal(c.transfer.to_dense(), b.transfer.to_dense())


def test_node_transform_is_refused(tmp_path):
    b = bake_wavelet_mesh(_mesh(), BakeOptions(mode="unshadowed"), cube_size=4, rays=96, bits=8)
    save_bake(tmp_path / "a.glb", b)
    g = pygltflib.GLTF2().load(str(tmp_path / "a.glb"))
    g.nodes[0].rotation = [0.0, 0.7071068, 0.0, 0.7071068]
    (tmp_path / "r.glb").write_bytes(b"".join(g.save_to_bytes()))
    with pytest.raises(Exception, match="does not rotate"):
        load_any_bake(tmp_path / "r.glb")
    _ = sys.executable


def test_view_serves_a_wavelet_npz_as_its_glb(tmp_path):
    """`prtkit view BAKE.npz` on a wavelet bake: the server hands the page the wavelet .glb layout,
    holding exactly the .npz's sparse transfer (read back by the .glb reader, not the server)."""
    import urllib.request

    from prtkit.cli import viewer_server as vs

    b = bake_wavelet_mesh(_mesh(), BakeOptions(mode="shadowed", channels=1), cube_size=4, rays=96, bits=8)
    save_bake(tmp_path / "w.npz", b)
    dist = tmp_path / "dist"
    dist.mkdir()
    (dist / "index.html").write_text("<!doctype html><title>stand-in</title>")
    with vs.ViewerServer(tmp_path / "w.npz", None, port=0, dist=dist) as srv:
        srv.start()
        with urllib.request.urlopen(f"http://127.0.0.1:{srv.port}/data/model.glb", timeout=10) as r:
            body = r.read()
    assert body[:4] == b"glTF"
    (tmp_path / "served.glb").write_bytes(body)
    back = load_any_bake(tmp_path / "served.glb")
    np.testing.assert_array_equal(back.transfer.to_dense(), b.transfer.to_dense())
