"""Hostile glTF input (issue 13): no file outside the glTF's folder is read, no memory bombs, one line per error.

Every file here is built in the test from the glTF 2.0 specification's JSON
layout (no pygltflib on the writing side), so the reader is checked against
an independent encoding.  A refusal is checked with the shared contract of
``tests/hostile.py`` (exit != 0, one ``prtkit: error:`` line, no output, no
temporary file).
"""

from __future__ import annotations

import base64
import json
import os
import struct
from pathlib import Path

import numpy as np
import pytest

from hostile import TETRA, TETRA_FACES, Result, assert_refused, json_edit, run_prtkit, tetra_doc
from prtkit.cli import main
from prtkit.errors import InputError
from prtkit.geometry import load_mesh
from prtkit.kinds.registry import load_bake

# A triangle's 9 float32 coordinates: a vulnerable reader would bake this "secret" successfully.
TRIANGLE = np.array([[0, 0, 0], [1, 0, 0], [0, 0, -1]], np.float32)
SECRET = TRIANGLE.tobytes() + b"TOPSECRET-password=hunter2-" * 3


def gltf_json(buffer: dict, *, count: int = 3, extra: dict | None = None) -> dict:
    """A non-indexed one-triangle glTF whose POSITION reads the first 36 bytes of ``buffer``."""
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "mode": 4}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": count, "type": "VEC3"}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}],
        "buffers": [buffer],
    }
    doc.update(extra or {})
    return doc


def write_gltf(path: Path, doc: dict) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc))
    return path


def write_glb(path: Path, doc: dict, blob: bytes) -> Path:
    """A .glb (spec 4.4): 12-byte header, JSON chunk padded with spaces, BIN chunk padded with zeros."""
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    blob += b"\0" * (-len(blob) % 4)
    body = struct.pack("<I4s", len(js), b"JSON") + js + struct.pack("<I4s", len(blob), b"BIN\0") + blob
    path.write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body)
    return path


def cli(args, capsys) -> Result:
    """``prtkit ARGS`` in-process (fast), as a :class:`hostile.Result`."""
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return Result(rc, out, err)


def assert_no_secret(folder: Path, stderr: str) -> None:
    """No byte sequence of SECRET in any file under ``folder`` (but SECRET itself), nor in ``stderr``."""
    needles = [TRIANGLE.tobytes(), b"TOPSECRET", TRIANGLE.astype(np.float64).tobytes()]
    for f in folder.rglob("*"):
        if f.is_file() and not f.is_symlink() and f.name != "secret.bin":
            data = f.read_bytes()
            assert not any(n in data for n in needles), f"secret bytes in {f}"
    assert "TOPSECRET" not in stderr and "hunter2" not in stderr


# --- 1. local file disclosure ------------------------------------------------


@pytest.fixture
def scene(tmp_path):
    """tmp_path/secret.bin (outside) and the folder tmp_path/scene/ the glTF lives in."""
    (tmp_path / "secret.bin").write_bytes(SECRET)
    (tmp_path / "scene").mkdir()
    return tmp_path / "scene"


def _escape_cases(scene: Path) -> dict[str, str]:
    """name -> buffer uri that must be refused (setting up links and FIFOs in ``scene``)."""
    secret = scene.parent / "secret.bin"
    os.symlink(secret, scene / "link.bin")
    os.symlink(scene.parent, scene / "up")
    os.symlink("/dev/zero", scene / "zero.bin")
    os.mkfifo(scene / "fifo.bin")
    return {
        "dotdot": "../secret.bin",
        "dotdot-inside-first": "sub/../../secret.bin",
        "percent-encoded-dotdot": "%2E%2E/secret.bin",
        "percent-encoded-slash": "..%2Fsecret.bin",
        "absolute": str(secret),
        "percent-absolute": "%2F" + str(secret).lstrip("/").replace("/", "%2F"),
        "file-scheme": "file://" + str(secret),
        "proc": "/proc/self/environ",
        "proc-relative": "../" * 40 + "proc/self/environ",
        "symlink-out": "link.bin",
        "symlinked-folder-out": "up/secret.bin",
        "device-via-symlink": "zero.bin",
        "device": "/dev/zero",
        "fifo": "fifo.bin",
    }


@pytest.mark.parametrize("suffix", [".npz", ".glb"])
def test_buffer_uri_outside_the_folder_is_refused(scene, suffix, capsys):
    """Every escape is one line naming the glTF; no secret byte reaches the bake (.npz or .glb) or stderr."""
    for name, uri in _escape_cases(scene).items():
        doc = gltf_json({"uri": uri, "byteLength": len(SECRET)})
        src = write_gltf(scene / f"{name}.gltf", doc)
        out = scene / f"{name}{suffix}"
        result = cli(["bake", src, "-o", out, "--rays", "8", "--order", "2", "--quiet"], capsys)
        line = assert_refused(result, scene, [out])
        assert f"{name}.gltf" in line, line
        assert_no_secret(scene.parent, result.stderr)


def test_image_uri_outside_the_folder_is_refused(scene, capsys):
    """prtkit reads no textures, but an image URI is held to the buffer rule (no silent acceptance)."""
    blob = TRIANGLE.tobytes()
    uri = "data:application/octet-stream;base64," + base64.b64encode(blob).decode()
    for i, image_uri in enumerate(["../secret.bin", "/etc/passwd", "%2E%2E/secret.bin"]):
        doc = gltf_json({"uri": uri, "byteLength": 36}, extra={"images": [{"uri": image_uri}]})
        src = write_gltf(scene / f"img{i}.gltf", doc)
        result = cli(["bake", src, "-o", scene / "o.glb", "--rays", "8", "--order", "2", "--quiet"], capsys)
        assert_refused(result, scene, [scene / "o.glb"], "image 0")


def test_subprocess_refusal_leaks_nothing(scene):
    """The same through the real CLI process under the memory limit: exit 2, one line, nothing written."""
    src = write_gltf(scene / "s.gltf", gltf_json({"uri": "../secret.bin", "byteLength": len(SECRET)}))
    result = run_prtkit(["bake", src, "-o", scene / "o.glb", "--rays", "8", "--order", "2", "--quiet"])
    assert result.returncode == 2
    assert_refused(result, scene, [scene / "o.glb"], "outside the glTF's folder")
    assert_no_secret(scene.parent, result.stderr)


def test_files_inside_the_folder_are_read(scene):
    """Relative URIs inside the folder still work: a subfolder, a percent-encoded name, an inside symlink."""
    (scene / "bin").mkdir()
    (scene / "bin" / "my buf.bin").write_bytes(TRIANGLE.tobytes())
    os.symlink("bin/my buf.bin", scene / "alias.bin")
    for uri in ["bin/my%20buf.bin", "bin/../bin/my buf.bin", "alias.bin"]:
        m = load_mesh(write_gltf(scene / "ok.gltf", gltf_json({"uri": uri, "byteLength": 36})))
        np.testing.assert_array_equal(m.positions, TRIANGLE)


@pytest.mark.parametrize(
    "uri, message",
    [
        ("data:application/octet-stream;base64", "without a comma"),
        ("data:application/octet-stream,AAAA", "not base64"),
        ("data:application/octet-stream;base64,@@@@", "invalid base64"),
    ],
)
def test_malformed_data_uri(tmp_path, uri, message):
    src = write_gltf(tmp_path / "d.gltf", gltf_json({"uri": uri, "byteLength": 36}))
    with pytest.raises(InputError, match=message):
        load_mesh(src)


# --- 2. memory bombs -----------------------------------------------------------


def test_accessor_without_buffer_view_claiming_1e9_is_refused(tmp_path):
    """count 10^9 with no bufferView (zeros, spec 3.6.2.4) asked for 24 GB; now refused under a 3 GiB cap."""
    doc = gltf_json({"byteLength": 36})
    doc["accessors"][0] = {"componentType": 5126, "count": 10**9, "type": "VEC3"}
    src = write_glb(tmp_path / "bomb.glb", doc, TRIANGLE.tobytes())
    result = run_prtkit(["bake", src, "-o", tmp_path / "o.npz", "--rays", "8", "--order", "2", "--quiet"])
    assert_refused(result, tmp_path, [tmp_path / "o.npz"], "over the limit")
    assert "bomb.glb" in result.stderr


def test_vertex_count_limit_is_configurable(tmp_path, monkeypatch):
    """mesh_elements is checked on the accessor's claim; raising it lets the same file through."""
    src = write_glb(tmp_path / "t.glb", gltf_json({"byteLength": 36}), TRIANGLE.tobytes())
    monkeypatch.setenv("PRTKIT_MAX_MESH_ELEMENTS", "2")
    with pytest.raises(InputError, match="PRTKIT_MAX_MESH_ELEMENTS"):
        load_mesh(src)
    monkeypatch.setenv("PRTKIT_MAX_MESH_ELEMENTS", "3")
    assert load_mesh(src).n_vertices == 3


def test_shared_children_cannot_multiply_the_mesh(tmp_path):
    """Node i has children [i+1, i+1]: 2^40 instances from 40 nodes.  Nodes must form trees (spec 3.5.3)."""
    doc = gltf_json({"byteLength": 36})
    doc["nodes"] = [{"children": [i + 1, i + 1]} for i in range(40)] + [{"mesh": 0}]
    src = write_glb(tmp_path / "dag.glb", doc, TRIANGLE.tobytes())
    with pytest.raises(InputError, match="reached twice"):
        load_mesh(src)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d["accessors"][0].update(count=4), "past the end of its bufferView"),
        (lambda d: d["accessors"][0].update(byteOffset=4), "past the end of its bufferView"),
        (lambda d: d["bufferViews"][0].update(byteStride=4), "smaller than one element"),
        (lambda d: d["bufferViews"][0].update(byteLength=10**6), "past the end of its buffer"),
        (lambda d: d["bufferViews"][0].update(byteOffset=-4), "non-negative"),
        (lambda d: d["buffers"][0].update(byteLength=10**12), "over the limit"),
    ],
)
def test_claims_against_bytes_present(tmp_path, edit, message):
    doc = gltf_json({"byteLength": 36})
    edit(doc)
    with pytest.raises(InputError, match=message):
        load_mesh(write_glb(tmp_path / "c.glb", doc, TRIANGLE.tobytes()))


# --- 3. one line instead of a traceback ----------------------------------------


_set = json_edit


BROKEN = {
    "node mesh out of range": (_set("nodes.0.mesh", 5), "mesh 5 does not exist"),
    "node mesh -1": (_set("nodes.0.mesh", -1), "mesh -1 does not exist"),
    "POSITION accessor out of range": (_set("meshes.0.primitives.0.attributes.POSITION", 7), "accessor 7"),
    "indices accessor out of range": (_set("meshes.0.primitives.0.indices", 9), "accessor 9"),
    "bufferView out of range": (_set("accessors.0.bufferView", 3), "bufferView 3"),
    "buffer out of range": (_set("bufferViews.0.buffer", 2), "buffer 2"),
    "scene node out of range": (_set("scenes.0.nodes", [4]), "node 4 does not exist"),
    "scene node -1": (_set("scenes.0.nodes", [-1]), "node -1 does not exist"),
    "scene out of range": (_set("scene", 3), "scene 3 does not exist"),
    "material out of range": (_set("meshes.0.primitives.0.material", 2), "material 2 does not exist"),
    "unknown componentType": (_set("accessors.0.componentType", 9999), "unknown componentType 9999"),
    "unknown type": (_set("accessors.0.type", "MAT7"), "unknown or unsupported type 'MAT7'"),
    "count is a string": (_set("accessors.0.count", "many"), "cannot read glTF"),
    "count is negative": (_set("accessors.0.count", -3), "count must be a non-negative integer"),
    "POSITION is SCALAR": (_set("accessors.0.type", "SCALAR"), "POSITION (accessor 0) must be VEC3"),
    "float indices": (lambda d: d["accessors"][1].update(componentType=5126, count=6), "must be unsigned integer"),
    "empty primitives": (_set("meshes.0.primitives", []), "mesh 0 has no primitives"),
    "draco without bufferView": (
        _set("meshes.0.primitives.0.extensions", {"KHR_draco_mesh_compression": {"attributes": {}}}),
        "no bufferView",
    ),
    "cyclic nodes": (_set("nodes", [{"children": [1]}, {"mesh": 0, "children": [0]}]), "reached twice"),
    "self child": (_set("nodes", [{"mesh": 0, "children": [0]}]), "reached twice"),
    "NaN transform": (_set("nodes.0.scale", [1, "nan", 1]), None),
    "children not a list": (_set("nodes.0.children", 3), None),
}


@pytest.mark.parametrize("name", list(BROKEN))
def test_broken_gltf_is_one_line(tmp_path, name, capsys):
    edit, message = BROKEN[name]
    doc, blob = tetra_doc()
    edit(doc)
    src = write_glb(tmp_path / "broken.glb", doc, blob)
    out = tmp_path / "o.npz"
    result = cli(["bake", src, "-o", out, "--rays", "8", "--order", "2", "--quiet"], capsys)
    line = assert_refused(result, tmp_path, [out], message)
    assert "broken.glb" in line


def test_the_tetrahedron_itself_loads(tmp_path):
    """The base of the edits above is valid (so each refusal is the edit's doing)."""
    m = load_mesh(write_glb(tmp_path / "t.glb", *tetra_doc()), crease_angle=180)  # its own 4 vertices
    np.testing.assert_array_equal(m.positions, TETRA)
    np.testing.assert_array_equal(m.faces, TETRA_FACES)


# --- 4. values -------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".obj", ".ply"])
def test_coordinates_overflowing_float32_are_refused(tmp_path, suffix, capsys):
    """±1e308 is a finite float64 but Inf as the bake's float32: refused, naming the file (was exit 0)."""
    src = tmp_path / f"huge{suffix}"
    verts = ["0 0 0", "1e308 0 0", "0 -1e308 0"]
    if suffix == ".obj":
        src.write_text("".join(f"v {v}\n" for v in verts) + "f 1 2 3\n")
    else:
        head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float64 x\nproperty float64 y\nproperty float64 z\n"
        src.write_text(head + "element face 1\nproperty list uchar int vertex_indices\nend_header\n")
        src.write_text(src.read_text() + "".join(f"{v}\n" for v in verts) + "3 0 1 2\n")
    out = tmp_path / "o.npz"
    result = cli(["bake", src, "-o", out, "--rays", "8", "--order", "2", "--quiet"], capsys)
    line = assert_refused(result, tmp_path, [out], "float32")
    assert f"huge{suffix}" in line


def test_node_scale_overflowing_float32_is_refused(tmp_path):
    doc, blob = tetra_doc()
    doc["nodes"][0]["scale"] = [1e39, 1, 1]
    with pytest.raises(InputError, match="float32"):
        load_mesh(write_glb(tmp_path / "s.glb", doc, blob))


@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_non_finite_gltf_data_is_refused(tmp_path, value):
    """NaN/Inf in POSITION bytes, and NaN vertex colours (np.clip keeps NaN: it reached the bake)."""
    doc, blob = tetra_doc()
    bad = TETRA.copy()
    bad[2, 1] = value
    with pytest.raises(InputError, match="vertex 2 has a NaN or Inf position"):
        load_mesh(write_glb(tmp_path / "p.glb", doc, bad.tobytes() + blob[48:]))
    colours = np.full((4, 3), 0.5, np.float32)
    colours[1, 0] = value
    doc["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = 2
    doc["accessors"].append({"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC3"})
    doc["bufferViews"].append({"buffer": 0, "byteOffset": 72, "byteLength": 48})
    doc["buffers"][0]["byteLength"] = 120
    src = write_glb(tmp_path / "c.glb", doc, blob + colours.tobytes())
    if np.isnan(value):
        with pytest.raises(InputError, match="colours contain NaN"):
            load_mesh(src)


# --- bake .glb files (kinds/sh/glb.py) -------------------------------------------------


def read_glb(path: Path) -> tuple[dict, bytes]:
    """(JSON, BIN chunk) of a .glb, parsed with struct (spec 4.4)."""
    data = path.read_bytes()
    n = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20 : 20 + n])
    m = struct.unpack_from("<I", data, 20 + n)[0]
    return doc, data[28 + n : 28 + n + m]


@pytest.fixture(scope="module")
def bake_glb(tmp_path_factory) -> Path:
    """A small valid dense bake (.glb) of the tetrahedron, baked once for the module."""
    folder = tmp_path_factory.mktemp("bake")
    src = write_glb(folder / "tetra.glb", *tetra_doc())
    out = folder / "tetra_bake.glb"
    argv = ["bake", str(src), "-o", str(out), "--rays", "8", "--order", "2", "--quiet", "--store-all"]
    assert main([*argv, "--crease-angle", "180"]) == 0  # the tetrahedron's own 4 vertices (no hard-edge split)
    return out


def _prtkit_extras(doc: dict) -> dict:
    return doc["meshes"][0]["extras"]["prtkit"]


BROKEN_BAKE = {
    "sets as a list": (lambda d: _prtkit_extras(d).update(sets=["_PRT0"]), "extras.prtkit.sets"),
    "meta as a list": (lambda d: _prtkit_extras(d).update(meta=[1, 2]), "extras.prtkit.meta must be an object"),
    "order as a string": (lambda d: _prtkit_extras(d).update(order="four"), "extras.prtkit is incomplete"),
    "order huge": (lambda d: _prtkit_extras(d).update(order=10**12), "order 1000000000000"),
    "order infinite": (lambda d: _prtkit_extras(d).update(order=float("inf")), "extras.prtkit is incomplete"),
    "channels 7": (lambda d: _prtkit_extras(d).update(channels=7), "channels 7"),
    "empty primitives": (lambda d: d["meshes"][0].update(primitives=[]), "no primitives"),
    "attribute missing": (
        lambda d: _prtkit_extras(d).update(sets={_prtkit_extras(d)["mode"]: ["_NOPE"]}),
        "attribute _NOPE",
    ),
    "POSITION accessor -1": (lambda d: d["meshes"][0]["primitives"][0]["attributes"].update(POSITION=-1), "-1"),
}


@pytest.mark.parametrize("name", list(BROKEN_BAKE))
def test_broken_bake_glb_is_refused(bake_glb, tmp_path, name):
    edit, message = BROKEN_BAKE[name]
    doc, blob = read_glb(bake_glb)
    edit(doc)
    src = write_glb(tmp_path / "broken_bake.glb", doc, blob)
    with pytest.raises(InputError, match=message) as info:
        load_bake(src)
    assert "broken_bake.glb" in str(info.value)


def test_bake_glb_with_nan_position_is_refused(bake_glb, tmp_path):
    """A NaN position in a .glb bake is refused by the reader, naming the file."""
    doc, blob = read_glb(bake_glb)
    position = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]]
    view = doc["bufferViews"][position["bufferView"]]
    blob = bytearray(blob)
    blob[view.get("byteOffset", 0) : view.get("byteOffset", 0) + 4] = np.float32(np.nan).tobytes()
    with pytest.raises(InputError, match="NaN or Inf"):
        load_bake(write_glb(tmp_path / "nan.glb", doc, bytes(blob)))
    assert load_bake(bake_glb).positions.shape == (4, 3)


# --- 5. property-based --------------------------------------------------------------

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from prtkit.io.gltf import read_accessor  # noqa: E402

# componentType -> (struct code, bytes); glTF 2.0 section 3.6.2.2
STRUCT = {5120: ("b", 1), 5121: ("B", 1), 5122: ("h", 2), 5123: ("H", 2), 5125: ("I", 4), 5126: ("f", 4)}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def reference_decode(blob, view_off, acc_off, stride, count, ctype, kind, normalized):
    """Element by element with struct, as section 3.6.2.4 and 3.11 describe (no numpy views)."""
    code, size = STRUCT[ctype]
    n = WIDTH[kind]
    stride = stride or size * n
    rows = []
    for i in range(count):
        at = view_off + acc_off + i * stride
        vals = list(struct.unpack_from("<" + code * n, blob, at))
        if normalized and code != "f":
            bits = 8 * size
            vals = [max(v / (2 ** (bits - 1) - 1), -1.0) if code.islower() else v / (2**bits - 1) for v in vals]
        rows.append(vals)
    return rows


@st.composite
def accessor_layouts(draw):
    ctype = draw(st.sampled_from(sorted(STRUCT)))
    kind = draw(st.sampled_from(sorted(WIDTH)))
    size = STRUCT[ctype][1]
    item = size * WIDTH[kind]
    count = draw(st.integers(0, 12))
    # Offsets and strides are multiples of the component size (spec 3.6.2.4); stride 4..252 and >= an element.
    stride = draw(st.one_of(st.none(), st.integers(-(-item // size), 252 // size).map(lambda k: k * size)))
    if stride is not None and stride < max(4, item):
        stride = None
    acc_off = size * draw(st.integers(0, 8))
    view_off = 4 * draw(st.integers(0, 4))
    span = acc_off + ((stride or item) * (count - 1) + item if count else 0)
    tail = draw(st.integers(0, 8))
    blob = draw(st.binary(min_size=view_off + span + tail, max_size=view_off + span + tail))
    normalized = draw(st.booleans()) and ctype not in (5125, 5126)
    return blob, view_off, acc_off, stride, count, ctype, kind, normalized, span + tail


@settings(max_examples=60, deadline=None)
@given(accessor_layouts())
def test_read_accessor_matches_a_struct_decoding(layout):
    import pygltflib as g

    blob, view_off, acc_off, stride, count, ctype, kind, normalized, view_len = layout
    gltf = g.GLTF2(
        buffers=[g.Buffer(byteLength=len(blob))],
        bufferViews=[g.BufferView(buffer=0, byteOffset=view_off, byteLength=view_len, byteStride=stride)],
        accessors=[
            g.Accessor(
                bufferView=0, byteOffset=acc_off, componentType=ctype, count=count, type=kind, normalized=normalized
            )
        ],
    )
    gltf.set_binary_blob(blob)
    got = read_accessor(gltf, Path("x.glb"), 0, {})
    want = np.array(reference_decode(blob, view_off, acc_off, stride, count, ctype, kind, normalized), float)
    want = want.reshape(count, WIDTH[kind])
    if kind == "SCALAR":
        want = want[:, 0]
    assert got.shape == want.shape
    np.testing.assert_array_equal(np.asarray(got, float), want)
    # One byte too few in the view is refused, never read past it.
    if count:
        gltf.bufferViews[0].byteLength = (
            acc_off + (stride or WIDTH[kind] * STRUCT[ctype][1]) * (count - 1) + (WIDTH[kind] * STRUCT[ctype][1] - 1)
        )
        with pytest.raises(InputError, match="past the end"):
            read_accessor(gltf, Path("x.glb"), 0, {})


JUNK = [-1, 0, 1, 3, 2**31, 10**9, 2**64, 1.5, float("nan"), "x", "", None, True, [], [0], {}, {"a": 1}]


def _paths(obj, prefix=()):
    """Every (path) into a JSON document: dict keys and list positions."""
    yield prefix
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, list) else ()
    for k, v in items:
        yield from _paths(v, prefix + (k,))


def _put(doc, path, value):
    obj = doc
    for k in path[:-1]:
        obj = obj[k]
    obj[path[-1]] = value


@st.composite
def corruptions(draw, source):
    doc, blob = read_glb(source)
    how = draw(st.sampled_from(["json", "json", "flip", "truncate"]))
    if how == "json":
        for _ in range(draw(st.integers(1, 3))):
            paths = [q for q in _paths(doc) if q]
            _put(doc, draw(st.sampled_from(paths)), draw(st.sampled_from(JUNK)))
        js = json.dumps(doc).encode()  # nan is written as NaN, as a hostile writer might
        js += b" " * (-len(js) % 4)
        blob += b"\0" * (-len(blob) % 4)
        body = struct.pack("<I4s", len(js), b"JSON") + js + struct.pack("<I4s", len(blob), b"BIN\0") + blob
        return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body
    data = bytearray(source.read_bytes())
    if how == "truncate":
        return bytes(data[: draw(st.integers(0, len(data) - 1))])
    for _ in range(draw(st.integers(1, 8))):
        data[draw(st.integers(0, len(data) - 1))] ^= 1 << draw(st.integers(0, 7))
    return bytes(data)


@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


def _only_input_errors(path: Path):
    for load in (load_mesh, load_bake):
        try:
            load(path)
        except InputError as exc:
            assert str(path) in str(exc) and "\n" not in str(exc)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_corrupted_bake_glb_gives_a_result_or_input_error(bake_glb, fuzz_dir, data):
    """Random JSON edits, bit flips and truncations of a valid bake: a valid result or InputError, nothing else."""
    path = fuzz_dir / "corrupt.glb"
    path.write_bytes(data.draw(corruptions(bake_glb)))
    _only_input_errors(path)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_corrupted_mesh_glb_gives_a_result_or_input_error(fuzz_dir, data):
    source = fuzz_dir / "tetra.glb"
    if not source.exists():
        write_glb(source, *tetra_doc())
    path = fuzz_dir / "corrupt_mesh.glb"
    path.write_bytes(data.draw(corruptions(source)))
    _only_input_errors(path)
