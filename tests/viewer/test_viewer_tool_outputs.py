"""Every viewer page's own reader on bakes that glTF-Transform rewrote: read as prtkit reads them, or refused.

Issue 24's rule for the web viewer: a file another tool rewrote is read correctly or refused, never turned into a
wrong picture with no error.  tests/io/test_gltf_tools_matrix.py puts each bake kind through the real glTF-Transform
CLI (copy, prune, dedup, weld, draco, meshopt, quantize, reorder; interleaved attributes with a byteStride,
normalised BYTE / SHORT attributes and a node translation and scale, 16-bit indices, renumbered vertices) and
checks prtkit's Python reader; its ``test_viewer_reads_the_tool_outputs`` checks the wavelet page.  Here the same
tool outputs (built by that file's helpers) go through the readers of the other pages, in node, the very modules
the viewer bundles: the SH page (kinds/sh/bake_glb.js: dense, glossy and CPCA bakes), the texture page
(kinds/texture/texture_bake.js), the LDPRT page (kinds/ldprt/ldprt.js with three's GLTFLoader, as
ldprt_scene.ts reads it), the glossy wavelet page (kinds/wavelet_glossy/wavelet_glossy.js, the bake of
tests/io/test_gltf_tools_glossy.py) and the probe page (kinds/probes/probes.js; prtkit's config keeps its root
extension, the page reads the scene mesh as the other pages read theirs; tests/kinds/probes/test_probe_scene_tools.py
checks that scene against prtkit's).
What each page reads, vertex by vertex (texel by texel), is compared with
prtkit's Python reader of the same file (an independent reader), or, for Draco and meshopt (the viewer loads
neither decoder), the error must name the extension.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from meshes import icosphere
from prtkit.errors import InputError
from prtkit.io.gltf import load_gltf, read_accessor
from prtkit.io.gltf_nodes import mesh_similarity
from prtkit.kinds.probes import bake_probes
from prtkit.kinds.registry import load_any, save_bake

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "io"))  # the tool runs and bakes, shared
import test_gltf_indices as index_edits  # noqa: E402
import test_gltf_tools_glossy as glossy_tools  # noqa: E402
import test_gltf_tools_matrix as tools  # noqa: E402

PAGES = {"sh_dense": "sh", "sh_glossy": "sh", "sh_cpca": "sh", "texture": "texture", "ldprt": "ldprt"}
UNDECODED = {"draco": "KHR_draco_mesh_compression", "meshopt": "EXT_meshopt_compression"}

READ = """
import { readFileSync, writeFileSync } from "node:fs";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";
import { readBake, setValues } from "../src/kinds/sh/bake_glb.js";
import { readTextureBake } from "../src/kinds/texture/texture_bake.js";
import { readLdprtGlb, lobeTexels } from "../src/kinds/ldprt/ldprt.js";
import { readWaveletGlossyGlb } from "../src/kinds/wavelet_glossy/wavelet_glossy.js";
import { readProbesGlb } from "../src/kinds/probes/probes.js";
const list = (a) => Array.from(a);
const pages = {
  async sh(buf, f) {
    const b = await readBake(buf, f);
    const r = { positions: list(b.positions), index: list(b.index.array), normals: b.normals && list(b.normals) };
    if (b.compressed) Object.assign(r, { labels: list(b.compressed.labels), weights: list(b.compressed.weights) });
    else r.transfer = list(setValues(b, b.meta.mode));
    return r;
  },
  async texture(buf, f) {
    const b = await readTextureBake(buf, f);
    return { positions: list(b.positions), uvs: list(b.uvs), index: list(b.index.array), layers: list(b.texture.data) };
  },
  async ldprt(buf, f) {  // ldprt_scene.ts's reading: three's GLTFLoader, the lobes packed by ldprt.js
    const file = readLdprtGlb(buf, f);
    const gltf = await new GLTFLoader().parseAsync(file.buf, "");
    let mesh = null;
    gltf.scene.traverse((o) => { if (!mesh && o.isMesh) mesh = o; });
    const g = mesh.geometry, V = g.getAttribute("position").count;
    const get = (n) => {
      const a = g.getAttribute(n), k = a.itemSize;
      return Array.from({ length: V * k }, (_, i) => a.getComponent(Math.floor(i / k), i % k));
    };
    return { positions: get("position"), tangents: get("tangent"), index: list(g.index.array),
             lobes: list(lobeTexels(file.info, V, (n) => g.getAttribute(n), f)) };
  },
  probes(buf, f) {
    const g = readProbesGlb(buf, f);
    const s = g.scene;
    return { positions: list(g.positions), valid: list(g.valid), transfer: list(g.transfer), depth: list(g.depth),
             scene: s && { positions: list(s.positions), normals: list(s.normals), index: list(s.indices) } };
  },
  wavelet_glossy(buf, f) {
    const w = readWaveletGlossyGlb(buf, f);
    const M = 6 * w.size * w.size, d = new Float64Array(w.nVertices * w.rowsPerVertex * M);
    for (let i = 0; i < M; i++) {
      for (let j = w.indptr[i]; j < w.indptr[i + 1]; j++) d[w.rows[j] * M + i] = w.values[j] * w.step[w.rows[j]];
    }
    return { positions: list(w.positions), normals: list(w.normals), index: list(w.index), dense: list(d) };
  },
};
const out = {};
for (const [page, f] of JSON.parse(readFileSync(process.argv[3], "utf8"))) {
  const b = readFileSync(f);
  try {
    out[f] = await pages[page](b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength), f);
  } catch (e) {
    out[f] = { error: `${e.title ?? ""}: ${e.message}` };
  }
}
writeFileSync(process.argv[2], JSON.stringify(out));
"""


@pytest.fixture(scope="module")
def read(tmp_path_factory):
    """{(kind, tool): (original, tool output, what the page's reader made of the output)}; tool "-" is the original."""
    tools._node()  # skips here, before the bakes, where node or the CLI is missing
    d = tmp_path_factory.mktemp("viewer_tools")
    files = tools._bakes(d)
    files["wavelet_glossy"] = d / "wavelet_glossy.glb"
    save_bake(files["wavelet_glossy"], glossy_tools._glossy_bake())
    files["probes"] = d / "probes.glb"
    scene = icosphere(1, radius=0.5, center=(0.2, 0.1, 0.0))
    save_bake(files["probes"], bake_probes(scene, (2, 2, 2), bounds=((-2, -2, -2), (2, 2, 2)), order=2, rays=16),
              scene=scene)  # fmt: skip
    kinds = {**PAGES, "wavelet_glossy": "wavelet_glossy", "probes": "probes"}
    out = {(k, t): d / f"{k}_{t}.glb" for k in kinds for t in tools.TOOLS}
    tools._run_many([[t, files[k], out[k, t]] for (k, t) in out], d)
    out.update({(k, "-"): files[k] for k in kinds})
    for k in ("texture", "sh_dense"):  # indices marked normalised (glTF 2.0 3.7.2.1 forbids it): refused, not zeros
        out[k, "normalised indices"] = _normalised_indices(files[k], d / f"{k}_normidx.glb")
    (d / "files.json").write_text(json.dumps([[kinds[k], str(f)] for (k, _), f in out.items()]))
    rc, _, err = tools._node_script(READ, d / "read.json", d / "files.json", tag="tool_outputs")
    assert rc == 0, err[-3000:]
    res = json.loads((d / "read.json").read_text())
    return {key: (files[key[0]], f, res[str(f)]) for key, f in out.items()}


def _normalised_indices(src: Path, dst: Path) -> Path:
    """``src`` with its mesh's index accessor marked ``normalized``."""
    return index_edits._edited(src, dst, lambda a: a.__setitem__("normalized", True))


def _placed(f: Path, positions) -> np.ndarray:
    """The page's positions (as stored: GLTFLoader leaves the node's transform to the scene graph) in world space,
    with the node transform glTF-Transform's quantize adds (a translation and a uniform scale)."""
    p = np.reshape(positions, (-1, 3)).astype(np.float64)
    sim = mesh_similarity(load_gltf(f), f)
    return p if sim is None else sim.apply(p, np.zeros_like(p))[0]


def _check_mesh(f: Path, r: dict, b, tool: str, placed: bool) -> None:
    """Positions and triangles of the page's reading are prtkit's, in the file's vertex order."""
    got = np.reshape(r["positions"], (-1, 3)) if placed else _placed(f, r["positions"])
    assert got.shape == b.positions.shape, (got.shape, b.positions.shape)
    np.testing.assert_allclose(got, b.positions, rtol=0, atol=1e-6 * float(np.ptp(b.positions)))
    assert np.array_equal(np.reshape(r["index"], (-1, 3)), b.faces), tool


def _unit(v) -> np.ndarray:
    v = np.reshape(v, (-1, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _compare_sh(f, r, b, tool):
    _check_mesh(f, r, b, tool, placed=False)
    if b.compressed is not None:
        assert np.array_equal(r["labels"], b.compressed.labels)
        np.testing.assert_allclose(np.reshape(r["weights"], b.compressed.weights.shape), b.compressed.weights, atol=0)
        return
    np.testing.assert_allclose(np.reshape(r["transfer"], b.transfer.shape), b.transfer, rtol=1e-6, atol=1e-7)
    if b.glossy:  # the reflection's normal: quantised normals are not quite unit; the shader normalises
        np.testing.assert_allclose(_unit(r["normals"]), _unit(b.normals), atol=1e-6)


def _compare_texture(f, r, b, tool):
    _check_mesh(f, r, b, tool, placed=True)
    np.testing.assert_allclose(np.reshape(r["uvs"], (-1, 2)), b.uvs, rtol=0, atol=1e-6)
    n2, (w, h) = b.order**2, b.texture_size
    quads, texel = -(-n2 // 4), b.flat_index()
    layers = np.reshape(r["layers"], (b.transfer.shape[1] * quads, h * w, 4)).astype(np.uint16).view(np.float16)
    for c in range(b.transfer.shape[1]):
        for k in range(n2):  # layer c Q + k // 4, component k % 4: half floats of prtkit's float32 values
            got = layers[c * quads + k // 4, texel, k % 4].astype(np.float32)
            np.testing.assert_array_equal(got, b.transfer[:, c, k].astype(np.float16).astype(np.float32))


def _ldprt_lobes(r: dict, b) -> tuple[np.ndarray, np.ndarray]:
    """(axes (V, lobes, 3), coefficients (V, channels, lobes, order)) of the page's lobe texels (ldprt.js)."""
    lobes, channels, chunks = b.axes.shape[1], b.coeffs.shape[1], -(-b.order // 4)
    t = np.reshape(r["lobes"], (b.n_vertices, lobes * (1 + channels * chunks), 4))
    axes = t[:, :lobes, :3]
    z = t[:, lobes:].reshape(b.n_vertices, lobes, channels, chunks * 4)[..., : b.order]
    return axes, z.transpose(0, 2, 1, 3)


def _compare_ldprt(f, r, b, tool):
    _check_mesh(f, r, b, tool, placed=False)
    axes, coeffs = _ldprt_lobes(r, b)
    np.testing.assert_allclose(axes, b.axes, rtol=0, atol=1e-6)
    np.testing.assert_allclose(coeffs, b.coeffs, rtol=1e-6, atol=1e-7)


def _tangents(f: Path) -> np.ndarray:
    g = load_gltf(f)
    return read_accessor(g, f, g.meshes[0].primitives[0].attributes.TANGENT, {}).reshape(-1, 4)


def _compare_renumbered_ldprt(src, f, r, tool):
    """Weld and reorder renumber the vertices: prtkit refuses the file (its frames come from neighbour indices),
    the page draws each vertex with its stored TANGENT.  Each vertex must carry the original's lobes and tangent
    at its position (the tools are lossless: exact positions)."""
    a = load_any(src)
    idx = tools._nearest(np.reshape(r["positions"], (-1, 3)), a.positions, 1e-6)
    assert len(np.unique(idx)) == a.n_vertices  # every vertex still there, none merged
    axes, coeffs = _ldprt_lobes(r, a)
    np.testing.assert_allclose(axes, a.axes[idx], rtol=0, atol=1e-6)
    np.testing.assert_allclose(coeffs, a.coeffs[idx], rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(np.reshape(r["tangents"], (-1, 4)), _tangents(src)[idx], rtol=0, atol=1e-6)
    faces = np.reshape(r["index"], (-1, 3))
    assert {tuple(sorted(t)) for t in idx[faces]} == {tuple(sorted(t)) for t in a.faces}


def _compare_wavelet_glossy(f, r, b, tool):
    _check_mesh(f, r, b, tool, placed=True)
    dense = b.transfer.to_dense()
    np.testing.assert_allclose(np.reshape(r["dense"], dense.shape), dense, rtol=1e-6, atol=0)
    np.testing.assert_allclose(_unit(r["normals"]), _unit(b.normals), atol=1e-6)


def _compare_probes(f, r, b, tool):
    """The grid as prtkit reads it (the page keeps float32 positions and depth, as the file stores them)."""
    np.testing.assert_allclose(np.reshape(r["positions"], (-1, 3)), b.positions, rtol=1e-7)
    assert np.array_equal(r["valid"], b.valid.astype(np.uint8))
    np.testing.assert_array_equal(np.reshape(r["transfer"], b.transfer.shape), b.transfer.astype(np.float32))
    np.testing.assert_array_equal(np.reshape(r["depth"], b.depth.shape), b.depth.astype(np.float32))
    assert r["scene"] is not None and len(r["scene"]["index"]) > 0


COMPARE = {"sh": _compare_sh, "probes": _compare_probes, "texture": _compare_texture, "ldprt": _compare_ldprt,
           "wavelet_glossy": _compare_wavelet_glossy}  # fmt: skip


@pytest.mark.parametrize("tool", ["-", *tools.TOOLS])
@pytest.mark.parametrize("kind", [*PAGES, "wavelet_glossy", "probes"])
def test_page_reads_the_tool_output(read, kind, tool):
    """The page's reading of the file equals prtkit's, or (Draco, meshopt) its error names the extension."""
    src, f, r = read[kind, tool]
    if kind == "probes" and tool != "-":
        # prtkit's config keeps the root extension (PrtkitProbeTransfer): prtkit reads the grid exactly, every tool
        # (tests/io/test_gltf_tools_probes.py).  The page reads the scene mesh as the other pages read theirs
        # (interleaved, normalised, placed by its node); Draco and meshopt it refuses by name, in one line.
        a, b = load_any(src), load_any(f)
        for name in ("positions", "valid", "transfer", "depth"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), (tool, name)
        if tool in UNDECODED:
            assert UNDECODED[tool] in r.get("error", ""), (tool, r.get("error", "read without error"))
            assert "\n" not in r["error"] and str(f) in r["error"], (tool, r["error"])
            return
        assert "error" not in r, (tool, r["error"])
        COMPARE["probes"](f, r, b, tool)
        return
    if tool in UNDECODED:
        assert UNDECODED[tool] in r.get("error", ""), (kind, tool, r.get("error", "read without error"))
        assert "\n" not in r["error"]
        return
    assert "error" not in r, (kind, tool, r["error"])
    if kind == "ldprt" and tool in ("weld", "reorder"):
        _compare_renumbered_ldprt(src, f, r, tool)
        return
    b = load_any(f)
    COMPARE[PAGES.get(kind, kind)](f, r, b, tool)


def test_the_texture_page_reads_interleaved_attributes(read):
    """glTF-Transform writes the vertex attributes interleaved (one bufferView, byteStride 32): the texture page
    used to read POSITION as if packed tight, i.e. positions, normals and uvs mixed, with no error."""
    _, f, r = read["texture", "copy"]
    doc, _ = tools._read_glb(f)
    view = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]]["bufferView"]
    assert doc["bufferViews"][view].get("byteStride", 0) > 12  # the case this file is about
    np.testing.assert_allclose(np.reshape(r["positions"], (-1, 3)), load_any(f).positions, rtol=0, atol=1e-6)


def test_the_pages_refuse_normalised_indices(read):
    """Read as normalised, every index is 0: the texture page took that mesh with no error; prtkit refuses it."""
    r = read["texture", "normalised indices"][2]
    assert "not unsigned integers" in r.get("error", ""), r.keys()
    with pytest.raises(InputError, match="not unsigned integers"):
        load_any(read["texture", "normalised indices"][1])
    # the SH page reads through three's loader, which refuses or keeps integer indices: never all zeros
    sh = read["sh_dense", "normalised indices"][2]
    assert "error" in sh or len(set(sh["index"])) > 3, sh.keys()
