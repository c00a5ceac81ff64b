"""A .gltf's buffer files are read lazily too (load_gltf(lazy=True), as mesh loading uses it): the same
Mesh as reading the .bin whole, no copy of the .bin beside the arrays, and a .bin swapped or changed
after the check is refused in one line instead of read."""

from __future__ import annotations

import os
import tracemalloc

import numpy as np
import pygltflib as g
import pytest

from prtkit.errors import InputError
from prtkit.geometry import load_mesh
from prtkit.io.glb_builder import GlbBuilder
from prtkit.io.gltf import load_gltf, read_accessor


def _gltf_with_bin(folder, n=300):
    t = np.linspace(-1.0, 1.0, n)
    x, z = np.meshgrid(t, t, indexing="ij")
    pos = np.stack([x.ravel(), 0.1 * np.sin(5 * x).ravel(), z.ravel()], 1).astype(np.float32)
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = np.vstack([np.stack([a, d, b], 1), np.stack([b, d, c], 1)]).astype(np.uint32)
    gb = GlbBuilder()
    attrs = g.Attributes(POSITION=gb.add(pos, "VEC3", g.FLOAT, g.ARRAY_BUFFER, minmax=True))
    indices = gb.add(faces.reshape(-1, 1), "SCALAR", g.UNSIGNED_INT, g.ELEMENT_ARRAY_BUFFER)
    gltf = g.GLTF2.load_from_bytes(gb.single_mesh({"POSITION": attrs.POSITION}, indices, {}, name="grid"))
    blob = gltf.binary_blob()
    (folder / "grid.bin").write_bytes(blob)
    gltf.buffers[0].uri = "grid.bin"
    gltf._glb_data = None
    gltf.save_json(str(folder / "grid.gltf"))
    return folder / "grid.gltf", pos, faces


def _peak(path):
    tracemalloc.start()
    mesh = load_mesh(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return mesh, peak


def test_same_mesh_and_no_copy_of_the_bin(tmp_path, monkeypatch):
    path, pos, faces = _gltf_with_bin(tmp_path)
    mesh, peak = _peak(path)
    assert np.array_equal(mesh.positions, pos.astype(np.float64)) and np.array_equal(mesh.faces, faces)
    whole = load_gltf(path)  # not lazy: the .bin read whole
    lazy = load_gltf(path, lazy=True)
    for i in range(len(whole.accessors)):
        assert np.array_equal(read_accessor(whole, path, i, {}), read_accessor(lazy, path, i, {}))
    # The same load with the .bin read whole: the difference is the .bin (3.2 MB), held beside the arrays.
    import prtkit.geometry.mesh as mesh_module

    monkeypatch.setattr(mesh_module, "load_gltf", lambda p, lazy=False: load_gltf(p))
    whole_mesh, whole_peak = _peak(path)
    assert np.array_equal(whole_mesh.positions, mesh.positions) and np.array_equal(whole_mesh.faces, mesh.faces)
    size = (tmp_path / "grid.bin").stat().st_size
    assert whole_peak - peak > 0.8 * size, (whole_peak, peak, size)


def test_a_bin_swapped_or_changed_after_the_check_is_refused(tmp_path):
    path, _, _ = _gltf_with_bin(tmp_path)
    lazy = load_gltf(path, lazy=True)
    read_accessor(lazy, path, 0, cache := {})  # the .bin checked and opened once
    other = tmp_path / "other.bin"
    other.write_bytes((tmp_path / "grid.bin").read_bytes())
    os.replace(other, tmp_path / "grid.bin")  # another file under the same name
    with pytest.raises(InputError, match="changed while it was read"):
        read_accessor(lazy, path, 1, cache)
    lazy = load_gltf(path, lazy=True)
    read_accessor(lazy, path, 0, cache := {})
    with open(tmp_path / "grid.bin", "r+b") as f:
        f.truncate(100)  # shorter now
    with pytest.raises(InputError, match="changed while it was read"):
        read_accessor(lazy, path, 1, cache)
