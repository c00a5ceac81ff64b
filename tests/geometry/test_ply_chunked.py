"""The binary PLY fast reader reads in slices (prtkit.geometry.ply.CHUNK): the arrays equal a whole-file
numpy reading written here, for either endianness, with colours and normals, whatever the slice size;
truncated files, trailing bytes and polygons are left to trimesh (None)."""

from __future__ import annotations

import numpy as np
import pytest

from prtkit.geometry import ply


def write_ply(path, endian, n_v=1000, n_f=1500, seed=0, extra=b"", polygon_at=None, comments=""):
    rng = np.random.default_rng(seed)
    e = "<" if endian == "little" else ">"
    floats = [(c, e + "f4") for c in "xyz"] + [(c, e + "f8") for c in ("nx", "ny", "nz")] + [("quality", e + "f4")]
    vdt = np.dtype(floats + [(c, "u1") for c in ("red", "green", "blue")])
    fdt = np.dtype([("n", "u1"), ("i", e + "u4", (3,))])
    v = np.zeros(n_v, vdt)
    for name in ("x", "y", "z", "nx", "ny", "nz", "quality"):
        v[name] = rng.standard_normal(n_v)
    for name in ("red", "green", "blue"):
        v[name] = rng.integers(0, 256, n_v)
    f = np.zeros(n_f, fdt)
    f["n"] = 3
    f["i"] = rng.integers(0, n_v, (n_f, 3))
    if polygon_at is not None:
        f["n"][polygon_at] = 4
    head = (
        f"ply\nformat binary_{endian}_endian 1.0\ncomment made in the test\n{comments}element vertex {n_v}\n"
        "property float x\nproperty float y\nproperty float z\nproperty double nx\nproperty double ny\n"
        "property double nz\nproperty float quality\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
        f"element face {n_f}\nproperty list uchar uint vertex_indices\nend_header\n"
    ).encode()
    path.write_bytes(head + v.tobytes() + f.tobytes() + extra)
    return v, f


@pytest.mark.parametrize("endian", ["little", "big"])
@pytest.mark.parametrize("chunk", [1, 37, 1000, 1 << 23])
def test_slices_give_the_whole_file_reading(tmp_path, monkeypatch, endian, chunk):
    monkeypatch.setattr(ply, "CHUNK", chunk)
    v, f = write_ply(tmp_path / "m.ply", endian)
    pos, faces, normals, colours = ply.read_ply(tmp_path / "m.ply")
    want_pos = np.stack([v[c].astype(np.float64) for c in "xyz"], 1)
    want_n = np.stack([v[c].astype(np.float64) for c in ("nx", "ny", "nz")], 1)
    assert pos.dtype == np.float64 and faces.dtype == np.int64 and colours.dtype == np.uint8
    assert pos.tobytes() == want_pos.tobytes() and normals.tobytes() == want_n.tobytes()
    assert np.array_equal(faces, f["i"].astype(np.int64))
    assert np.array_equal(colours, np.stack([v[c] for c in ("red", "green", "blue")], 1))
    skipped = ply.read_ply(tmp_path / "m.ply", normals=False)
    assert skipped[2] is None and skipped[0].tobytes() == want_pos.tobytes()


@pytest.mark.parametrize("chunk", [64, 1 << 23])
def test_malformed_files_are_left_to_trimesh(tmp_path, monkeypatch, chunk):
    monkeypatch.setattr(ply, "CHUNK", chunk)
    write_ply(tmp_path / "trail.ply", "little", extra=b"x")
    assert ply.read_ply(tmp_path / "trail.ply") is None
    write_ply(tmp_path / "poly.ply", "little", polygon_at=1400)  # in the last slice of faces
    assert ply.read_ply(tmp_path / "poly.ply") is None
    write_ply(tmp_path / "short.ply", "big")
    data = (tmp_path / "short.ply").read_bytes()
    for cut in (len(data) - 1, len(data) // 2, 200):
        (tmp_path / "cut.ply").write_bytes(data[:cut])
        assert ply.read_ply(tmp_path / "cut.ply") is None


@pytest.mark.parametrize("pad", [0, 1, 7, 70_000])
def test_headers_longer_than_the_first_read(tmp_path, monkeypatch, pad):
    # Comments push end_header (and the newline after it) across the reader's 64 KiB first read.
    monkeypatch.setattr(ply, "_HEAD", 4096)
    comments = "".join(f"comment {'x' * 50}\n" for _ in range(pad // 59)) + "comment " + "y" * (pad % 59) + "\n"
    v, f = write_ply(tmp_path / "b.ply", "little", comments=comments)
    pos, faces, normals, colours = ply.read_ply(tmp_path / "b.ply")  # None (left to trimesh) fails here
    assert pos.tobytes() == np.stack([v[c].astype(np.float64) for c in "xyz"], 1).tobytes()
    assert normals.tobytes() == np.stack([v[c].astype(np.float64) for c in ("nx", "ny", "nz")], 1).tobytes()
    assert np.array_equal(faces, f["i"].astype(np.int64))
    assert np.array_equal(colours, np.stack([v[c] for c in ("red", "green", "blue")], 1))
