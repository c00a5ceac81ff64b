"""Every bake kind with a .glb form through every common glTF-Transform command, with prtkit's extensions.

Issue 24 ("Silent corruption through glTF tools"): a bake that a standard tool rewrote is read correctly or
refused in one line naming the tool's change, never zeros, never a wrong result with exit 0.  Each bake is
put through the real glTF-Transform CLI (npm @gltf-transform/cli 4.5.1, viewer/node_modules) with
``--config viewer/gltf-transform/gltf-transform.config.mjs`` (prtkit's PRTKIT_wavelet_transfer and
PRTKIT_texture_transfer extensions), read back by prtkit and relit against the original, vertex by vertex,
matched by position (within the quantisation step where the tool quantises positions).  The commands run
in one node process (viewer/gltf-transform/run-many.mjs: the CLI's own program, its arguments parsed as on
the command line), since every start of bin/cli.js spends about a second on node and the codecs;
:func:`test_bin_cli_writes_what_run_many_writes` checks that the two write the same bytes.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

import children
from prtkit.kinds.registry import load_any, save_bake

ROOT = Path(__file__).resolve().parents[2]
VIEWER = ROOT / "viewer"
CLI = VIEWER / "node_modules/@gltf-transform/cli/bin/cli.js"
CONFIG = VIEWER / "gltf-transform/gltf-transform.config.mjs"
RUN_MANY = VIEWER / "gltf-transform/run-many.mjs"
TOOLS = ["copy", "prune", "dedup", "weld", "draco", "meshopt", "quantize", "reorder"]
#: The tools that change no value (weld and reorder renumber the vertices; weld merges equal ones).
LOSSLESS = {"copy", "prune", "dedup", "weld", "reorder"}
#: glTF-Transform 4.5.1's default bits: positions (Draco, quantize), Draco's generic attributes and quantize's.
POSITION_BITS, GENERIC_BITS = 14, 12
KINDS = ["sh_dense", "sh_glossy", "sh_cpca", "ldprt", "wavelet8", "wavelet16", "wavelet32", "texture"]
#: The cells where reading correctly is impossible: the one-line refusal names the tool's change.  LDPRT's lobes
#: live in frames built from neighbour indices, which a renumbering tool breaks (and Draco quantises).
REFUSED = {
    ("ldprt", "weld"): "its vertices were reordered or welded after prtkit wrote it",
    ("ldprt", "reorder"): "its vertices were reordered or welded after prtkit wrote it",
    ("ldprt", "meshopt"): "its vertices were reordered or welded after prtkit wrote it",
    ("ldprt", "draco"): "KHR_draco_mesh_compression",
}
#: Cells that should read correctly and do not yet, outside this test's files (strict: they fail loudly once fixed).
KNOWN_GAPS: dict[tuple[str, str], str] = {}
EYE = np.array([0.3, 2.0, 4.0])


def _node():
    node = shutil.which("node")
    if node is None or not CLI.is_file():
        pytest.skip(f"node or {CLI.relative_to(ROOT)} is missing (cd viewer && npm ci)")
    return node


def _run(args, timeout=300, cwd=None):
    proc = children.start([str(a) for a in args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd)
    try:
        out, err = proc.communicate(timeout=timeout)
    finally:
        children.kill(proc)
    return proc.returncode, out, err


def _node_script(source: str, *args, tag: str, timeout=300):
    """Run ``source``, an ES module importing the viewer's sources by relative path, with node from a temporary
    file in viewer/tests/ (where those imports resolve; a name no other run can take), removed afterwards.
    Returns (returncode, stdout, stderr)."""
    fd, name = tempfile.mkstemp(prefix=f".{tag}_", suffix=".mjs", dir=VIEWER / "tests")
    script = Path(name)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(source)
        return _run([_node(), script, *args], timeout=timeout, cwd=VIEWER)
    finally:
        script.unlink(missing_ok=True)


def _run_many(jobs, d: Path, config=True):
    """Run glTF-Transform commands [[command, in, out, ...], ...] in one node process; assert each succeeded."""
    node = _node()
    (d / "jobs.json").write_text(json.dumps([[str(a) for a in job] for job in jobs]))
    extra = ["--config", CONFIG] if config else []
    rc, out, err = _run([node, RUN_MANY, *extra, d / "jobs.json", d / "results.json"], cwd=VIEWER)
    assert rc == 0, err[-3000:]
    results = json.loads((d / "results.json").read_text())
    bad = [(job, r["error"]) for job, r in zip(jobs, results, strict=True) if not r["ok"]]
    assert not bad, bad


def _unwelded_sh(glossy=False):
    """A diffuse or glossy SH bake (random transfer) on an icosphere whose faces share no vertex, moved off
    the unit cube (so that quantize adds a node transform): weld has corners to merge."""
    from meshes import icosphere
    from prtkit.kinds.sh.model import Bake
    from prtkit.transfer import GlossyMaterial

    m = icosphere(1, radius=2.5, center=(1.0, -3.0, 0.5))
    rng = np.random.default_rng(3)
    shape = (m.n_vertices, 3, 9, 9) if glossy else (m.n_vertices, 3, 9)
    t = rng.uniform(-0.9, 0.9, size=shape).astype(np.float32)  # in [-1, 1], as real transfer: quantize takes it
    idx = m.faces.reshape(-1)
    faces = np.arange(idx.size, dtype=np.int64).reshape(-1, 3)
    meta = {"rays": 8}
    if glossy:
        meta["material"] = GlossyMaterial(lobe="blinn", exponent=24.0).to_meta()
    return Bake(m.positions[idx], m.normals[idx], faces, t[idx], 3, "shadowed", {"shadowed": t[idx]}, meta)


def _unwelded_wavelet(bits, channels):
    """A wavelet bake of an icosphere whose corners are copies (position, normal and transfer of the vertex):
    without ``_prtkit_vertex`` weld would merge them and leave the rows on the wrong vertices."""
    from meshes import icosphere
    from prtkit.kinds.wavelet.build import bake_wavelet_mesh
    from prtkit.kinds.wavelet.model import WaveletBake
    from prtkit.transfer import BakeOptions
    from prtkit.wavelet.sparse import sparse_from_rows

    m = icosphere(1, radius=2.5, center=(1.0, -3.0, 0.5))
    opts = BakeOptions(mode="shadowed", channels=channels, seed=0, threads=1, quiet=True)
    b = bake_wavelet_mesh(m, opts, cube_size=4, rays=32, bits=bits)
    t, idx = b.transfer, m.faces.reshape(-1)
    c = t.channels
    col = np.repeat(np.arange(t.n_coefficients), np.diff(t.indptr))
    q = np.zeros((t.n_vertices * c, t.n_coefficients), t.values.dtype)
    q[t.rows, col] = t.values
    rows = (idx[:, None] * c + np.arange(c)).reshape(-1)
    r, k = np.nonzero(q[rows])
    step = t.step[rows]
    u = sparse_from_rows(t.size, idx.size, c, bits, [(r, k, q[rows][r, k])], step)
    faces = np.arange(idx.size, dtype=np.int64).reshape(-1, 3)
    return WaveletBake(b.positions[idx], b.normals[idx], faces, u, b.mode, b.meta)


def _texture():
    from meshes import icosphere
    from prtkit.kinds.texture.model import bake_texture_mesh
    from prtkit.transfer import BakeOptions

    m = icosphere(1, radius=2.5, center=(1.0, -3.0, 0.5))
    opts = BakeOptions(order=2, rays=16, seed=0, threads=1, quiet=True)
    return bake_texture_mesh(m, 32, opts, padding=2)


def _bakes(d: Path) -> dict[str, Path]:
    from prtkit.kinds.ldprt import fit_ldprt, save_ldprt_glb
    from prtkit.kinds.sh.compressed import compress_bake

    sh = _unwelded_sh()
    files = {k: d / f"{k}.glb" for k in KINDS}
    save_bake(files["sh_dense"], sh)
    save_bake(files["sh_glossy"], _unwelded_sh(glossy=True))
    save_bake(files["sh_cpca"], compress_bake(sh, clusters=3, pca=5, bits=8, seed=0))
    # LDPRT's frames need a welded mesh (each vertex's neighbour edge): the SH bake's first copy of each vertex.
    from meshes import icosphere
    from prtkit.kinds.sh.model import Bake

    m = icosphere(1, radius=2.5, center=(1.0, -3.0, 0.5))
    first = np.unique(m.faces.reshape(-1), return_index=True)[1]
    welded = Bake(m.positions, m.normals, m.faces, sh.transfer[first], 3, "shadowed", {}, {"rays": 8})
    save_ldprt_glb(files["ldprt"], fit_ldprt(welded, 1, iterations=5))
    for bits, channels in ((8, 3), (16, 1), (32, 3)):
        save_bake(files[f"wavelet{bits}"], _unwelded_wavelet(bits, channels))
    save_bake(files["texture"], _texture())
    return files


@pytest.fixture(scope="module")
def matrix(tmp_path_factory):
    """The bakes (.glb) and each through each tool with the config: {(kind, tool): path}, and the originals."""
    d = tmp_path_factory.mktemp("matrix")
    files = _bakes(d)
    out = {(k, t): d / f"{k}_{t}.glb" for k in KINDS for t in TOOLS}
    _run_many([[t, files[k], out[k, t]] for (k, t) in out], d)
    return files, out


def _light(order, seed=4):
    return np.random.default_rng(seed).normal(size=(order * order, 3))


def _radiance(bake):
    """Exit radiance per vertex (per texel for a texture bake) under a fixed light, and the points it is at."""
    from prtkit.kinds.ldprt import LdprtBake, relight_ldprt_bake
    from prtkit.kinds.sh.model import Bake
    from prtkit.kinds.sh.relight import relight_bake, relight_glossy_bake
    from prtkit.kinds.texture.model import TextureBake, relight_texture_bake
    from prtkit.kinds.wavelet.model import WaveletBake

    if isinstance(bake, WaveletBake):  # 40 terms of a random wavelet light
        rng = np.random.default_rng(5)
        idx = np.sort(rng.choice(bake.transfer.n_coefficients, 40, replace=False))
        return bake.transfer.dot(idx, rng.normal(size=(40, 3))), bake.positions
    if isinstance(bake, TextureBake):
        return relight_texture_bake(bake, _light(bake.order)), None
    if isinstance(bake, LdprtBake):
        return relight_ldprt_bake(bake, _light(bake.order)), bake.positions
    assert isinstance(bake, Bake)
    if bake.glossy:
        return relight_glossy_bake(bake, _light(3), EYE), bake.positions
    return relight_bake(bake, _light(3)), bake.positions


def _position_tol(pos):
    return float(np.ptp(pos, axis=0).max()) / (2**POSITION_BITS - 1) * 2


def _nearest(src, dst, tol):
    """Index into ``dst`` of the nearest point of each of ``src``, asserted within ``tol``."""
    from scipy.spatial import cKDTree

    dist, idx = cKDTree(dst).query(src)
    assert dist.max() <= tol, dist.max()
    return idx


def _tolerance(kind, tool, want):
    """How far a relit value may move: nothing for a lossless tool or for data no tool quantises (the wavelet
    transfer, the texture images); quantised transfer (SH and LDPRT vertex attributes) one quantisation step
    of each coefficient, summed over the light; quantised normals turn a glossy bake's reflection too."""
    peak = float(np.abs(want).max())
    if tool in LOSSLESS or kind.startswith(("wavelet", "texture")):
        return 1e-5 * peak
    if kind == "sh_glossy":
        return 0.03 * peak  # 8-bit (meshopt) or 10-bit normals turn the reflected view direction
    if kind == "ldprt":
        return 0.01 * peak
    # Draco quantises each attribute over its range, quantize maps [-1, 1]: one step either way, at most.
    step = 2.0 / (2**GENERIC_BITS - 1)  # the random transfer spans [-0.9, 0.9]
    return step * float(np.abs(_light(3)).sum(0).max())


@pytest.mark.parametrize("tool", TOOLS)
@pytest.mark.parametrize("kind", KINDS)
def test_bake_through_tool(matrix, kind, tool, request):
    files, out = matrix
    if (kind, tool) in KNOWN_GAPS:
        request.applymarker(pytest.mark.xfail(reason=KNOWN_GAPS[kind, tool], strict=True))
    src, dst = files[kind], out[kind, tool]
    if (kind, tool) in REFUSED:
        from prtkit.errors import InputError

        with pytest.raises(InputError) as exc:
            load_any(dst)
        msg = str(exc.value)
        assert "\n" not in msg and str(dst) in msg and REFUSED[kind, tool] in msg, msg
        return
    a, b = load_any(src), load_any(dst)
    assert type(a) is type(b)
    want, at_a = _radiance(a)
    got, at_b = _radiance(b)
    assert np.abs(want).max() > 0.05  # never a comparison of zeros
    if at_a is None:  # a texture bake: texels by their pixel (quantised uvs may cover one texel more or less)
        ka = a.texel_index[:, 0] * a.texture_size[0] + a.texel_index[:, 1]
        kb = b.texel_index[:, 0] * b.texture_size[0] + b.texel_index[:, 1]
        common, i, j = np.intersect1d(ka, kb, return_indices=True)
        assert len(common) >= 0.97 * len(ka)
        want, got = want[i], got[j]
    else:
        tol = 0.0 if tool in LOSSLESS else _position_tol(at_a)
        # Every original vertex is still there, and each vertex of the result relights as the original's at its
        # position (copies of a vertex carry one value, so the nearest copy stands for all).
        _nearest(at_a, at_b, tol + 1e-6)
        want = want[_nearest(at_b, at_a, tol + 1e-6)]
        if tool == "weld":
            merges = kind.startswith("sh")  # the wavelet's _prtkit_vertex keeps every vertex apart
            assert (len(at_b) < len(at_a)) == merges, (len(at_b), len(at_a))
    err = float(np.abs(got - want).max())
    assert err <= _tolerance(kind, tool, want), (kind, tool, err, float(np.abs(want).max()))


def test_prtkit_cli_relights_a_tool_output(matrix, tmp_path):
    """`prtkit relight` (the CLI) on a meshopt-compressed wavelet bake: exit 0, the original's radiance."""
    from prtkit.resources import hdri_dir

    files, out = matrix
    hdri = hdri_dir() / "venice_sunset_512.exr"
    radiance = {}
    for name, f in (("want", files["wavelet8"]), ("got", out["wavelet8", "meshopt"])):
        r = tmp_path / f"{name}.npz"
        rc, _, err = _run([sys.executable, "-m", "prtkit", "relight", f, "--light", hdri, "-o", r, "--quiet"])
        assert rc == 0, err
        radiance[name] = np.load(r)["radiance"]
    a, b = load_any(files["wavelet8"]), load_any(out["wavelet8", "meshopt"])
    idx = _nearest(b.positions, a.positions, _position_tol(a.positions))
    assert np.abs(radiance["want"]).max() > 0.05
    np.testing.assert_allclose(radiance["got"], radiance["want"][idx], rtol=0, atol=1e-5)


def test_bin_cli_writes_what_run_many_writes(matrix, tmp_path):
    """bin/cli.js with --config, one process per command, writes the bytes run-many.mjs wrote."""
    node = _node()
    files, out = matrix
    for kind, tool in (("wavelet8", "meshopt"), ("texture", "prune")):
        rc, _, err = _run([node, CLI, tool, files[kind], tmp_path / "x.glb", "--config", CONFIG])
        assert rc == 0, err
        assert (tmp_path / "x.glb").read_bytes() == out[kind, tool].read_bytes(), (kind, tool)


def _refused_by_cli(f: Path, tmp_path: Path, needle: str) -> str:
    rc, text, err = _run([sys.executable, "-m", "prtkit", "relight", f, "--light", "venice_sunset", "-o",
                          tmp_path / "r.npz", "--quiet"])  # fmt: skip
    assert rc != 0 and not text and not (tmp_path / "r.npz").exists(), (rc, text, err)
    assert err.count("\n") == 1 and err.startswith(f"prtkit: error: {f}: ") and needle in err, err
    return err


def test_without_config_the_wavelet_bake_is_refused(matrix, tmp_path):
    """A tool that does not know PRTKIT_wavelet_transfer drops it: prtkit refuses the file in one line that
    says the wavelet data is missing and points at the config (bin/cli.js for copy, run-many for the rest)."""
    node = _node()
    files, _ = matrix
    src = files["wavelet8"]
    rc, _, err = _run([node, CLI, "copy", src, tmp_path / "copy.glb"])
    assert rc == 0, err
    assert 'Missing optional extension, "PRTKIT_wavelet_transfer"' in err + _
    err = _refused_by_cli(tmp_path / "copy.glb", tmp_path, "wavelet data missing")
    assert "glTF tool without prtkit's extension dropped it" in err and "--config" in err, err
    _run_many([[t, src, tmp_path / f"{t}.glb"] for t in TOOLS if t != "copy"], tmp_path, config=False)
    from prtkit.errors import InputError

    for t in TOOLS[1:]:
        with pytest.raises(InputError, match="wavelet data missing: the primitive has no PRTKIT_wavelet_transfer"):
            load_any(tmp_path / f"{t}.glb")


def _save_old_layout(path: Path, bake) -> None:
    """A wavelet .glb as prtkit wrote it before PRTKIT_wavelet_transfer: the four arrays in the BIN chunk after
    every bufferView, described by ``meshes[0].extras.prtkit.wavelet`` (byteOffset, count, componentType)."""
    import struct

    import pygltflib as g

    from prtkit.io.glb_builder import GlbBuilder
    from prtkit.wavelet import value_dtype

    t, builder = bake.transfer, GlbBuilder()
    attrs = {
        "POSITION": builder.add(bake.positions.astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER, minmax=True),
        "NORMAL": builder.add(bake.normals.astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER),
    }
    indices = builder.add(bake.faces.astype(np.uint32).reshape(-1, 1), "SCALAR", g.UNSIGNED_INT,
                          g.ELEMENT_ARRAY_BUFFER)  # fmt: skip
    names = {"u4": "uint32", "i1": "int8", "i2": "int16", "f4": "float32"}
    blocks = {}
    for name, arr in (("indptr", t.indptr.astype("<u4")), ("rows", t.rows.astype("<u4")),
                      ("values", t.values.astype(value_dtype(t.bits))), ("step", t.step.astype("<f4"))):  # fmt: skip
        builder.blob.extend(b"\0" * (-len(builder.blob) % 4))
        blocks[name] = {
            "byteOffset": len(builder.blob),
            "count": int(arr.size),
            "componentType": names[arr.dtype.str[1:]],
        }
        builder.blob.extend(arr.tobytes())
    builder.blob.extend(b"\0" * (-len(builder.blob) % 4))
    info = {"format": "prtkit-wavelet-bake", "version": 1, "basis": "wavelet", "mode": bake.mode, "meta": bake.meta,
            "cube_size": t.size, "bits": t.bits, "channels": t.channels, "vertices": t.n_vertices, "nnz": t.nnz,
            "wavelet": blocks}  # fmt: skip
    prim = g.Primitive(attributes=g.Attributes(**attrs), indices=indices, mode=4)
    gltf = g.GLTF2(asset=g.Asset(version="2.0", generator="prtkit"), scene=0, scenes=[g.Scene(nodes=[0])],
                   nodes=[g.Node(mesh=0)], meshes=[g.Mesh(primitives=[prim], extras={"prtkit": info})],
                   accessors=builder.accessors, bufferViews=builder.views,
                   buffers=[g.Buffer(byteLength=len(builder.blob))])  # fmt: skip
    js = gltf.gltf_to_json(separators=(",", ":"), indent=None).encode()
    js += b" " * (-len(js) % 4)
    blob = bytes(builder.blob)
    head = struct.pack("<4sII", b"glTF", 2, 28 + len(js) + len(blob))
    path.write_bytes(
        head + struct.pack("<I4s", len(js), b"JSON") + js + struct.pack("<I4s", len(blob), b"BIN\0") + blob
    )


def test_old_layout_through_a_tool_is_refused(matrix, tmp_path):
    """A wavelet .glb of prtkit before the extension (arrays after every bufferView) loads; through a tool,
    with the config or without, its arrays are gone and it is refused in one line."""
    files, _ = matrix
    old = tmp_path / "old.glb"
    _save_old_layout(old, load_any(files["wavelet8"]))
    a, b = load_any(files["wavelet8"]), load_any(old)
    assert np.array_equal(a.transfer.to_dense(), b.transfer.to_dense())
    _run_many([["reorder", old, tmp_path / "old_reorder.glb"]], tmp_path)
    _refused_by_cli(tmp_path / "old_reorder.glb", tmp_path, "wavelet data missing")


VIEWER_READ = """
import { readFileSync, writeFileSync } from "node:fs";
import { readWaveletGlb } from "../src/kinds/wavelet/wavelet.js";
const out = {};
for (const f of process.argv.slice(3)) {
  const b = readFileSync(f);
  try {
    const w = readWaveletGlb(b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength), f);
    out[f] = { positions: Array.from(w.positions), nnz: w.rows.length, V: w.nVertices,
               dense: Array.from(dense(w)) };
  } catch (e) {
    out[f] = { error: e.message };
  }
}
function dense(w) {
  const M = 6 * w.size * w.size, d = new Float64Array(w.nVertices * w.channels * M);
  for (let i = 0; i < M; i++) {
    for (let j = w.indptr[i]; j < w.indptr[i + 1]; j++) d[w.rows[j] * M + i] = w.values[j] * w.step[w.rows[j]];
  }
  return d;
}
writeFileSync(process.argv[2], JSON.stringify(out));
"""


def test_viewer_reads_the_tool_outputs(matrix, tmp_path):
    """The web viewer's reader (viewer/src/kinds/wavelet/wavelet.js) on the wavelet bakes through the tools: the
    transfer of each vertex as prtkit reads it, or, for Draco and meshopt (whose decoders the viewer does not
    load), an error naming the extension."""
    files, out = matrix
    paths = {t: out["wavelet16", t] for t in TOOLS}
    rc, _, err = _node_script(VIEWER_READ, tmp_path / "v.json", *paths.values(), tag="wavelet_tools")
    assert rc == 0, err
    res = json.loads((tmp_path / "v.json").read_text())
    for tool, f in paths.items():
        r = res[str(f)]
        if tool in ("draco", "meshopt"):
            ext = "KHR_draco_mesh_compression" if tool == "draco" else "EXT_meshopt_compression"
            assert ext in r.get("error", ""), (tool, r)
            continue
        assert "error" not in r, (tool, r)
        b = load_any(f)
        assert r["V"] == b.n_vertices and r["nnz"] == b.transfer.nnz, tool
        np.testing.assert_allclose(np.reshape(r["positions"], (-1, 3)), b.positions, rtol=0, atol=1e-5)
        dense = np.reshape(r["dense"], b.transfer.to_dense().shape)
        np.testing.assert_allclose(dense, b.transfer.to_dense(), rtol=1e-6, atol=0)


def _png(rgba: np.ndarray) -> bytes:
    """An 8-bit RGBA PNG of ``rgba`` (H, W, 4) uint8."""
    import struct
    import zlib

    h, w, _ = rgba.shape
    raw = b"".join(b"\0" + rgba[y].tobytes() for y in range(h))

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    head = struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", head) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


def _glb(path: Path, doc: dict, blob: bytes) -> None:
    import struct

    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    blob += b"\0" * (-len(blob) % 4)
    head = struct.pack("<4sII", b"glTF", 2, 28 + len(js) + len(blob))
    path.write_bytes(
        head + struct.pack("<I4s", len(js), b"JSON") + js + struct.pack("<I4s", len(blob), b"BIN\0") + blob
    )


def _read_glb(path: Path) -> tuple[dict, bytes]:
    import struct

    data = path.read_bytes()
    n = struct.unpack_from("<I", data, 12)[0]
    return json.loads(data[20 : 20 + n]), data[28 + n :]


TEXTURE_EXT = {
    "format": "prtkit-texture-bake",
    "version": 2,
    "meta": {"nested": [1, 2, {"a": None}]},
    "texture_size": [2, 2],
}


def _texture_transfer_glb(path: Path) -> list[bytes]:
    """A triangle whose material's PRTKIT_texture_transfer references three PNG textures (the first and the last
    alike) used by no other slot, on TEXCOORD_0 and TEXCOORD_1; the PNGs of its entries, in order."""
    rng = np.random.default_rng(7)
    pngs = [_png(rng.integers(0, 256, (2, 2, 4), dtype=np.uint8)) for _ in range(2)]
    pngs.append(pngs[0])
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    uv = np.array([[0, 0], [1, 0], [0, 1]], np.float32)
    arrays = [pos.tobytes(), uv.tobytes(), (uv * 0.5).tobytes(), np.arange(3, dtype=np.uint16).tobytes() + b"\0\0"]
    blob, views = b"", []
    for data in arrays + pngs:
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)})
        blob += data + b"\0" * (-len(data) % 4)
    accessors = [
        {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
        {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"},
        {"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC2"},
        {"bufferView": 3, "componentType": 5123, "count": 3, "type": "SCALAR"},
    ]
    views[3]["byteLength"] = 6
    entries = [
        {"index": 0, "texCoord": 0, "channel": 0, "coefficients": [0, 1, 2, 3], "scale": [1, 2, 3, 4],
         "offset": [0, -1, -2, -3]},
        {"index": 1, "texCoord": 1, "channel": 1, "coefficients": [4, 5, 6, 7], "scale": [0.5] * 4,
         "offset": [0.25] * 4, "extensions": {"KHR_texture_transform": {"scale": [2, 2]}}},
        {"index": 2, "texCoord": 0, "channel": 2, "coefficients": [8, -1, -1, -1], "scale": [1] * 4, "offset": [0] * 4},
    ]  # fmt: skip
    doc = {
        "asset": {"version": "2.0"},
        "extensionsUsed": ["PRTKIT_texture_transfer", "KHR_texture_transform"],
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1, "TEXCOORD_1": 2}, "indices": 3,
                                    "material": 0}]}],
        "materials": [{"name": "prtkit-texture", "extensions": {"PRTKIT_texture_transfer": {**TEXTURE_EXT,
                                                                                          "textures": entries}}}],
        "textures": [{"source": i} for i in range(3)],
        "images": [{"bufferView": 4 + i, "mimeType": "image/png"} for i in range(3)],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(blob)}],
    }  # fmt: skip
    _glb(path, doc, blob)
    return pngs


def _entry_pngs(path: Path) -> tuple[dict, list[bytes]]:
    """(PRTKIT_texture_transfer of material 0, the PNG bytes each of its entries points at)."""
    doc, blob = _read_glb(path)
    ext = doc["materials"][0]["extensions"]["PRTKIT_texture_transfer"]
    out = []
    for e in ext["textures"]:
        view = doc["bufferViews"][doc["images"][doc["textures"][e["index"]]["source"]]["bufferView"]]
        out.append(blob[view.get("byteOffset", 0) : view.get("byteOffset", 0) + view["byteLength"]])
    return ext, out


def test_texture_transfer_extension_keeps_its_textures(tmp_path):
    """PRTKIT_texture_transfer (a material extension: {"textures": [textureInfo, ...], ...}) through copy, prune
    and dedup with the config: every entry still points at its image, its other keys and the extension's are
    kept verbatim, prune keeps the TEXCOORD_n the entries use and dedup makes the two alike one texture.
    Without the config, prune drops the extension and the textures with it."""
    src = tmp_path / "tex.glb"
    pngs = _texture_transfer_glb(src)
    doc0, _ = _read_glb(src)
    want = doc0["materials"][0]["extensions"]["PRTKIT_texture_transfer"]
    tools = ["copy", "prune", "dedup"]
    _run_many([[t, src, tmp_path / f"{t}.glb"] for t in tools], tmp_path)
    for t in tools:
        ext, got = _entry_pngs(tmp_path / f"{t}.glb")
        assert got == pngs, t
        assert {k: v for k, v in ext.items() if k != "textures"} == TEXTURE_EXT, t
        for a, b in zip(want["textures"], ext["textures"], strict=True):
            assert {k: v for k, v in a.items() if k != "index"} == {k: v for k, v in b.items() if k != "index"}, t
        doc, _ = _read_glb(tmp_path / f"{t}.glb")
        assert {"TEXCOORD_0", "TEXCOORD_1"} <= set(doc["meshes"][0]["primitives"][0]["attributes"]), t
        indices = [e["index"] for e in ext["textures"]]
        if t == "dedup":
            assert len(doc["images"]) == 2 and indices[0] == indices[2] != indices[1], indices
        else:
            assert len(doc["images"]) == 3 and len(set(indices)) == 3, indices
    _run_many([["prune", src, tmp_path / "bare.glb"]], tmp_path, config=False)
    doc, _ = _read_glb(tmp_path / "bare.glb")
    assert not doc.get("images") and "extensions" not in doc["materials"][0]


def test_tool_outputs_pass_the_khronos_validator(matrix):
    """What the tools write with prtkit's extensions is valid glTF: no error, no warning (the validator does not
    know the extensions: UNSUPPORTED_EXTENSION, and UNUSED_OBJECT for the data only they use, both infos)."""
    from gltf_validator import validate

    _, out = matrix
    files = [out[k, t] for k in ("wavelet8", "texture") for t in TOOLS]
    for f, r in validate(files).items():
        assert r["errors"] == 0 and r["warnings"] == 0, (f, r)
        assert set(r["codes"]) <= {"UNSUPPORTED_EXTENSION", "UNUSED_OBJECT"}, (f, r)


def test_draco_too_coarse_for_16_bit_cpca_weights_is_refused_naming_draco(tmp_path):
    """8-bit CPCA weights come back from Draco's 12-bit quantisation within 0.031 and are rounded (the matrix);
    16-bit ones spread over a step of 16: refused in one line naming Draco, never rounded to wrong integers."""
    from prtkit.errors import InputError
    from prtkit.kinds.sh.compressed import compress_bake

    src, dst = tmp_path / "cpca16.glb", tmp_path / "cpca16_draco.glb"
    save_bake(src, compress_bake(_unwelded_sh(), clusters=3, pca=5, bits=16, seed=0))
    _run_many([["draco", src, dst]], tmp_path)
    with pytest.raises(InputError, match="quantised by KHR_draco_mesh_compression too coarsely"):
        load_any(dst)
    line = _refused_by_cli(dst, tmp_path, "KHR_draco_mesh_compression")
    assert "cpca16_draco.glb" in line
