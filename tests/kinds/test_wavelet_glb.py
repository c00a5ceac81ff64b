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
    """What a glTF tool that rewrites the file does: the buffer cut to the bytes its bufferViews use."""
    g = pygltflib.GLTF2().load(str(src))
    end = max(v.byteOffset + v.byteLength for v in g.bufferViews)
    blob = g.binary_blob()[:end]
    g.buffers[0].byteLength = len(blob)
    g.set_binary_blob(blob)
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
    assert_refused(r, tmp_path, [tmp_path / "r.npz"], "wavelet data missing")
    r = run_prtkit(["bake", tmp_path / "ball.ply", "--basis", "wavelet", "--glb-bits", 8, "-o", tmp_path / "x.glb"])
    assert_refused(r, tmp_path, [tmp_path / "x.glb"], "--glb-bits")


def test_khronos_validator(tmp_path):
    files = []
    for bits, c in ((7, 1), (32, 3)):
        b = bake_wavelet_mesh(_mesh(), BakeOptions(mode="shadowed", channels=c), cube_size=4, rays=96, bits=bits)
        files.append(tmp_path / f"w{bits}.glb")
        save_bake(files[-1], b)
    for f, r in validate(files).items():
        assert r["errors"] == 0 and r["warnings"] == 0 and not r["codes"], (f, r)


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
