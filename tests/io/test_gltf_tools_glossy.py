"""A glossy wavelet bake's .glb through every common glTF-Transform command, with prtkit's extensions (issue 27).

The file (docs/format-bake.md, "Glossy wavelet bakes as .glb") carries two primitive extensions:
``PRTKIT_wavelet_transfer`` (the V R sparse rows) and ``PRTKIT_wavelet_glossy`` (the factored BRDF: plain JSON
and the accessors ``brdfView`` / ``brdfLight``).  Each command of the real glTF-Transform CLI (npm
@gltf-transform/cli 4.5.1, viewer/node_modules) runs with ``--config viewer/gltf-transform/gltf-transform.config.mjs``
(viewer/gltf-transform/prtkit-extensions.mjs) through viewer/gltf-transform/run-many.mjs, as in
tests/io/test_gltf_tools_matrix.py.  The rule: ``prtkit relight --view`` of the rewritten file equals that of the
original, vertex by vertex (matched by position), or the file is refused in one line with exit != 0; never a
different result with exit 0.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import children
from prtkit.cli import main
from prtkit.kinds.registry import load_any, save_bake

ROOT = Path(__file__).resolve().parents[2]
VIEWER = ROOT / "viewer"
CLI = VIEWER / "node_modules/@gltf-transform/cli/bin/cli.js"
CONFIG = VIEWER / "gltf-transform/gltf-transform.config.mjs"
RUN_MANY = VIEWER / "gltf-transform/run-many.mjs"
TOOLS = ["copy", "prune", "dedup", "weld", "draco", "meshopt", "quantize", "reorder"]
#: The tools that change no value (weld and reorder renumber the vertices).
LOSSLESS = {"copy", "prune", "dedup", "weld", "reorder"}
#: glTF-Transform 4.5.1's default position bits (Draco, quantize).
POSITION_BITS = 14
#: A vertex's frame is built from its normal alone (Duff et al. 2017, a seam at n.z = 0): a quantised NORMAL whose
#: tiny negative n.z rounds to 0 would land on the other side of the seam (22 % off there), so the file keeps the
#: frames' normals beside it (``frameNormals``) and the readers build the frames from those.
EYE = "0.3,2,4"
#: The keys of PRTKIT_wavelet_glossy that are accessor indices (a tool may renumber them).
ACCESSORS = ("brdfView", "brdfLight", "frameNormals")


def _node():
    node = shutil.which("node")
    if node is None or not CLI.is_file():
        pytest.skip(f"node or {CLI.relative_to(ROOT)} is missing (cd viewer && npm ci)")
    return node


def _run_many(jobs, d: Path, config: Path | None = CONFIG):
    """Run glTF-Transform commands [[command, in, out], ...] in one node process; assert each succeeded."""
    (d / "jobs.json").write_text(json.dumps([[str(a) for a in job] for job in jobs]))
    extra = [] if config is None else ["--config", str(config)]
    args = [_node(), str(RUN_MANY), *extra, str(d / "jobs.json"), str(d / "results.json")]
    proc = children.start(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=VIEWER)
    try:
        _, err = proc.communicate(timeout=300)
    finally:
        children.kill(proc)
    assert proc.returncode == 0, err[-3000:]
    results = json.loads((d / "results.json").read_text())
    bad = [(job, r["error"]) for job, r in zip(jobs, results, strict=True) if not r["ok"]]
    assert not bad, bad


def _glossy_bake():
    """A shadowed glossy wavelet bake (phong:20, a diffuse row, K = 3, M = 8, 4 x 4 cube) of an icosphere moved off
    the unit cube, whose faces share no vertex: each corner a copy of its vertex (position, normal, rows), so that
    weld has corners to merge were it not for ``_prtkit_vertex``."""
    from meshes import icosphere
    from prtkit.kinds.wavelet.glb_transfer import follow_vertices
    from prtkit.kinds.wavelet_glossy import bake_wavelet_glossy_mesh
    from prtkit.transfer import BakeOptions

    m = icosphere(1, radius=2.5, center=(1.0, -3.0, 0.5))
    opts = BakeOptions(mode="shadowed", quiet=True, threads=1)
    b = bake_wavelet_glossy_mesh(m, opts, lobe="phong:20", diffuse=(0.3, 0.2, 0.1), specular=(0.6, 0.7, 0.8),
                                 brdf_terms=3, brdf_resolution=8, cube_size=4, rays=32, bits=8)  # fmt: skip
    idx, r = m.faces.reshape(-1), b.rows_per_vertex
    rows = follow_vertices(b.transfer, (idx[:, None] * r + np.arange(r)).reshape(-1), Path("glossy.glb"))
    faces = np.arange(idx.size, dtype=np.int64).reshape(-1, 3)
    return dataclasses.replace(b, positions=b.positions[idx], normals=b.normals[idx], faces=faces, transfer=rows)


@pytest.fixture(scope="module")
def glossy(tmp_path_factory):
    """(the bake's .glb, {tool: the .glb the tool wrote with the config})."""
    d = tmp_path_factory.mktemp("glossy")
    src = d / "glossy.glb"
    save_bake(src, _glossy_bake())
    out = {t: d / f"glossy_{t}.glb" for t in TOOLS}
    _run_many([[t, src, out[t]] for t in TOOLS], d)
    return src, out


def _relight(f: Path, tmp: Path) -> np.ndarray:
    """``prtkit relight F --light venice_sunset --view 0.3,2,4`` (the CLI's main): the per-vertex radiance."""
    out = tmp / f"{f.stem}.npz"
    assert main(["relight", str(f), "--light", "venice_sunset", "--view", EYE, "-o", str(out), "--quiet"]) == 0
    return np.load(out)["radiance"]


def _glossy_extension(f: Path) -> dict:
    import pygltflib

    return pygltflib.GLTF2().load(str(f)).meshes[0].primitives[0].extensions["PRTKIT_wavelet_glossy"]


def _nearest(src, dst, tol):
    """Index into ``dst`` of the nearest point of each of ``src``, asserted within ``tol``."""
    from scipy.spatial import cKDTree

    dist, idx = cKDTree(dst).query(src)
    assert dist.max() <= tol, dist.max()
    return idx


def _compare(src: Path, dst: Path, tool: str, tmp: Path):
    """(the original's radiance at each vertex of ``dst``, ``dst``'s, the original bake, ``dst``'s bake, matches)."""
    a, b = load_any(src), load_any(dst)
    want, got = _relight(src, tmp), _relight(dst, tmp)
    tol = 0.0 if tool in LOSSLESS else float(np.ptp(a.positions, axis=0).max()) / (2**POSITION_BITS - 1) * 2
    _nearest(a.positions, b.positions, tol + 1e-6)  # every original vertex is still there
    idx = _nearest(b.positions, a.positions, tol + 1e-6)
    return want[idx], got, a, b, idx


@pytest.mark.parametrize("tool", TOOLS)
def test_glossy_wavelet_through_tool(glossy, tool, tmp_path):
    """prtkit relight --view of the rewritten file is the original's at each vertex: exactly for a lossless tool;
    where the tool quantises positions and normals (Draco, meshopt, quantize), within 1e-4 of the peak when the
    file keeps its frames' normals (``frameNormals``; only the view direction moves with the position).
    The BRDF (tables, singular values, colours) and the rows come back bit for bit."""
    src, out = glossy
    assert "frameNormals" in _glossy_extension(src)  # the frames' normals beside the quantised NORMAL
    want, got, a, b, idx = _compare(src, out[tool], tool, tmp_path)
    peak = float(np.abs(want).max())
    assert peak > 0.05  # never a comparison of zeros
    for f in ("view_table", "light_table", "sigma"):
        assert np.array_equal(getattr(a.brdf, f), getattr(b.brdf, f)), f
    assert (a.diffuse, a.specular, a.diffuse_row, a.rows_per_vertex) == (
        b.diffuse, b.specular, b.diffuse_row, b.rows_per_vertex)  # fmt: skip
    r = a.rows_per_vertex
    rows = (idx[:, None] * r + np.arange(r)).reshape(-1)
    np.testing.assert_array_equal(b.transfer.to_dense(), a.transfer.to_dense()[rows])
    if tool == "weld":
        assert len(b.positions) == len(a.positions)  # _prtkit_vertex keeps every copy apart
    # Quantised positions move the view direction a little; exact frames leave nothing else to move.
    tol = 1e-6 * peak if tool in LOSSLESS else 1e-4 * peak
    err = float(np.abs(got - want).max())
    assert err <= tol, (tool, err, peak)


@pytest.mark.parametrize("tool", ["draco", "meshopt", "quantize"])
def test_lossy_tools_off_the_seam(glossy, tool, tmp_path):
    """Where the quantised normal stays on its side of the frames' seam (n.z = 0), the relit value is within 3 %
    of the peak (the known gap above is the seam's vertices alone)."""
    src, out = glossy
    want, got, a, b, idx = _compare(src, out[tool], tool, tmp_path)
    same_side = (a.normals[idx, 2] >= 0) == (b.normals[:, 2] >= 0)
    assert same_side.mean() > 0.9
    err = float(np.abs(got - want)[same_side].max())
    assert err <= 0.03 * float(np.abs(want).max()), (tool, err)


def test_json_and_tables_kept_verbatim(glossy):
    """PRTKIT_wavelet_glossy's keys come back verbatim from every tool and its two accessors hold the tables'
    float32 bytes (prune keeps them, dedup may share them, meshopt compresses them losslessly)."""
    import pygltflib

    src, out = glossy
    g0 = pygltflib.GLTF2().load(str(src))
    ge0 = g0.meshes[0].primitives[0].extensions["PRTKIT_wavelet_glossy"]
    brdf = load_any(src).brdf
    for tool, f in out.items():
        g = pygltflib.GLTF2().load(str(f))
        assert "PRTKIT_wavelet_glossy" in g.extensionsUsed, tool
        ge = g.meshes[0].primitives[0].extensions["PRTKIT_wavelet_glossy"]
        keys = [k for k in ge0 if k not in ACCESSORS]
        assert set(ge) == set(ge0) and {k: ge[k] for k in keys} == {k: ge0[k] for k in keys}, tool
        for name in ("brdfView", "brdfLight"):
            acc = g.accessors[ge[name]]
            assert (acc.type, acc.componentType, acc.count) == ("SCALAR", 5126, brdf.view_table.size), tool
            view = g.bufferViews[acc.bufferView]
            if "EXT_meshopt_compression" in (view.extensions or {}):
                continue  # compressed: test_glossy_wavelet_through_tool compares what prtkit decodes
            raw = np.frombuffer(g.binary_blob(), "<f4", acc.count, (view.byteOffset or 0) + (acc.byteOffset or 0))
            table = brdf.view_table if name == "brdfView" else brdf.light_table
            np.testing.assert_array_equal(raw, table.reshape(-1), err_msg=f"{tool} {name}")


def test_tool_outputs_pass_the_khronos_validator(glossy):
    """No error, no warning (the validator does not know the extensions: UNSUPPORTED_EXTENSION, and UNUSED_OBJECT
    for the accessors only they use, both infos)."""
    from gltf_validator import validate

    _, out = glossy
    for f, r in validate(list(out.values())).items():
        assert r["errors"] == 0 and r["warnings"] == 0, (f, r)
        assert set(r["codes"]) <= {"UNSUPPORTED_EXTENSION", "UNUSED_OBJECT"}, (f, r)


TRANSFER_ONLY = """
import { ALL_EXTENSIONS } from "@gltf-transform/extensions";
import { PrtkitWaveletTransfer } from "./prtkit-extensions.mjs";
export default { extensions: [...ALL_EXTENSIONS, PrtkitWaveletTransfer] };
"""


@pytest.mark.parametrize("config", ["none", "transfer-only"])
def test_a_tool_that_drops_an_extension_is_refused(glossy, tmp_path, capsys, config):
    """Without the config (both extensions dropped) or with a config that knows PRTKIT_wavelet_transfer only
    (prtkit's before PRTKIT_wavelet_glossy): `prtkit relight --view` exits 1 with one line naming the file and the
    missing extension, and writes nothing."""
    src, _ = glossy
    dst = tmp_path / "dropped.glb"
    cfg = None
    if config == "transfer-only":
        cfg = VIEWER / "gltf-transform" / f".transfer_only_{abs(hash(str(tmp_path)))}.mjs"
        cfg.write_text(TRANSFER_ONLY)
    try:
        _run_many([["prune", src, dst]], tmp_path, config=cfg)
    finally:
        if cfg is not None:
            cfg.unlink(missing_ok=True)
    capsys.readouterr()
    r = tmp_path / "r.npz"
    rc = main(["relight", str(dst), "--light", "venice_sunset", "--view", EYE, "-o", str(r), "--quiet"])
    err = capsys.readouterr().err
    missing = "PRTKIT_wavelet_transfer" if config == "none" else "PRTKIT_wavelet_glossy"
    assert rc != 0 and not r.exists(), (rc, err)
    assert err.count("\n") == 1 and err.startswith(f"prtkit: error: {dst}: glossy wavelet data missing"), err
    assert f"no {missing} extension" in err and "--config" in err, err
