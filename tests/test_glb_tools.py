"""Bake .glb files as glTF tools leave them: node transforms, lowercase attribute names, compressed tables."""

import json
import struct

import numpy as np
import pytest

from gltf_validator import validate
from meshes import icosphere
from prtkit.errors import InputError
from prtkit.kinds.registry import load_bake, save_bake
from prtkit.kinds.sh.model import Bake
from prtkit.sh import rotation_matrix


def _bake(order=3, channels=3):
    m = icosphere(1)
    rng = np.random.default_rng(1)
    t = rng.normal(size=(m.n_vertices, channels, order * order)).astype(np.float32)
    return Bake(m.positions, m.normals, m.faces, t, order, "shadowed", {"shadowed": t}, {"rays": 8})


def _glb_json(path):
    data = path.read_bytes()
    n = struct.unpack_from("<I", data, 12)[0]
    return json.loads(data[20 : 20 + n]), data[20 + n :]


def _write_glb(path, doc, rest):
    js = json.dumps(doc).encode()
    js += b" " * ((-len(js)) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js + rest
    path.write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)


def _with_nodes(src, dst, nodes):
    """The bake ``src`` with its mesh moved under ``nodes`` (nodes[-1] holds the mesh, nodes[0] is the root)."""
    doc, rest = _glb_json(src)
    doc["nodes"] = nodes
    doc["scenes"] = [{"nodes": [0]}]
    _write_glb(dst, doc, rest)


def _quat_matrix(q):
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_node_trs_under_parent_matrix(tmp_path):
    b = _bake()
    save_bake(tmp_path / "b.glb", b)
    ang = 0.7
    q = [0.0, np.sin(ang / 2) * 0.6, np.sin(ang / 2) * 0.8, np.cos(ang / 2)]
    parent = np.eye(4)
    parent[:3, 3] = [1.0, -2.0, 0.5]
    parent[:3, :3] *= 2.0
    nodes = [
        {"children": [1], "matrix": [float(x) for x in parent.T.reshape(-1)]},
        {"mesh": 0, "translation": [0.25, 0.0, 3.0], "rotation": q, "scale": [1.5, 1.5, 1.5]},
    ]
    _with_nodes(tmp_path / "b.glb", tmp_path / "moved.glb", nodes)
    r = load_bake(tmp_path / "moved.glb")
    rot = _quat_matrix(q)
    a = 2.0 * rot * 1.5
    t = parent[:3, 3] + 2.0 * np.array([0.25, 0.0, 3.0])
    pos = b.positions.astype(np.float64) @ a.T + t
    nrm = b.normals.astype(np.float64) @ np.linalg.inv(a)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    assert np.allclose(r.positions, pos, atol=1e-5)
    assert np.allclose(r.normals, nrm, atol=1e-6)
    rsh = rotation_matrix(rot, 3)
    assert np.allclose(r.transfer, b.transfer @ rsh.T, atol=1e-5)
    # The world-frame transfer under the world-frame light equals the original under the unrotated light.
    light = np.random.default_rng(2).normal(size=9)
    assert np.allclose(r.transfer @ (rsh @ light), b.transfer @ light, atol=1e-4)


def test_node_translation_only_keeps_transfer(tmp_path):
    b = _bake()
    save_bake(tmp_path / "b.glb", b)
    _with_nodes(tmp_path / "b.glb", tmp_path / "t.glb", [{"mesh": 0, "translation": [0, 5, 0], "scale": [3, 3, 3]}])
    r = load_bake(tmp_path / "t.glb")
    assert np.allclose(r.positions, b.positions * 3 + [0, 5, 0], atol=1e-5)
    assert np.allclose(r.normals, b.normals, atol=1e-6)
    assert np.array_equal(r.transfer, b.transfer)


@pytest.mark.parametrize(
    ("node", "needle"),
    [
        ({"mesh": 0, "scale": [1, 2, 1]}, "non-uniform"),
        ({"mesh": 0, "scale": [-1, 1, 1]}, "mirror"),
        ({"mesh": 0, "rotation": [0, 0, 0, 0]}, "unit quaternion"),
        ({"mesh": 0, "matrix": [1, 0, 0]}, "matrix"),
    ],
)
def test_node_transform_refused(tmp_path, node, needle):
    save_bake(tmp_path / "b.glb", _bake())
    _with_nodes(tmp_path / "b.glb", tmp_path / "x.glb", [node])
    with pytest.raises(InputError, match=needle) as exc:
        load_bake(tmp_path / "x.glb")
    assert "x.glb" in str(exc.value) and "\n" not in str(exc.value)


def test_node_cycle_refused(tmp_path):
    save_bake(tmp_path / "b.glb", _bake())
    _with_nodes(tmp_path / "b.glb", tmp_path / "c.glb", [{"children": [1]}, {"children": [0], "mesh": 0}])
    with pytest.raises(InputError, match="cycle|parent"):
        load_bake(tmp_path / "c.glb")


def _uppercase(src, dst):
    """``src`` rewritten the way prtkit wrote bakes before: uppercase custom attribute names."""
    doc, rest = _glb_json(src)
    prim = doc["meshes"][0]["primitives"][0]
    prim["attributes"] = {(k.upper() if k.startswith("_") else k): v for k, v in prim["attributes"].items()}
    info = doc["meshes"][0]["extras"]["prtkit"]
    info["sets"] = {k: [a.upper() for a in v] for k, v in info.get("sets", {}).items()}
    comp = info.get("compression")
    if comp:
        comp["cluster_attribute"] = comp["cluster_attribute"].upper()
        comp["weight_attributes"] = [a.upper() for a in comp.get("weight_attributes", [])]
    _write_glb(dst, doc, rest)


def test_lowercase_names_written_and_listed(tmp_path):
    b = _bake()
    b.sets["interreflected"] = b.transfer * 2
    save_bake(tmp_path / "b.glb", b)
    doc, _ = _glb_json(tmp_path / "b.glb")
    attrs = set(doc["meshes"][0]["primitives"][0]["attributes"])
    sets = doc["meshes"][0]["extras"]["prtkit"]["sets"]
    assert sets["shadowed"][0] == "_prt0" and sets["interreflected"][0] == "_prt_interreflected_0"
    listed = {a for v in sets.values() for a in v}
    assert listed <= attrs and all(a == a.lower() for a in listed)


def test_old_uppercase_file_loads(tmp_path):
    b = _bake()
    b.sets["interreflected"] = b.transfer * 2
    save_bake(tmp_path / "b.glb", b)
    _uppercase(tmp_path / "b.glb", tmp_path / "old.glb")
    doc, _ = _glb_json(tmp_path / "old.glb")
    assert "_PRT0" in doc["meshes"][0]["primitives"][0]["attributes"]
    r = load_bake(tmp_path / "old.glb")
    assert np.array_equal(r.transfer, b.transfer) and np.array_equal(r.sets["interreflected"], b.transfer * 2)


def _compressed(bits=8):
    from prtkit.kinds.sh.compressed import compress_bake

    return compress_bake(_bake(), clusters=3, pca=5, bits=bits, seed=0)


@pytest.mark.parametrize("bits", [8, 16, 32])
def test_old_uppercase_compressed_loads(tmp_path, bits):
    c = _compressed(bits)
    save_bake(tmp_path / "c.glb", c)
    _uppercase(tmp_path / "c.glb", tmp_path / "old.glb")
    r = load_bake(tmp_path / "old.glb")
    assert np.array_equal(r.compressed.labels, c.compressed.labels)
    assert np.array_equal(r.compressed.weights, c.compressed.weights)
    assert np.array_equal(r.transfer, c.transfer)


@pytest.mark.parametrize("bits", [8, 16])
def test_compressed_tables_in_extras_and_float_weights(tmp_path, bits):
    """Default layout: weights FLOAT (the stored integers), every custom attribute a FLOAT VEC4."""
    c = _compressed(bits)
    save_bake(tmp_path / "c.glb", c)
    doc, _ = _glb_json(tmp_path / "c.glb")
    comp = doc["meshes"][0]["extras"]["prtkit"]["compression"]
    assert isinstance(comp["means"], dict) and "base64" in comp["means"]
    prim = doc["meshes"][0]["primitives"][0]
    used = set(prim["attributes"].values()) | {prim["indices"]}
    assert used == set(range(len(doc["accessors"])))  # no accessor that nothing references
    custom = {k: doc["accessors"][i] for k, i in prim["attributes"].items() if k.startswith("_")}
    assert set(custom) == {"_prtcluster", "_prtw0", "_prtw1"}
    for acc in custom.values():  # one kind for all: Blender 5.0's importer mixes up custom attributes of two sizes
        assert acc["type"] == "VEC4" and acc["componentType"] == 5126 and not acc.get("normalized", False)
    r = load_bake(tmp_path / "c.glb")
    assert np.array_equal(r.compressed.labels, c.compressed.labels)
    assert np.array_equal(r.compressed.weights, c.compressed.weights)
    assert np.array_equal(r.compressed.bases, c.compressed.bases)


@pytest.mark.parametrize(("bits", "ctype"), [(8, 5120), (16, 5122)])
def test_normalized_weights_opt_in(tmp_path, bits, ctype):
    from prtkit.kinds.sh.glb import save_glb

    c = _compressed(bits)
    save_glb(tmp_path / "c.glb", c, cpca_weights="normalized")
    doc, _ = _glb_json(tmp_path / "c.glb")
    w0 = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["_prtw0"]]
    assert w0["componentType"] == ctype and w0["normalized"] is True
    assert (tmp_path / "c.glb").stat().st_size < _size_float(tmp_path, c)
    r = load_bake(tmp_path / "c.glb")
    assert np.array_equal(r.compressed.weights, c.compressed.weights)
    assert np.array_equal(r.transfer, c.transfer)


def _size_float(tmp_path, c) -> int:
    save_bake(tmp_path / "f.glb", c)
    return (tmp_path / "f.glb").stat().st_size


def test_non_integer_float_weights_refused(tmp_path):
    import struct

    c = _compressed(8)
    save_bake(tmp_path / "c.glb", c)
    doc, rest = _glb_json(tmp_path / "c.glb")
    acc = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["_prtw0"]]
    view = doc["bufferViews"][acc["bufferView"]]
    at = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    blob = bytearray(rest)  # the BIN chunk, after its 8-byte header
    blob[8 + at : 8 + at + 4] = struct.pack("<f", 0.5)
    _write_glb(tmp_path / "s.glb", doc, bytes(blob))
    with pytest.raises(InputError, match="_prtw0 holds values that are not 8-bit integers"):
        load_bake(tmp_path / "s.glb")


def test_compress_glb_weights_flag(tmp_path):
    from hostile import assert_refused, run_prtkit

    save_bake(tmp_path / "b.npz", _bake())
    out = tmp_path / "c.npz"
    r = run_prtkit(["compress", tmp_path / "b.npz", "-o", out, "--glb-weights", "normalized", "--quiet"])
    assert_refused(r, tmp_path, [out], "--glb-weights normalized applies to .glb output only")


def test_stripped_weights_name_the_tool(tmp_path):
    save_bake(tmp_path / "c.glb", _compressed(8))
    doc, rest = _glb_json(tmp_path / "c.glb")
    del doc["meshes"][0]["primitives"][0]["attributes"]["_prtw0"]
    _write_glb(tmp_path / "s.glb", doc, rest)
    with pytest.raises(InputError, match="_prtw0.*Blender"):
        load_bake(tmp_path / "s.glb")


def test_khronos_validator(tmp_path):
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    viewer = Path(__file__).resolve().parent.parent / "viewer"
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed")
    if not (viewer / "node_modules" / "gltf-validator").is_dir():
        pytest.skip("viewer/node_modules/gltf-validator is missing (cd viewer && npm ci)")
    import trimesh

    mesh = tmp_path / "ico.ply"
    trimesh.creation.icosphere(subdivisions=1).export(mesh)
    common = ["--rays", "16", "--seed", "0", "--threads", "1", "--quiet"]
    run = [sys.executable, "-m", "prtkit"]
    subprocess.run([*run, "bake", str(mesh), "-o", str(tmp_path / "dense.glb"), *common], check=True)
    subprocess.run([*run, "bake", str(mesh), "-o", str(tmp_path / "dense.npz"), *common], check=True)
    glossy = ["--material", "glossy", "--mode", "shadowed", "--channels", "3", "--order", "3", "--lobe", "blinn:24"]
    subprocess.run([*run, "bake", str(mesh), "-o", str(tmp_path / "glossy.glb"), *glossy, *common], check=True)
    comp = ["--clusters", "4", "--pca", "3", "--bits", "8", "--seed", "0", "--quiet"]
    subprocess.run([*run, "compress", str(tmp_path / "dense.npz"), "-o", str(tmp_path / "comp.glb"), *comp], check=True)
    norm = [*comp, "--glb-weights", "normalized"]
    subprocess.run([*run, "compress", str(tmp_path / "dense.npz"), "-o", str(tmp_path / "norm.glb"), *norm], check=True)
    report = validate(tmp_path / f for f in ("dense.glb", "glossy.glb", "comp.glb", "norm.glb"))
    for f, r in report.items():
        assert r["errors"] == 0 and "UNUSED_OBJECT" not in r["codes"], (f, r)


# --- Bakes through glTF-Transform (npm @gltf-transform/cli): prune, dedup, weld -------------------------------------

GLTF_TRANSFORM = "viewer/node_modules/@gltf-transform/cli/bin/cli.js"


def _gltf_transform():
    import shutil
    from pathlib import Path

    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed")
    cli = Path(__file__).resolve().parent.parent / GLTF_TRANSFORM
    if not cli.is_file():
        pytest.skip(f"{GLTF_TRANSFORM} is missing (cd viewer && npm ci)")
    return node, cli


def _unwelded(order=3, glossy=False):
    """A diffuse (with an extra set) or glossy bake on an icosphere whose faces share no vertex.

    Every corner is its own vertex, with the position, normal and transfer of the welded one, so ``weld`` has work
    to do (242 corners -> 42 vertices) and the result must relight identically per position.
    """
    from prtkit.transfer import GlossyMaterial

    m = icosphere(1)
    rng = np.random.default_rng(3)
    d = order * order
    shape = (m.n_vertices, 3, d, d) if glossy else (m.n_vertices, 3, d)
    t = rng.normal(size=shape).astype(np.float32)
    idx = m.faces.reshape(-1)
    faces = np.arange(idx.size, dtype=m.faces.dtype).reshape(-1, 3)
    sets = {"shadowed": t[idx]}
    meta = {"rays": 8}
    if glossy:
        meta["material"] = GlossyMaterial(lobe="blinn", exponent=24.0).to_meta()
    else:
        sets["interreflected"] = (t * 0.5 + 0.25)[idx]
    return Bake(m.positions[idx], m.normals[idx], faces, t[idx], order, "shadowed", sets, meta)


def _tool_bake(kind):
    from prtkit.kinds.sh.compressed import compress_bake

    if kind == "dense":
        return _unwelded()
    if kind == "glossy":
        return _unwelded(glossy=True)
    return compress_bake(_unwelded(), clusters=3, pca=5, bits=int(kind[4:].rstrip("n")), seed=0)


def _by_position(positions, values):
    """{rounded position: value}, asserting that vertices at one position carry one value."""
    out = {}
    for p, v in zip(np.round(np.asarray(positions, np.float64), 5), values, strict=True):
        key = tuple(p)
        if key in out:
            assert np.array_equal(out[key], v), key
        out[key] = v
    return out


def _same_per_position(a_pos, a_val, b_pos, b_val, atol=0.0):
    a, b = _by_position(a_pos, a_val), _by_position(b_pos, b_val)
    assert a.keys() == b.keys()
    for k in a:
        assert np.allclose(a[k], b[k], atol=atol, rtol=0), k


@pytest.mark.parametrize("tool", ["prune", "dedup", "weld"])
@pytest.mark.parametrize("kind", ["dense", "glossy", "cpca8", "cpca32", "cpca8n"])  # n: --glb-weights normalized
def test_bake_survives_gltf_transform(tmp_path, kind, tool):
    import subprocess

    from prtkit.kinds.sh.relight import relight_bake, relight_glossy_bake

    node, cli = _gltf_transform()
    b = _tool_bake(kind)
    src, dst = tmp_path / "in.glb", tmp_path / f"{tool}.glb"
    if kind.endswith("n"):
        from prtkit.kinds.sh.glb import save_glb

        save_glb(src, b, cpca_weights="normalized")
    else:
        save_bake(src, b)
    res = subprocess.run([node, str(cli), tool, str(src), str(dst)], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    a, r = load_bake(src), load_bake(dst)
    if tool == "weld":
        assert r.n_vertices == 42 < a.n_vertices  # the duplicated corners were merged
    else:
        assert r.n_vertices == a.n_vertices
    # Same geometry: positions as a set, each triangle (as positions) kept.
    key = lambda p: tuple(np.round(p, 5))  # noqa: E731
    assert {key(p) for p in a.positions} == {key(p) for p in r.positions}
    tris = lambda x: sorted(tuple(sorted(key(x.positions[i]) for i in f)) for f in x.faces)  # noqa: E731
    assert tris(a) == tris(r)
    _same_per_position(a.positions, a.normals, r.positions, r.normals, atol=1e-6)
    # Same transfer per position, and every set kept.
    assert r.mode == a.mode and set(r.sets) == set(a.sets) and r.order == a.order
    for name in a.sets:
        _same_per_position(a.positions, a.transfer_set(name), r.positions, r.transfer_set(name))
    if kind.startswith("cpca"):
        assert r.compressed is not None
        assert np.array_equal(r.compressed.means, a.compressed.means)
        assert np.array_equal(r.compressed.bases, a.compressed.bases)
        assert r.compressed.bits == a.compressed.bits == int(kind[4:].rstrip("n"))
        for s in ("weight_scale", "mean_scale", "basis_scale"):
            x, y = getattr(a.compressed, s), getattr(r.compressed, s)
            assert (x is None and y is None) or np.array_equal(x, y), s
        _same_per_position(a.positions, a.compressed.labels, r.positions, r.compressed.labels)
        _same_per_position(a.positions, a.compressed.weights, r.positions, r.compressed.weights)
    # Same relighting under a random SH light; the input's against a plain dot product of its dense transfer.
    light = np.random.default_rng(4).normal(size=(9, 3))
    if kind == "glossy":
        eye = np.array([0.3, 2.0, 4.0])
        want, got = relight_glossy_bake(a, light, eye), relight_glossy_bake(r, light, eye)
    else:
        want, got = relight_bake(a, light), relight_bake(r, light)
        assert np.allclose(want, np.einsum("vcd,dc->vc", b.transfer.astype(np.float64), light), atol=1e-4)
    _same_per_position(a.positions, want, r.positions, got, atol=1e-5)
