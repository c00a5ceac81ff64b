"""Bakes after glTF-Transform's draco, meshopt, quantize, weld and reorder: read correctly or refused in one line.

Issue 24 ("Silent corruption through glTF tools"): a Draco-compressed bake read as all zeros, a meshopt one was
refused with "buffer 1 has no data", and a welded LDPRT bake relit 80 % off, all with exit 0 or a wrong word.
The bakes are made with the CLI; the decoded ones are compared with the originals vertex by vertex, matched by
position (Draco and meshopt reorder the vertices), within the quantisation step the tool used.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import children
from prtkit.kinds.registry import load_bake

GLTF_TRANSFORM = "viewer/node_modules/@gltf-transform/cli/bin/cli.js"
#: glTF-Transform 4.5.1's default bits: Draco's generic attributes and quantize's, positions (quantize).
GENERIC_BITS, POSITION_BITS = 12, 14


def _run(args, timeout=300):
    proc = children.start([str(a) for a in args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    finally:
        children.kill(proc)
    return proc.returncode, out, err


def _tool(tool, src, dst):
    import shutil

    node = shutil.which("node")
    cli = Path(__file__).resolve().parents[2] / GLTF_TRANSFORM
    if node is None or not cli.is_file():
        pytest.skip(f"node or {GLTF_TRANSFORM} is missing (cd viewer && npm ci)")
    rc, _, err = _run([node, cli, tool, src, dst], timeout=120)
    assert rc == 0, err
    return dst


def _prtkit(*args):
    return _run([sys.executable, "-m", "prtkit", *args])


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """An SH bake (.glb, .npz) and an LDPRT .glb of an icosphere moved off the unit cube (so that quantize adds
    a node transform), and an SH light."""
    import trimesh

    from prtkit.lights.io import load_light

    d = tmp_path_factory.mktemp("tools")
    m = trimesh.creation.icosphere(subdivisions=2)
    m.apply_scale(2.5)
    m.apply_translation([1.0, -3.0, 0.5])
    m.export(d / "ico.ply")
    common = ["--rays", "16", "--order", "3", "--channels", "3", "--seed", "0", "--threads", "1", "--quiet"]
    for out in ("bake.glb", "bake.npz"):
        rc, _, err = _prtkit("bake", d / "ico.ply", "-o", d / out, *common)
        assert rc == 0, err
    rc, _, err = _prtkit("ldprt", d / "bake.npz", "-o", d / "ldprt.glb", "--quiet")
    assert rc == 0, err
    hdri = Path(__file__).resolve().parents[2] / "src/prtkit/data/hdri/venice_sunset_512.exr"
    rc, _, err = _prtkit("light", hdri, "-o", d / "light.json", "--order", "3")
    assert rc == 0, err
    return d, load_light(d / "light.json")


def _match(a_pos, b_pos, tol):
    """Index into ``b_pos`` of each vertex of ``a_pos`` (nearest position, asserted within ``tol``, one to one)."""
    from scipy.spatial import cKDTree

    dist, idx = cKDTree(b_pos).query(a_pos)
    assert dist.max() <= tol, dist.max()
    assert len(set(idx.tolist())) == len(a_pos) == len(b_pos)
    return idx


def _position_tol(pos):
    return float(np.ptp(pos, axis=0).max()) / (2**POSITION_BITS - 1) * 2


@pytest.mark.parametrize("tool", ["draco", "meshopt", "quantize"])
def test_sh_bake_through_tool_relights_as_the_original(files, tool):
    from prtkit.kinds.sh.relight import relight_bake

    d, light = files
    out = _tool(tool, d / "bake.glb", d / f"sh_{tool}.glb")
    if tool == "quantize":  # the positions moved into [-1, 1] and a node transform put them back
        from prtkit.io.gltf import load_gltf

        node = load_gltf(out).nodes[0]
        assert node.scale is not None or node.translation is not None or node.matrix is not None
    a, b = load_bake(d / "bake.glb"), load_bake(out)
    idx = _match(a.positions, b.positions, _position_tol(a.positions))
    assert np.abs(b.normals[idx] - a.normals).max() < 0.02
    # Draco quantises each attribute over its range, quantize maps [-1, 1]: one step either way, at most.
    step = max(float(np.ptp(a.transfer)), 2.0) / (2**GENERIC_BITS - 1)
    assert np.abs(b.transfer[idx] - a.transfer).max() <= step
    want, got = relight_bake(a, light), relight_bake(b, light)
    assert np.abs(got[idx] - want).max() <= step * np.abs(light).sum(0).max()
    # The CLI: relight exits 0 with the same radiance (never zeros), info and render read the file.
    for f, r in ((d / "bake.glb", d / "want.npz"), (out, d / f"got_{tool}.npz")):
        rc, _, err = _prtkit("relight", f, "--light", d / "light.json", "-o", r, "--quiet")
        assert rc == 0, err
    rw, rg = np.load(d / "want.npz")["radiance"], np.load(d / f"got_{tool}.npz")["radiance"]
    assert np.abs(rw).max() > 0.1
    assert np.abs(rg[idx] - rw).max() <= step * np.abs(light).sum(0).max()
    rc, text, err = _prtkit("info", out)
    assert rc == 0 and "162" in text, (text, err)


@pytest.mark.parametrize("tool", ["weld", "reorder", "meshopt"])
def test_ldprt_with_moved_vertices_is_refused(files, tool):
    d, _ = files
    out = _tool(tool, d / "ldprt.glb", d / f"ldprt_{tool}.glb")
    rc, text, err = _prtkit("relight", out, "--light", d / "light.json", "-o", d / "r.npz", "--quiet")
    assert rc == 2 and not text, (rc, text, err)
    assert err.count("\n") == 1 and err.startswith(f"prtkit: error: {out}: "), err
    assert "its vertices were reordered or welded after prtkit wrote it" in err


def test_ldprt_through_draco_is_refused_naming_it(files):
    d, _ = files
    out = _tool("draco", d / "ldprt.glb", d / "ldprt_draco.glb")
    rc, text, err = _prtkit("relight", out, "--light", d / "light.json", "-o", d / "r.npz", "--quiet")
    assert rc == 2 and err.count("\n") == 1 and "KHR_draco_mesh_compression" in err, (rc, err)


@pytest.mark.parametrize("tool", ["copy", "quantize"])
def test_ldprt_through_lossless_or_quantize_relights_as_the_original(files, tool):
    from prtkit.kinds.ldprt.glb import load_ldprt_glb
    from prtkit.kinds.ldprt.model import relight_ldprt_bake

    d, light = files
    out = _tool(tool, d / "ldprt.glb", d / f"ldprt_{tool}.glb")
    a, b = load_ldprt_glb(d / "ldprt.glb"), load_ldprt_glb(out)
    idx = _match(a.positions, b.positions, _position_tol(a.positions))
    assert np.array_equal(idx, np.arange(len(idx)))  # neither tool reorders
    want, got = relight_ldprt_bake(a, light), relight_ldprt_bake(b, light)
    tol = 1e-6 if tool == "copy" else 0.01 * np.abs(want).max()
    assert np.abs(got - want).max() <= tol
