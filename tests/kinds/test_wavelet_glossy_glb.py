"""Glossy wavelet bakes as .glb (issue 27, the viewer's file): round trip, the registry, the CLI, the Khronos
validator, vertices that a tool moved, and hostile files refused in one line (docs/format-bake.md, "Glossy
wavelet bakes as .glb")."""

from __future__ import annotations

import json
import urllib.request
from pathlib import Path

import numpy as np
import pygltflib
import pytest
import trimesh

from gltf_validator import validate
from hostile import assert_refused, run_prtkit
from prtkit.errors import InputError
from prtkit.geometry import finish_mesh
from prtkit.kinds.registry import KINDS, kind_of, load_any, load_bake, save_bake
from prtkit.kinds.wavelet_glossy import bake_wavelet_glossy_mesh, compress_wavelet_glossy_bake
from prtkit.lights.wavelet import cube_light
from prtkit.transfer import BakeOptions

ARRAYS = ("indptr", "rows", "values", "step")
EYE = (0.4, 1.5, 3.0)


def _mesh():
    m = trimesh.creation.icosphere(subdivisions=1)
    ground = np.array([[-2, -1.2, -2], [2, -1.2, -2], [2, -1.2, 2], [-2, -1.2, 2.0]])
    pos = np.vstack([m.vertices, ground])
    faces = np.vstack([m.faces, len(m.vertices) + np.array([[0, 2, 1], [0, 3, 2]])])
    return finish_mesh("ball", pos, faces)


def _bake(bits=8, diffuse=(0.3, 0.2, 0.1), lobe="phong:20", terms=3):
    return bake_wavelet_glossy_mesh(
        _mesh(), BakeOptions(mode="shadowed", quiet=True, threads=1), lobe=lobe, diffuse=diffuse,
        specular=(0.6, 0.7, 0.8), brdf_terms=terms, brdf_resolution=8, cube_size=4, rays=96, bits=bits,
    )  # fmt: skip


def _light():
    """A light on the 4 x 4 cube: a soft sky and one bright texel, all 96 coefficients."""
    cube = np.full((6, 4, 4, 3), 0.2)
    cube[2, 1, 2] = (40.0, 30.0, 20.0)
    return cube_light(cube)


@pytest.mark.parametrize("bits,diffuse", [(6, 0.0), (8, (0.3, 0.2, 0.1)), (16, 0.5), (32, (0.1, 0.0, 0.4))])
def test_round_trip_is_exact_and_relights_as_the_npz(tmp_path, bits, diffuse):
    b = _bake(bits, diffuse)
    assert b.transfer.nnz > 0 and b.diffuse_row == (max(np.atleast_1d(diffuse)) > 0)
    save_bake(tmp_path / "a.glb", b)
    save_bake(tmp_path / "a.npz", b)
    assert kind_of(tmp_path / "a.glb").name == "wavelet_glossy"
    c, d = load_any(tmp_path / "a.glb"), load_any(tmp_path / "a.npz")
    for f in ARRAYS:
        x, y = getattr(d.transfer, f), getattr(c.transfer, f)
        assert x.dtype == y.dtype and np.array_equal(x, y), f
    for f in ("view_table", "light_table", "sigma"):
        assert np.array_equal(getattr(c.brdf, f), getattr(d.brdf, f)), f
    assert (c.diffuse, c.specular, c.diffuse_row, c.mode, c.rows_per_vertex) == (
        d.diffuse, d.specular, d.diffuse_row, "shadowed", b.rows_per_vertex)  # fmt: skip
    # pygltflib drops empty lists from extras (meta's "blockers": [] when there were none), as for wavelet .glb.
    assert c.meta == {k: v for k, v in d.meta.items() if v != []} and c.meta["basis"] == "wavelet_glossy"
    np.testing.assert_array_equal(c.positions, d.positions)
    np.testing.assert_array_equal(c.normals, d.normals)
    np.testing.assert_array_equal(c.faces, d.faces)
    np.testing.assert_array_equal(_relit(c, _light()), _relit(d, _light()))  # the same numbers in, the same out
    save_bake(tmp_path / "b.glb", c)
    assert (tmp_path / "a.glb").read_bytes() == (tmp_path / "b.glb").read_bytes()
    with pytest.raises(InputError, match="glossy wavelet bake"):
        load_bake(tmp_path / "a.glb")  # the SH loader refuses it in one line


def _relit(bake, light):
    from prtkit.kinds.wavelet_glossy import relight_wavelet_glossy_bake

    return relight_wavelet_glossy_bake(bake, light, EYE)


def test_only_the_glossy_kind_claims_it(tmp_path):
    """The plain wavelet kind (asked earlier in the registry) and every other kind leave the file alone."""
    save_bake(tmp_path / "a.glb", _bake())
    claims = [k.name for k in KINDS if k.sniff(tmp_path / "a.glb")]
    assert claims[0] == "wavelet_glossy" and "wavelet" not in claims, claims


def test_layout(tmp_path):
    """The rows are PRTKIT_wavelet_transfer with channels = R; the BRDF is PRTKIT_wavelet_glossy; both used, not
    required; the mesh's extras name the kind (docs/format-bake.md)."""
    b = _bake()
    save_bake(tmp_path / "a.glb", b)
    g = pygltflib.GLTF2().load(str(tmp_path / "a.glb"))
    assert g.extensionsUsed == ["PRTKIT_wavelet_transfer", "PRTKIT_wavelet_glossy"] and not g.extensionsRequired
    info = g.meshes[0].extras["prtkit"]
    assert (info["format"], info["basis"], info["transfer"], info["brdf"]) == (
        "prtkit-wavelet-glossy-bake", "wavelet_glossy", "PRTKIT_wavelet_transfer", "PRTKIT_wavelet_glossy")  # fmt: skip
    prim = g.meshes[0].primitives[0]
    t, ge = prim.extensions["PRTKIT_wavelet_transfer"], prim.extensions["PRTKIT_wavelet_glossy"]
    r, k, m = b.rows_per_vertex, b.brdf.terms, b.brdf.resolution
    assert (t["channels"], t["vertices"], t["nnz"], t["cubeSize"]) == (r, b.n_vertices, b.transfer.nnz, 4)
    assert (ge["rowsPerVertex"], ge["diffuseRow"], ge["brdfTerms"], ge["brdfResolution"]) == (r, True, k, m)
    assert ge["diffuse"] == [0.3, 0.2, 0.1] and ge["specular"] == [0.6, 0.7, 0.8]
    assert ge["brdfSigma"] == b.brdf.sigma.tolist()
    for name, table in (("brdfView", b.brdf.view_table), ("brdfLight", b.brdf.light_table)):
        acc = g.accessors[ge[name]]
        assert (acc.type, acc.componentType, acc.count) == ("SCALAR", 5126, k * m * m), name
        view = g.bufferViews[acc.bufferView]
        raw = np.frombuffer(g.binary_blob(), "<f4", acc.count, view.byteOffset)
        np.testing.assert_array_equal(raw, table.reshape(-1))  # term-major, then rows t, then columns s
    step = g.accessors[t["step"]]
    assert step.count == b.n_vertices * r
    assert g.accessors[prim.attributes._prtkit_vertex].count == b.n_vertices


def test_khronos_validator(tmp_path):
    files = []
    for bits in (7, 32):
        files.append(tmp_path / f"g{bits}.glb")
        save_bake(files[-1], _bake(bits))
    # Two vendor extensions it does not know (infos) and the seven accessors only they use; no error, no warning.
    for f, r in validate(files).items():
        assert r["errors"] == 0 and r["warnings"] == 0, (f, r)
        assert sorted(r["codes"]) == ["UNSUPPORTED_EXTENSION"] * 2 + ["UNUSED_OBJECT"] * 7, (f, r)


def _edited(src: Path, dst: Path, edit) -> Path:
    g = pygltflib.GLTF2().load(str(src))
    edit(g)
    dst.write_bytes(b"".join(g.save_to_bytes()))
    return dst


def test_vertices_reordered_keep_their_rows_and_node_moves(tmp_path):
    """Vertices permuted with their _prtkit_vertex (as weld or reorder do) keep their own R rows; quantize's node
    translation and scale are applied; a rotation is refused."""
    b = _bake(16)
    save_bake(tmp_path / "a.glb", b)
    perm = np.random.default_rng(0).permutation(b.n_vertices)

    def permute(g):
        prim = g.meshes[0].primitives[0]
        blob = bytearray(g.binary_blob())
        for name, dt, c in (("POSITION", "<f4", 3), ("NORMAL", "<f4", 3), ("_prtkit_vertex", "<u2", 2)):
            acc = g.accessors[getattr(prim.attributes, name)]
            off = g.bufferViews[acc.bufferView].byteOffset
            a = np.frombuffer(blob, dt, acc.count * c, off).reshape(acc.count, c)
            blob[off : off + a.nbytes] = a[perm].tobytes()
        idx = g.accessors[prim.indices]
        off = g.bufferViews[idx.bufferView].byteOffset
        faces = np.frombuffer(blob, "<u4", idx.count, off)
        blob[off : off + faces.nbytes] = np.argsort(perm)[faces].astype("<u4").tobytes()
        g.set_binary_blob(bytes(blob))

    c = load_any(_edited(tmp_path / "a.glb", tmp_path / "p.glb", permute))
    r, m = b.rows_per_vertex, 6 * 16
    want = b.transfer.to_dense().reshape(b.n_vertices, r, m)[perm]
    np.testing.assert_array_equal(c.transfer.to_dense().reshape(-1, r, m), want)
    np.testing.assert_array_equal(c.positions, b.positions[perm].astype(np.float32))
    # The same vertex relights the same (its rows, normal and position moved together).
    np.testing.assert_allclose(_relit(c, _light()), _relit(load_any(tmp_path / "a.glb"), _light())[perm], rtol=1e-6)

    def move(g):
        g.nodes[0].translation, g.nodes[0].scale = [1.0, 2.0, 3.0], [2.0, 2.0, 2.0]

    c = load_any(_edited(tmp_path / "a.glb", tmp_path / "m.glb", move))
    np.testing.assert_allclose(c.positions, b.positions * 2 + [1, 2, 3], atol=1e-5)

    def rotate(g):
        g.nodes[0].rotation = [0.0, 0.7071068, 0.0, 0.7071068]

    with pytest.raises(InputError, match="does not rotate"):
        load_any(_edited(tmp_path / "a.glb", tmp_path / "r.glb", rotate))


def _ext(name):
    def get(g):
        return g.meshes[0].primitives[0].extensions[name]

    return get


GLOSSY, TRANSFER = _ext("PRTKIT_wavelet_glossy"), _ext("PRTKIT_wavelet_transfer")
HOSTILE = {
    "no glossy extension": (
        lambda g: g.meshes[0].primitives[0].extensions.pop("PRTKIT_wavelet_glossy"),
        "glossy wavelet data missing: the primitive has no PRTKIT_wavelet_glossy",
    ),
    "empty glossy extension": (lambda g: GLOSSY(g).clear(), "malformed glossy wavelet bake"),
    "rows per vertex": (lambda g: GLOSSY(g).update(rowsPerVertex=7), "rowsPerVertex 7"),
    "channels": (lambda g: TRANSFER(g).update(channels=3), "channels 3"),
    "view accessor": (lambda g: GLOSSY(g).update(brdfView=999), "brdfView: accessor 999"),
    "view of the wrong size": (lambda g: GLOSSY(g).update(brdfView=TRANSFER(g)["indptr"]), "brdfView"),
    "terms": (lambda g: GLOSSY(g).update(brdfTerms=65), "brdfTerms 65"),
    "sigma": (lambda g: GLOSSY(g).update(brdfSigma="many"), "brdfSigma"),
    "sigma rising": (lambda g: GLOSSY(g).update(brdfSigma=[0.0] + GLOSSY(g)["brdfSigma"][1:]), "descending"),
    "colour": (lambda g: GLOSSY(g).update(specular=[0.5, -1.0, 0.5]), "specular"),
    "diffuse row": (lambda g: GLOSSY(g).update(diffuseRow="yes"), "malformed glossy wavelet bake"),
    "nnz": (lambda g: TRANSFER(g).update(nnz=10**12), "nnz"),
    "vertices": (lambda g: TRANSFER(g).update(vertices=3), "PRTKIT_wavelet_transfer.nnz"),
    "vertices less one": (lambda g: TRANSFER(g).update(vertices=TRANSFER(g)["vertices"] - 1), "step: accessor"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_files_are_refused_in_one_line(tmp_path, case):
    save_bake(tmp_path / "a.glb", _bake())
    edit, words = HOSTILE[case]
    bad = _edited(tmp_path / "a.glb", tmp_path / "bad.glb", edit)
    assert kind_of(bad).name == "wavelet_glossy"
    with pytest.raises(InputError, match=words) as exc:
        load_any(bad)
    assert "\n" not in str(exc.value) and "bad.glb" in str(exc.value)


def test_cli_info_relight_truncated_and_compressed(tmp_path):
    b = _bake()
    save_bake(tmp_path / "a.glb", b)
    r = run_prtkit(["info", tmp_path / "a.glb", "--json"])
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert (d["basis"], d["rows_per_vertex"], d["brdf_terms"], d["cube_size"]) == ("wavelet_glossy", 4, 3, 4)
    r = run_prtkit(["relight", tmp_path / "a.glb", "--light", "lebombo_512", "--view", "0,1,3", "--terms", 50,
                    "-q", "-o", tmp_path / "r.npz"])  # fmt: skip
    assert r.returncode == 0, r.stderr
    data = (tmp_path / "a.glb").read_bytes()
    (tmp_path / "cut.glb").write_bytes(data[: len(data) * 2 // 3])
    r = run_prtkit(["relight", tmp_path / "cut.glb", "--light", "lebombo_512", "--view", "0,1,3", "-o",
                    tmp_path / "x.npz"])  # fmt: skip
    assert "cut.glb" in assert_refused(r, tmp_path, [tmp_path / "x.npz"])
    small = compress_wavelet_glossy_bake(b, 2, 1)
    with pytest.raises(InputError, match="compressed glossy wavelet bake") as exc:
        save_bake(tmp_path / "c.glb", small)
    assert "\n" not in str(exc.value) and not (tmp_path / "c.glb").exists()
    save_bake(tmp_path / "c.npz", small)
    r = run_prtkit(["view", tmp_path / "c.npz", "--no-open", "--port", 0])
    assert "view the bake it was compressed from" in assert_refused(r, tmp_path, [])


def test_view_serves_a_glossy_npz_as_its_glb(tmp_path):
    """`prtkit view BAKE.npz`: the server hands the page the glossy wavelet .glb, holding the .npz's rows."""
    from prtkit.cli import viewer_server as vs

    b = _bake()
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
    back = load_any(tmp_path / "served.glb")
    np.testing.assert_array_equal(back.transfer.to_dense(), b.transfer.to_dense())
    assert back.brdf.terms == 3 and back.diffuse == b.diffuse


def test_cli_bake_writes_the_glb(tmp_path):
    """`prtkit bake --basis wavelet --material glossy -o X.glb` writes the viewer's file; it reads as the .npz."""
    m = _mesh()
    trimesh.Trimesh(m.positions, m.faces, process=False).export(tmp_path / "ball.ply")
    base = ["bake", tmp_path / "ball.ply", "--basis", "wavelet", "--material", "glossy", "--lobe", "ward:0.3",
            "--cube-size", 4, "--brdf-terms", 2, "--brdf-resolution", 8, "--mode", "unshadowed", "--quiet"]  # fmt: skip
    for out in ("g.glb", "g.npz"):
        r = run_prtkit([*base, "-o", tmp_path / out])
        assert r.returncode == 0, r.stderr
    assert kind_of(tmp_path / "g.glb").name == "wavelet_glossy"
    a, b = load_any(tmp_path / "g.glb"), load_any(tmp_path / "g.npz")
    np.testing.assert_array_equal(a.transfer.to_dense(), b.transfer.to_dense())
    np.testing.assert_array_equal(_relit(a, _light()), _relit(b, _light()))
