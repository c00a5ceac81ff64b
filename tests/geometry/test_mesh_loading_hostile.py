"""Hostile input on the sliced mesh loaders of issue 19: the lazy .glb reader (prtkit.io.glb_lazy), the
sliced accessor reads and the fast PLY reader.

Files are built here from the glTF 2.0 and PLY layouts with struct and json (no pygltflib on the writing
side).  Every refusal is an InputError naming the file; claims are checked before anything sized by them is
allocated (tracemalloc, which numpy reports its allocations to); the lazy reader reads only the file it
parsed, and closes it.
"""

from __future__ import annotations

import base64
import json
import os
import struct
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from hostile import TETRA, assert_refused, json_edit, run_prtkit, tetra_doc
from hostile import TETRA_FACES as FACES
from prtkit.errors import InputError
from prtkit.geometry import load_mesh
from prtkit.geometry.gltf_mesh import gltf_arrays
from prtkit.io.gltf import load_gltf

tetra = tetra_doc


def chunk(kind: bytes, data: bytes, claim: int | None = None) -> bytes:
    return struct.pack("<I4s", len(data) if claim is None else claim, kind) + data


def glb(path: Path, *chunks: bytes, total: int | None = None) -> Path:
    body = b"".join(chunks)
    path.write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + len(body) if total is None else total) + body)
    return path


def json_bytes(doc: dict) -> bytes:
    js = json.dumps(doc).encode()
    return js + b" " * (-len(js) % 4)


def write(path: Path, doc: dict, blob: bytes) -> Path:
    return glb(path, chunk(b"JSON", json_bytes(doc)), chunk(b"BIN\0", blob + b"\0" * (-len(blob) % 4)))


#: Peak of a refusal: imports (pygltflib on first use) and the JSON, far below any claim refused here.
PEAK = 16 << 20


def traced(fn):
    """(what fn() raised or returned, tracemalloc peak in bytes)."""
    tracemalloc.start()
    try:
        try:
            out = fn()
        except InputError as exc:
            out = exc
        return out, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


# --- the JSON chunk's claim ------------------------------------------------------


def test_a_json_chunk_after_another_chunk_is_checked_before_it_is_read(tmp_path):
    """The limit was checked on the first chunk only; a JSON chunk after an unknown one claiming 4 GB was
    read with f.read(claim), which allocates the claim (MemoryError under the harness's cap)."""
    doc, blob = tetra()
    src = glb(tmp_path / "j.glb", chunk(b"XXXX", b"abcd"), chunk(b"JSON", json_bytes(doc), claim=0xFFFFFFF0))
    out, peak = traced(lambda: load_mesh(src))
    assert isinstance(out, InputError) and "PRTKIT_MAX_JSON_BYTES" in str(out) and "j.glb" in str(out)
    assert peak < PEAK
    result = run_prtkit(["bake", src, "-o", tmp_path / "o.npz", "--rays", "8", "--order", "2", "--quiet"])
    assert_refused(result, tmp_path, [tmp_path / "o.npz"], "PRTKIT_MAX_JSON_BYTES")


def test_a_second_json_chunk_is_held_to_the_limit(tmp_path, monkeypatch):
    doc, blob = tetra()
    small = json_bytes({"asset": {"version": "2.0"}})
    src = glb(tmp_path / "two.glb", chunk(b"JSON", small), chunk(b"JSON", json_bytes(doc)), chunk(b"BIN\0", blob))
    assert load_mesh(src).n_faces == 4  # as pygltflib: the last JSON chunk is the document
    monkeypatch.setenv("PRTKIT_MAX_JSON_BYTES", str(len(small)))
    with pytest.raises(InputError, match="over the limit"):
        load_mesh(src)


# --- the file changes between parsing and reading --------------------------------


def _parsed_then(tmp_path, change):
    """Parse the tetrahedron lazily through the symlink ``t.glb``, ``change`` the files, read the arrays."""
    doc, blob = tetra()
    write(tmp_path / "real.glb", doc, blob)
    other = TETRA * 7 + 100  # the same layout, other bytes: a reader of the swapped file would return them
    write(tmp_path / "other.glb", doc, other.astype(np.float32).tobytes() + FACES.tobytes())
    link = tmp_path / "t.glb"
    os.symlink("real.glb", link)
    gltf = load_gltf(link, lazy=True)
    change(tmp_path, link)
    return lambda: gltf_arrays(gltf, link)


def _swap(d, link):
    os.remove(link)
    os.symlink("other.glb", link)


def _rewrite(d, link):
    data = (d / "real.glb").read_bytes()
    (d / "real.glb").write_bytes(data + b"\0" * 4)  # same inode, other size


def _truncate(d, link):
    os.truncate(d / "real.glb", 40)


def _delete(d, link):
    os.remove(d / "real.glb")


def _directory(d, link):
    os.remove(link)
    os.mkdir(link)


@pytest.mark.parametrize("change", [_swap, _rewrite, _truncate, _delete, _directory], ids=lambda f: f.__name__[1:])
def test_a_file_changed_after_parsing_is_refused(tmp_path, change):
    """Each read used to reopen the path: a swapped symlink gave another file's bytes; a deleted file or a
    directory put in its place raised OSError instead of InputError."""
    read = _parsed_then(tmp_path, change)
    with pytest.raises(InputError, match=r"t\.glb: .*(changed|cannot read|not a regular file)"):
        read()


def test_an_unchanged_file_reads_as_written(tmp_path):
    read = _parsed_then(tmp_path, lambda d, link: None)
    pos, faces, *_ = read()
    assert pos.tobytes() == TETRA.astype(np.float64).tobytes() and faces.tolist() == FACES.tolist()


# --- files opened and closed ------------------------------------------------------


def _open_fds() -> set[str]:
    return set(os.listdir("/proc/self/fd"))


def test_only_the_named_file_is_opened_and_always_closed(tmp_path):
    doc, blob = tetra()
    good = write(tmp_path / "good.glb", doc, blob)
    doc["accessors"][1]["count"] = 15  # past its bufferView: refused while reading the lazy BIN chunk
    bad = write(tmp_path / "bad.glb", doc, blob)
    (tmp_path / "secret.bin").write_bytes(b"x" * 96)
    load_mesh(good)  # imports and caches done
    opened: list[str] = []

    def hook(event, args):
        if event == "open" and isinstance(args[0], (str, bytes, os.PathLike)):
            opened.append(os.fsdecode(args[0]))

    sys.addaudithook(hook)  # audit hooks cannot be removed: the list is only read below
    before = _open_fds()
    opened.clear()
    for _ in range(3):
        assert load_mesh(good).n_faces == 4
        with pytest.raises(InputError, match="past the end of its bufferView"):
            load_mesh(bad)
    names = set(opened)
    opened.clear()
    assert _open_fds() == before
    assert {Path(n).name for n in names} <= {"good.glb", "bad.glb"}, names


# --- claims without bytes behind them ---------------------------------------------


def test_an_attribute_count_is_compared_before_its_zeros_are_made(tmp_path):
    """A NORMAL accessor without bufferView claiming 1.7e8 elements (4 GB of zeros, under array_bytes) was
    allocated before its count was compared with POSITION's (a MemoryError traceback under a 3 GiB cap)."""
    doc, blob = tetra()
    doc["accessors"].append({"componentType": 5126, "count": 170_000_000, "type": "VEC3"})
    doc["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = 2
    src = write(tmp_path / "n.glb", doc, blob)
    out, peak = traced(lambda: load_mesh(src))
    assert isinstance(out, InputError) and "NORMAL has 170000000 elements, POSITION has 4" in str(out)
    assert peak < PEAK


@pytest.mark.parametrize("which", ["POSITION", "indices"])
def test_positions_or_indices_without_a_buffer_view_are_refused_before_allocating(tmp_path, which):
    """All zeros (spec 3.6.2.4): only degenerate triangles, from no bytes of the file; 3e6 of them were
    allocated and loaded (1.3e8 would have been 3 GB from a few hundred bytes, within the limits)."""
    doc, blob = tetra()
    n = 3_000_000
    if which == "POSITION":
        doc["accessors"][0] = {"componentType": 5126, "count": n, "type": "VEC3"}
        del doc["meshes"][0]["primitives"][0]["indices"]
    else:
        doc["accessors"][1] = {"componentType": 5125, "count": 3 * n, "type": "SCALAR"}
    src = write(tmp_path / "z.glb", doc, blob)
    out, peak = traced(lambda: load_mesh(src))
    assert isinstance(out, InputError) and "have no bufferView" in str(out) and "z.glb" in str(out)
    assert peak < PEAK


# --- the lazy BIN chunk against the bytes present -------------------------------------


_set = json_edit


CLAIMS = {
    "accessor past the BIN chunk": (_set("accessors.0.count", 7), "past the end of its bufferView"),
    "view past the BIN chunk": (_set("bufferViews.0.byteLength", 10**6), "past the end of its buffer"),
    "view offset 2**40": (_set("bufferViews.1.byteOffset", 2**40), "past the end of its buffer"),
    "negative count": (_set("accessors.0.count", -1), "non-negative"),
    "negative offset": (_set("accessors.0.byteOffset", -12), "non-negative"),
    "negative stride": (_set("bufferViews.0.byteStride", -12), "non-negative"),
    "huge stride": (_set("bufferViews.0.byteStride", 2**62), "past the end of its bufferView"),
    "stride below the element": (_set("bufferViews.0.byteStride", 8), "smaller than one element"),
    "huge count": (_set("accessors.0.count", 2**62), "over the limit"),
    "buffer larger than the chunk": (_set("buffers.0.byteLength", 4096), "truncated"),
    "sparse": (_set("accessors.0.sparse", {"count": 1, "indices": {}, "values": {}}), "sparse"),
    "index 65535": (lambda d: None, None),  # edited in the blob below
    "normalized indices": (_set("accessors.1.normalized", True), "unsigned integer"),
}


@pytest.mark.parametrize("name", list(CLAIMS))
def test_claims_on_the_lazy_bin_chunk(tmp_path, name):
    doc, blob = tetra()
    edit, message = CLAIMS[name]
    edit(doc)
    if name == "index 65535":
        blob = blob[:-2] + struct.pack("<H", 65535)
        message = "face index out of range"
    with pytest.raises(InputError, match=message):
        load_mesh(write(tmp_path / "c.glb", doc, blob))


def test_a_bin_chunk_claiming_more_than_the_file_holds(tmp_path):
    doc, blob = tetra()
    src = glb(tmp_path / "b.glb", chunk(b"JSON", json_bytes(doc)), chunk(b"BIN\0", blob[:40], claim=len(blob)))
    with pytest.raises(InputError, match=r"b\.glb: buffer 0 is truncated \(40 of 72 bytes\)"):
        load_mesh(src)


def test_an_empty_bin_chunk_is_read_as_pygltflib_reads_it(tmp_path):
    """An empty BIN chunk (a FileRegion of length 0, which is falsy) was taken for "no BIN chunk"."""
    doc, blob = tetra()
    uri = "data:application/octet-stream;base64," + base64.b64encode(blob).decode()
    doc["buffers"] = [{"byteLength": 0}, {"byteLength": len(blob), "uri": uri}]
    for view in doc["bufferViews"]:
        view["buffer"] = 1
    doc["bufferViews"].append({"buffer": 0, "byteLength": 0})
    doc["accessors"].append({"bufferView": 2, "componentType": 5126, "count": 0, "type": "VEC3"})
    doc["meshes"][0]["primitives"].append({"attributes": {"POSITION": 2}})  # no vertices, no triangles
    src = glb(tmp_path / "e.glb", chunk(b"JSON", json_bytes(doc)), chunk(b"BIN\0", b""))
    mesh = load_mesh(src, crease_angle=180)  # the file's vertices (a tetrahedron's edges are creases at 40)
    assert mesh.positions.tobytes() == TETRA.astype(np.float64).tobytes()
    assert mesh.faces.tolist() == FACES.tolist()


def test_every_truncation_is_an_input_error(tmp_path):
    doc, blob = tetra()
    whole = write(tmp_path / "w.glb", doc, blob).read_bytes()
    for cut in range(0, len(whole)):
        (tmp_path / "cut.glb").write_bytes(whole[:cut])
        with pytest.raises(InputError, match=r"cut\.glb: "):
            load_mesh(tmp_path / "cut.glb")


def test_normalized_integer_attributes_and_strides(tmp_path):
    """int16 normalized normals interleaved with the positions (stride 20), uint8 normalized VEC4 colours,
    against the spec's formulas (3.11) written here: max(c / 32767, -1), c / 255."""
    rng = np.random.default_rng(3)
    nrm = rng.integers(-32768, 32768, (4, 3), dtype=np.int16)
    nrm[0] = (-32768, 0, 32767)
    rows = b"".join(TETRA[i].tobytes() + nrm[i].tobytes() + b"\0\0" for i in range(4))
    col = rng.integers(0, 256, (4, 4), dtype=np.uint8)
    blob = rows + FACES.tobytes() + col.tobytes()
    doc, _ = tetra()
    doc["bufferViews"] = [
        {"buffer": 0, "byteOffset": 0, "byteLength": 80, "byteStride": 20},
        {"buffer": 0, "byteOffset": 80, "byteLength": 24},
        {"buffer": 0, "byteOffset": 104, "byteLength": 16},
    ]
    doc["accessors"] += [
        {"bufferView": 0, "byteOffset": 12, "componentType": 5122, "count": 4, "type": "VEC3", "normalized": True},
        {"bufferView": 2, "componentType": 5121, "count": 4, "type": "VEC4", "normalized": True},
    ]
    doc["meshes"][0]["primitives"][0]["attributes"].update(NORMAL=2, COLOR_0=3)
    gltf = load_gltf(write(tmp_path / "n.glb", doc, blob), lazy=True)
    pos, faces, normals, albedo, _ = gltf_arrays(gltf, tmp_path / "n.glb")
    assert pos.tobytes() == TETRA.astype(np.float64).tobytes()
    assert normals.tobytes() == np.maximum(nrm / 32767.0, -1.0).tobytes()
    assert albedo.tobytes() == (col[:, :3] / 255.0).tobytes()


# --- the fast PLY reader ------------------------------------------------------------


def _ply(path: Path, fmt: str, nv_claim: int | None = None) -> tuple[Path, np.ndarray, np.ndarray]:
    """A tetrahedron PLY with double positions, float normals and uchar colours, written with struct."""
    rng = np.random.default_rng(11)
    pos = TETRA.astype(np.float64) * np.pi + rng.normal(size=(4, 3)) * 1e-3
    col = rng.integers(0, 256, (4, 3), dtype=np.uint8)
    head = (
        f"ply\nformat {fmt} 1.0\nelement vertex {4 if nv_claim is None else nv_claim}\n"
        "property double x\nproperty double y\nproperty double z\n"
        "property float nx\nproperty float ny\nproperty float nz\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\n"
        "element face 4\nproperty list uchar int vertex_indices\nend_header\n"
    ).encode()
    if fmt == "ascii":
        lines = [f"{x!r} {y!r} {z!r} 0 1 0 {r} {g} {b}" for (x, y, z), (r, g, b) in zip(pos.tolist(), col.tolist())]
        body = ("\n".join(lines + [f"3 {a} {b} {c}" for a, b, c in FACES.tolist()]) + "\n").encode()
    else:
        e = ">" if fmt == "binary_big_endian" else "<"
        body = b"".join(struct.pack(e + "3d3f3B", *p, 0.0, 1.0, 0.0, *c) for p, c in zip(pos.tolist(), col.tolist()))
        body += b"".join(struct.pack(e + "B3i", 3, *f) for f in FACES.tolist())
    path.write_bytes(head + body)
    return path, pos, col


@pytest.mark.parametrize("fmt", ["binary_big_endian", "binary_little_endian", "ascii"])
def test_ply_positions_and_colours_exact(tmp_path, fmt):
    src, pos, col = _ply(tmp_path / "t.ply", fmt)
    mesh = load_mesh(src)
    assert mesh.positions.dtype == np.float64 and mesh.positions.tobytes() == pos.tobytes()
    assert mesh.faces.tolist() == FACES.tolist()
    lin = col / 255.0
    srgb = np.where(lin <= 0.04045, lin / 12.92, ((lin + 0.055) / 1.055) ** 2.4)
    assert np.allclose(mesh.albedo, srgb, rtol=0, atol=1e-6)


@pytest.mark.parametrize("fmt", ["binary_big_endian", "ascii"])
def test_ply_claiming_more_vertices_than_it_holds(tmp_path, fmt):
    src, _, _ = _ply(tmp_path / "short.ply", fmt, nv_claim=5)
    with pytest.raises(InputError, match=r"short\.ply: "):
        load_mesh(src)
