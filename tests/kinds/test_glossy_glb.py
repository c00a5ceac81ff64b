"""Quantised dense transfer in .glb bakes (prtkit.kinds.sh.glossy_glb): normalized 16/8-bit VEC4 attributes.

The reference is the float bake itself: every value read back (Python's load_glb, the viewer's bake_glb.js)
must lie within half a quantisation step of the float32 value, the step computed here from the float data's
own per-value range ((max - min) / 2 / qmax), and the error must be of that size (so a reader that ignores the
scale, the offset or the normalisation fails).  The files pass the Khronos validator; the renderer draws the
quantised bake within the propagated error of the float one.
"""

from __future__ import annotations

import json
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

from gltf_validator import validate
from hostile import assert_refused, run_prtkit
from meshes import icosphere
from prtkit.errors import InputError
from prtkit.kinds.registry import load_any_bake
from prtkit.kinds.sh.build import bake_mesh
from prtkit.kinds.sh.glb import load_glb, save_glb
from prtkit.kinds.sh.model import Bake
from prtkit.transfer import BakeOptions, GlossyMaterial

ROOT = Path(__file__).resolve().parents[2]
VIEWER = ROOT / "viewer"


@pytest.fixture(scope="module")
def glossy() -> Bake:
    m = icosphere(1)
    mat = GlossyMaterial(lobe="phong", exponent=8.0, diffuse=(0.4, 0.4, 0.4), specular=(0.5, 0.5, 0.5))
    return bake_mesh(m, BakeOptions(mode="shadowed", order=3, rays=32, channels=3), material=mat)


def _half_step(flat: np.ndarray, bits: int) -> np.ndarray:
    """Half a quantisation step per value index: the range of the float data over the vertices / (2 qmax)."""
    qmax = 2 ** (bits - 1) - 1
    return (flat.max(0) - flat.min(0)) / 2 / qmax / 2


def _doc(path: Path) -> dict:
    data = path.read_bytes()
    n = struct.unpack_from("<I", data, 12)[0]
    return json.loads(data[20 : 20 + n])


def _write_doc(path: Path, src: Path, doc: dict) -> None:
    data = src.read_bytes()
    n = struct.unpack_from("<I", data, 12)[0]
    js = json.dumps(doc).encode()
    js += b" " * ((-len(js)) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js + data[20 + n :]
    path.write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)


@pytest.mark.parametrize("bits", [16, 8])
def test_quantised_glossy_reads_back_within_half_a_step(tmp_path, glossy, bits):
    out = tmp_path / f"g{bits}.glb"
    save_glb(out, glossy, transfer_bits=bits)
    back = load_glb(out)
    want = glossy.transfer.reshape(len(glossy.transfer), -1).astype(np.float64)
    got = back.transfer.reshape(len(back.transfer), -1).astype(np.float64)
    bound = _half_step(want, bits) * (1 + 1e-4) + 4e-7 * np.abs(want).max(0)
    err = np.abs(got - want)
    assert np.all(err <= bound), float((err - bound).max())
    # The error is of the size of the step (it is quantised, and with the right scale): at most a third
    # of the columns could be exact by chance on 42 vertices.
    assert err.max() > 0.2 * bound.max()
    assert back.transfer.shape == glossy.transfer.shape and back.meta["material"] == glossy.meta["material"]
    doc = _doc(out)
    acc = doc["accessors"]
    attrs = doc["meshes"][0]["primitives"][0]["attributes"]
    kinds = {acc[attrs[a]]["componentType"] for a in doc["meshes"][0]["extras"]["prtkit"]["sets"]["shadowed"]}
    assert kinds == {5122 if bits == 16 else 5120}
    assert all(acc[attrs[a]].get("normalized") for a in doc["meshes"][0]["extras"]["prtkit"]["sets"]["shadowed"])


def test_sizes_and_auto(tmp_path, glossy, monkeypatch):
    import prtkit.kinds.sh.glossy_glb as q

    sizes = {}
    for bits in (32, 16, 8):
        save_glb(tmp_path / f"{bits}.glb", glossy, transfer_bits=bits)
        data = (tmp_path / f"{bits}.glb").read_bytes()
        sizes[bits] = len(data) - 28 - struct.unpack_from("<I", data, 12)[0]  # the BIN chunk
    v, d = len(glossy.transfer), glossy.transfer[0].size
    transfer = v * -(-d // 4) * 4 * 4  # the float32 transfer in bytes, each vertex zero padded to whole VEC4s
    assert sizes[32] - sizes[16] == transfer / 2
    assert sizes[32] - sizes[8] == 3 * transfer / 4
    # auto: a small glossy bake stays float (exact), one over the threshold is 16-bit; diffuse stays float.
    save_glb(tmp_path / "auto.glb", glossy)
    assert "quantization" not in _doc(tmp_path / "auto.glb")["meshes"][0]["extras"]["prtkit"]
    monkeypatch.setattr(q, "AUTO_QUANTIZE_BYTES", v * d * 4 - 1)
    save_glb(tmp_path / "auto16.glb", glossy)
    assert _doc(tmp_path / "auto16.glb")["meshes"][0]["extras"]["prtkit"]["quantization"]["shadowed"]["bits"] == 16
    assert q.resolve_transfer_bits("auto", 10**6, 16, matrix=False) == 32


def test_diffuse_sets_quantise_too(tmp_path):
    m = icosphere(1)
    rng = np.random.default_rng(3)
    t = rng.normal(size=(m.n_vertices, 3, 9)).astype(np.float32)
    extra = (t * 0.5 + 1).astype(np.float32)
    b = Bake(m.positions, m.normals, m.faces, t, 3, "shadowed", {"shadowed": t, "unshadowed": extra}, {})
    save_glb(tmp_path / "d.glb", b, transfer_bits=16)
    back = load_glb(tmp_path / "d.glb")
    for name, want in (("shadowed", t), ("unshadowed", extra)):
        w = want.reshape(len(want), -1).astype(np.float64)
        got = back.sets[name].reshape(len(want), -1)
        assert np.all(np.abs(got - w) <= _half_step(w, 16) * (1 + 1e-4) + 1e-6)


def test_cli_flag_and_refusals(tmp_path):
    import trimesh

    mesh = tmp_path / "ico.ply"
    trimesh.creation.icosphere(subdivisions=1).export(mesh)
    common = ["--rays", "16", "--seed", "0", "--threads", "1", "--quiet", "--material", "glossy", "--order", "3"]
    r = run_prtkit(["bake", mesh, "-o", tmp_path / "g8.glb", "--glb-bits", "8", *common])
    assert r.returncode == 0, r.stderr
    r = run_prtkit(["bake", mesh, "-o", tmp_path / "g.npz", *common])
    assert r.returncode == 0, r.stderr
    a, b = load_any_bake(tmp_path / "g.npz"), load_any_bake(tmp_path / "g8.glb")
    assert isinstance(b, Bake)
    w = a.transfer.reshape(len(a.transfer), -1).astype(np.float64)
    assert np.all(np.abs(b.transfer.reshape(len(w), -1) - w) <= _half_step(w, 8) * (1 + 1e-4) + 1e-6)
    assert _doc(tmp_path / "g8.glb")["meshes"][0]["extras"]["prtkit"]["quantization"]["shadowed"]["bits"] == 8
    r = run_prtkit(["bake", mesh, "-o", tmp_path / "x.npz", "--glb-bits", "16", *common])
    assert_refused(r, tmp_path, [tmp_path / "x.npz"], "--glb-bits 16 applies to one -o OUT.glb")
    r = run_prtkit(["bake", mesh, "--out-dir", tmp_path / "batch", "--glb-bits", "8", *common])
    assert_refused(r, tmp_path, [tmp_path / "batch"], "--glb-bits 8 applies to one -o OUT.glb")


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda q: q.update(bits=12), "bits 12"),
        (lambda q: q.update(scale=q["scale"][:-1]), "scales"),
        (lambda q: q.update(offset=["x"] * len(q["offset"])), "list of numbers"),
        (lambda q: q["scale"].__setitem__(0, -1.0), "negative"),
        (lambda q: q["scale"].__setitem__(0, 1e300), "float32"),
    ],
)
def test_malformed_quantization_is_one_line(tmp_path, glossy, edit, match):
    save_glb(tmp_path / "g.glb", glossy, transfer_bits=16)
    doc = _doc(tmp_path / "g.glb")
    edit(doc["meshes"][0]["extras"]["prtkit"]["quantization"]["shadowed"])
    _write_doc(tmp_path / "bad.glb", tmp_path / "g.glb", doc)
    with pytest.raises(InputError, match=match):
        load_glb(tmp_path / "bad.glb")


def test_float_attributes_listed_as_quantised_are_refused(tmp_path, glossy):
    save_glb(tmp_path / "f.glb", glossy.__class__(**{**vars(glossy), "transfer": glossy.transfer * 3}))
    doc = _doc(tmp_path / "f.glb")
    d = glossy.transfer[0].size
    doc["meshes"][0]["extras"]["prtkit"]["quantization"] = {
        "shadowed": {"bits": 16, "scale": [1.0] * d, "offset": [0.0] * d}
    }
    _write_doc(tmp_path / "bad.glb", tmp_path / "f.glb", doc)
    with pytest.raises(InputError, match="not normalized"):
        load_glb(tmp_path / "bad.glb")


READ = """
import { readFileSync } from "node:fs";
import { readBake, setValues } from "../src/kinds/sh/bake_glb.js";
const out = {};
for (const f of process.argv.slice(2)) {
  const b = readFileSync(f);
  const bake = await readBake(b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength), f);
  out[f] = Array.from(setValues(bake, bake.meta.mode));
}
console.log(JSON.stringify(out));
"""


def _node_script(tmp_path, name: str, text: str, files: list[Path], module: str) -> dict:
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed")
    if not (VIEWER / "node_modules" / module).is_dir():
        pytest.skip(f"viewer/node_modules/{module} is missing (cd viewer && npm ci)")
    script = VIEWER / "tests" / f".{name}_{tmp_path.name}.mjs"
    try:
        script.write_text(text)
        res = subprocess.run(
            [node, str(script), *map(str, files)], capture_output=True, text=True, cwd=VIEWER, timeout=120
        )
    finally:
        script.unlink(missing_ok=True)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout)


def test_khronos_validator_accepts_quantised_bakes(tmp_path, glossy):
    files = []
    for bits in (16, 8):
        files.append(tmp_path / f"g{bits}.glb")
        save_glb(files[-1], glossy, transfer_bits=bits)
    report = validate(files)
    for f, r in report.items():
        assert r["errors"] == 0 and r["warnings"] == 0 and "UNUSED_OBJECT" not in r["codes"], (f, r)


def test_viewer_reads_quantised_sets_within_half_a_step(tmp_path, glossy):
    files = []
    for bits in (16, 8):
        files.append(tmp_path / f"g{bits}.glb")
        save_glb(files[-1], glossy, transfer_bits=bits)
    got = _node_script(tmp_path, "read_quant", READ, files, "three")
    want = glossy.transfer.reshape(len(glossy.transfer), -1).astype(np.float64)
    for f, bits in zip(files, (16, 8), strict=True):
        v = np.asarray(got[str(f)]).reshape(want.shape)
        bound = _half_step(want, bits) * (1 + 1e-4) + 4e-7 * np.abs(want).max(0)
        err = np.abs(v - want)
        assert np.all(err <= bound) and err.max() > 0.2 * bound.max(), f


def test_renderer_draws_the_quantised_bake(tmp_path, glossy):
    """prtkit render's GPU path (upload_bake: GlossyPrtMesh) of the 16-bit file against that of the float bake:
    linear pixels agree to the propagated quantisation error, far below the 8-bit display step."""
    from prtkit.runtimes.gl import OffscreenRenderer, orbit_camera, upload_bake

    save_glb(tmp_path / "g16.glb", glossy, transfer_bits=16)
    save_glb(tmp_path / "g8.glb", glossy, transfer_bits=8)
    rng = np.random.default_rng(5)
    light = rng.normal(size=(9, 3)) * 0.3
    light[0] += 2.0
    try:
        r = OffscreenRenderer(64, 64, samples=0)
    except Exception as exc:  # noqa: BLE001 - no GL context on this machine
        pytest.skip(f"no offscreen GL context: {exc}")
    with r:
        cam = orbit_camera(glossy.positions, 64, 64, yaw=30, pitch=20)
        imgs = [
            r.render(upload_bake(r, b), light, cam, linear=True, background=(0, 0, 0))
            for b in (glossy, load_glb(tmp_path / "g16.glb"), load_glb(tmp_path / "g8.glb"))
        ]
    ref, q16, q8 = imgs
    assert (ref.max(2) > 0).mean() > 0.2
    peak = ref.max()
    e16, e8 = np.abs(q16 - ref).max(), np.abs(q8 - ref).max()
    assert e16 < 1e-3 * peak and e8 < 0.05 * peak
    assert e8 > 4 * e16 > 0  # the error follows the step: 8-bit steps are 258 times larger
