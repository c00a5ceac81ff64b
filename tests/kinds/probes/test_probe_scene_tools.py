"""The scene mesh of a probe .glb through every glTF-Transform command: the same world-space scene, in Python and in
the viewer's probe page.

``prtkit bake MESH --probes ... -o X.glb`` writes the grid (root extension PRTKIT_probe_transfer) and the scene
mesh it was baked in, for the page to draw and shade (src/prtkit/kinds/probes/glb.py).  glTF-Transform (npm
@gltf-transform/cli 4.5.1 with prtkit's config, run by tests/io/test_gltf_tools_matrix.py's runner) rewrites
that mesh: interleaved attributes (copy, prune, dedup), merged vertices and 16-bit indices (weld), renumbered
vertices (reorder), SHORT / BYTE normalised attributes with a node translation and scale (quantize, meshopt),
compressed data (Draco, meshopt).  The rule for each output: ``load_probes_scene`` gives the original's scene
(world positions within the tool's quantisation step, computed here from the POSITION accessor's component type
and the node's scale the JSON states; the same triangles, as position triples in winding order; normals within
their step), and the page's reader (viewer/src/kinds/probes/probes.js, in node, through
tests/viewer/test_viewer_tool_outputs.py's page harness) gives that same scene too, or, for Draco and meshopt,
whose decoders the viewer does not load, refuses the file in one line naming the extension.  The reference is
the original file's scene as ``load_probes_scene`` reads it (tight float32 / uint32 views, no node transform),
which its own test checks against the mesh that was saved (tests/kinds/test_probes_glb.py).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from meshes import icosphere
from prtkit.errors import InputError
from prtkit.geometry import Mesh
from prtkit.kinds.probes import bake_probes
from prtkit.kinds.probes.glb import load_probes_scene, save_probes_glb

TESTS = Path(__file__).resolve().parents[2]
sys.path[:0] = [str(TESTS / "io"), str(TESTS / "viewer")]  # the tool runner and the page harness, shared
import test_gltf_tools_matrix as tools  # noqa: E402
import test_viewer_tool_outputs as pages  # noqa: E402

#: glTF-Transform 4.5.1's default bits for normals (quantize's quantizeNormal, Draco's quantizationNormal); its
#: positions' are tools.POSITION_BITS (14).  A normalised accessor holds at most 8 bits a byte of its component.
NORMAL_BITS = 10
COMPONENT_BYTES = {5120: 1, 5121: 1, 5122: 2, 5123: 2}
UNDECODED = pages.UNDECODED


def _scene() -> Mesh:
    """An icosphere off the unit cube (quantize puts it back with a node translation and scale) whose triangles
    share no vertex (weld has corners to merge), each corner the sphere's position and unit normal."""
    m = icosphere(1, radius=0.6, center=(0.7, 1.1, -0.4))
    idx = m.faces.reshape(-1)
    return Mesh(m.positions[idx], np.arange(idx.size).reshape(-1, 3), m.normals[idx])


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """(the original probe .glb with its scene, {tool: output}, {path: the page's reading})."""
    d = tmp_path_factory.mktemp("probe_scene_tools")
    scene = _scene()
    src = d / "probes.glb"
    bake = bake_probes(scene, (2, 2, 2), bounds=((-0.5, 0.0, -1.5), (1.9, 2.2, 0.7)), order=2, rays=16)
    save_probes_glb(src, bake, scene=scene)
    out = {t: d / f"{t}.glb" for t in tools.TOOLS}
    tools._run_many([[t, src, f] for t, f in out.items()], d)
    return src, out, _page_read([src, *out.values()], d)


def _page_read(paths: list[Path], d: Path) -> dict:
    """The probe page's reading of each file (test_viewer_tool_outputs.READ's ``probes``), in node."""
    (d / "files.json").write_text(json.dumps([["probes", str(f)] for f in paths]))
    rc, _, err = tools._node_script(pages.READ, d / "read.json", d / "files.json", tag="probe_scene")
    assert rc == 0, err[-3000:]
    return json.loads((d / "read.json").read_text())


def _steps(f: Path, extent: float) -> tuple[float, float]:
    """(world position step, normal component step) of ``f``'s scene as the file stores it.  A normalised
    integer accessor holds [-1, 1] in min(the tool's bits, the component type's) bits, 2 / (2^bits - 1) a step,
    positions times the scale of the node holding the mesh (read from the JSON); a Draco primitive (whose
    accessors say float) the tool's bits over the positions' extent and over [-1, 1]; plain floats none."""
    doc, _ = tools._read_glb(f)
    prim = doc["meshes"][0]["primitives"][0]
    node = next(n for n in doc["nodes"] if n.get("mesh") == 0)
    assert "matrix" not in node and "rotation" not in node, node  # what the tools write: translation and scale
    scale = node.get("scale", [1.0, 1.0, 1.0])
    assert max(scale) - min(scale) <= 1e-6 * max(scale), scale
    draco = "KHR_draco_mesh_compression" in prim.get("extensions", {})

    def step(attribute: str, bits: int, draco_range: float) -> float:
        a = doc["accessors"][prim["attributes"][attribute]]
        if draco:
            return draco_range / (2**bits - 1)
        if not a.get("normalized"):
            return 0.0
        return 2.0 / (2 ** min(bits, 8 * COMPONENT_BYTES[a["componentType"]]) - 1)

    return scale[0] * step("POSITION", tools.POSITION_BITS, extent / scale[0]), step("NORMAL", NORMAL_BITS, 2.0)


def _triangles(positions: np.ndarray, faces: np.ndarray, reference: np.ndarray, tol: float) -> list[tuple]:
    """Each triangle as the indices of its corners' positions among ``reference``'s distinct positions (each
    corner within ``tol`` of one in each coordinate), turned so that the smallest comes first (the winding
    kept), sorted."""
    corner = tools._nearest(positions, reference, np.sqrt(3) * tol)
    out = []
    for t in corner[faces]:
        k = int(np.argmin(t))
        out.append(tuple(int(x) for x in np.roll(t, -k)))
    return sorted(out)


def _check_scene(got, want, f: Path, who: str) -> None:
    """``got`` (positions, normals, faces) is the original scene ``want`` within ``f``'s quantisation steps."""
    pos, nrm, faces = (np.asarray(x, np.float64) for x in got)
    faces = faces.astype(np.int64).reshape(-1, 3)
    wpos, wnrm, wfaces = want
    extent = float(np.ptp(wpos, axis=0).max())
    dp, dn = _steps(f, extent)
    tol = dp + 1e-6 * extent  # and float32's rounding of the positions and of the node's scale
    distinct = np.unique(wpos, axis=0)
    assert len(faces) == len(wfaces) and pos.shape[1:] == (3,), (who, pos.shape, faces.shape)
    assert _triangles(pos, faces, distinct, tol) == _triangles(wpos, wfaces, distinct, 0.0), who
    # per vertex: the normal of the original corner at that position (the sphere's, one per position)
    idx = tools._nearest(pos, wpos, np.sqrt(3) * tol)
    assert np.abs(pos - wpos[idx]).max() <= tol, (who, np.abs(pos - wpos[idx]).max(), tol)
    np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0, atol=1e-6, err_msg=who)
    # An octahedral or per-component rounding moves each component by at most about two steps after
    # renormalisation (meshopt's 8-bit octahedral filter is the coarsest).
    assert np.abs(nrm - wnrm[idx]).max() <= 2 * dn + 1e-6, (who, np.abs(nrm - wnrm[idx]).max(), dn)


def test_the_original_is_what_was_saved(files):
    """The reference: the original file's scene is the saved mesh, and the page reads the same."""
    src, _, read = files
    scene = _scene()
    pos, nrm, faces = load_probes_scene(src)
    assert np.array_equal(pos, scene.positions.astype(np.float32)) and np.array_equal(faces, scene.faces)
    np.testing.assert_allclose(nrm, scene.normals, atol=1e-7)
    r = read[str(src)]
    assert "error" not in r, r["error"]
    s = r["scene"]
    got = (np.reshape(s["positions"], (-1, 3)), np.reshape(s["normals"], (-1, 3)), np.reshape(s["index"], (-1, 3)))
    assert np.array_equal(got[0], pos) and np.array_equal(got[2], faces) and np.array_equal(got[1], nrm)


@pytest.mark.parametrize("tool", tools.TOOLS)
def test_prtkit_reads_the_original_scene(files, tool):
    """``load_probes_scene`` of each tool output: the original's scene in world space (quantize and meshopt store
    it in [-1, 1] with the node's translation and scale)."""
    src, out, _ = files
    _check_scene(load_probes_scene(out[tool]), load_probes_scene(src), out[tool], f"prtkit, {tool}")


@pytest.mark.parametrize("tool", tools.TOOLS)
def test_the_page_reads_the_original_scene_or_names_the_extension(files, tool):
    """The page's scene of each tool output is prtkit's of the original; Draco and meshopt are refused in one
    line naming the file and the extension."""
    src, out, read = files
    f = out[tool]
    r = read[str(f)]
    if tool in UNDECODED:
        assert UNDECODED[tool] in r.get("error", ""), (tool, r.get("error", "read without error"))
        assert "\n" not in r["error"] and str(f) in r["error"], r["error"]
        return
    assert "error" not in r, (tool, r["error"])
    s = r["scene"]
    got = (np.reshape(s["positions"], (-1, 3)), np.reshape(s["normals"], (-1, 3)), s["index"])
    _check_scene(got, load_probes_scene(src), f, f"page, {tool}")


def _with_node(src: Path, dst: Path, **fields) -> Path:
    """``src`` with the scene's node given ``fields`` (translation, rotation, scale), through pygltflib."""
    import pygltflib as g

    gl = g.GLTF2().load(str(src))
    for k, v in fields.items():
        setattr(gl.nodes[0], k, v)
    gl.save(str(dst))
    return dst


def test_a_rotated_node_places_the_scene_or_is_refused(files, tmp_path):
    """A quarter turn about +Y and a translation on the scene's node: prtkit and the page turn the scene
    (x, y, z) -> (z, y, -x), then move it (the scene is plain geometry in the grid's frame; nothing baked
    into it has a direction).  A non-uniform scale is refused by both, in one line."""
    src, _, _ = files
    s = np.sqrt(0.5)
    turned = _with_node(src, tmp_path / "turned.glb", rotation=[0.0, s, 0.0, s], translation=[1.0, 0.0, 2.0])
    stretched = _with_node(src, tmp_path / "stretched.glb", scale=[1.0, 2.0, 1.0])
    pos0, nrm0, faces0 = load_probes_scene(src)
    pos, nrm, faces = load_probes_scene(turned)
    quarter = lambda v: np.stack([v[:, 2], v[:, 1], -v[:, 0]], axis=1)  # noqa: E731
    np.testing.assert_allclose(pos, quarter(pos0) + [1.0, 0.0, 2.0], rtol=0, atol=1e-6)
    np.testing.assert_allclose(nrm, quarter(nrm0), rtol=0, atol=1e-6)
    assert np.array_equal(faces, faces0)
    with pytest.raises(InputError, match="non-uniform scale") as e:
        load_probes_scene(stretched)
    assert "\n" not in str(e.value) and str(stretched) in str(e.value)
    read = _page_read([turned, stretched], tmp_path)
    r = read[str(turned)]
    assert "error" not in r, r["error"]
    page = r["scene"]  # float32, against the same closed form
    want = quarter(pos0) + [1.0, 0.0, 2.0]
    np.testing.assert_allclose(np.reshape(page["positions"], (-1, 3)), want, rtol=0, atol=1e-6)
    np.testing.assert_allclose(np.reshape(page["normals"], (-1, 3)), quarter(nrm0), rtol=0, atol=1e-6)
    assert np.array_equal(np.reshape(page["index"], (-1, 3)), faces0)
    err = read[str(stretched)].get("error", "read without error")
    assert "non-uniform scale" in err and "\n" not in err and str(stretched) in err, err
