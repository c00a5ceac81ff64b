"""Texture bakes that engines read (issue 24): the transfer as real glTF textures with the material extension
PRTKIT_texture_transfer, and ``prtkit relight -o X.ktx2``; checked by readers that are not prtkit's.

* the Khronos glTF validator on the .glb;
* three.js's GLTFLoader in headless Chromium: the transfer textures found through ``textures`` / ``images``
  (bufferView + mimeType), decoded by the browser (8 bits), dequantised with the extension's scale and
  offset, against the .npz texels;
* three.js's KTX2Loader (in the same page) and npm ``ktx-parse`` (node) on ``relight -o lightmap.ktx2``;
* prtkit's own reader: the quantisation bound (half a 16-bit step) and the relit error it implies;
* the old layout (half-float PNG data URIs in extras, written here by a private copy of the old writer)
  still read by prtkit and by the viewer.
"""

from __future__ import annotations

import base64
import json
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

from gltf_validator import validate
from meshes import icosphere
from prtkit.cli import main
from prtkit.errors import InputError
from prtkit.geometry import finish_mesh
from prtkit.kinds.registry import kind_of
from prtkit.kinds.texture.glb import load_texture_glb, save_texture_glb
from prtkit.kinds.texture.model import (
    bake_texture_mesh,
    lightmap,
    load_texture_npz,
    relight_texture_bake,
    save_texture_npz,
    transfer_image,
)
from prtkit.lights.io import save_light
from prtkit.transfer import BakeOptions

ROOT = Path(__file__).resolve().parents[2]
VIEWER = ROOT / "viewer"
THREE = VIEWER / "node_modules" / "three"
CHROMIUM = Path("/usr/bin/chromium")
NODE = shutil.which("node")
EXT = "PRTKIT_texture_transfer"

needs_node = pytest.mark.skipif(
    NODE is None or not THREE.is_dir(), reason="needs node and viewer/node_modules (cd viewer && npm ci)"
)
needs_chromium = pytest.mark.skipif(
    NODE is None or not CHROMIUM.exists() or not (VIEWER / "node_modules" / "playwright-core").is_dir(),
    reason="needs node, /usr/bin/chromium and viewer/node_modules/playwright-core",
)


@pytest.fixture(scope="module")
def baked(tmp_path_factory):
    """A 32 x 32, order-3, three-channel bake of an icosphere under a blocker (.npz and .glb), a light, and
    ``prtkit relight -o .ktx2`` of both files."""
    d = tmp_path_factory.mktemp("lightmaps")
    ico = icosphere(1, 1.0)
    mesh = finish_mesh("ico", ico.positions, ico.faces)
    opt = BakeOptions(mode="interreflected", bounces=1, order=3, rays=16, channels=3, seed=0)
    bake = bake_texture_mesh(mesh, 32, opt, albedo=(0.9, 0.6, 0.3), blockers=[icosphere(1, 0.4, (0, 1.3, 0))])
    save_texture_npz(d / "t.npz", bake)
    save_texture_glb(d / "t.glb", bake)
    light = np.random.default_rng(1).uniform(-0.3, 1.0, size=(9, 3))
    light[0] = [1.6, 1.2, 0.9]
    save_light(d / "light.json", light)
    for src in ("t.npz", "t.glb"):
        assert (
            main(["relight", str(d / src), "--light", str(d / "light.json"), "-o", str(d / f"{src}.ktx2"), "-q"]) == 0
        )
    return d, load_texture_npz(d / "t.npz"), light


def _glb(path: Path) -> tuple[dict, bytearray]:
    data = path.read_bytes()
    n = struct.unpack_from("<I", data, 12)[0]
    (m,) = struct.unpack_from("<I", data, 20 + n)
    return json.loads(data[20 : 20 + n]), bytearray(data[28 + n : 28 + n + m])


def _write_glb(path: Path, doc: dict, blob: bytes) -> None:
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    blob = bytes(blob) + b"\0" * (-len(blob) % 4)
    body = struct.pack("<I4s", len(text), b"JSON") + text + struct.pack("<I4s", len(blob), b"BIN\0") + blob
    path.write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body)


def _steps(ext: dict, bake) -> dict[tuple[int, int], float]:
    """{(channel, coefficient): the 16-bit step scale / 65535} of the extension's entries."""
    return {
        (e["channel"], k): e["scale"][j] / 65535
        for e in ext["textures"]
        for j, k in enumerate(e["coefficients"])
        if k >= 0
    }


# ------------------------------------------------------------------ the layout


def test_glb_has_real_textures_and_the_extension(baked):
    d, bake, _ = baked
    doc, blob = _glb(d / "t.glb")
    assert doc["extensionsUsed"] == [EXT] and "extensionsRequired" not in doc
    mat = doc["materials"][0]
    assert mat["occlusionTexture"]["index"] == 0 and mat["occlusionTexture"].get("texCoord", 0) == 0
    assert "extras" not in mat
    ext = mat["extensions"][EXT]
    assert {k: ext[k] for k in ("format", "version", "order", "channels", "encoding", "texture_size")} == {
        "format": "prtkit-texture-bake",
        "version": 2,
        "order": 3,
        "channels": 3,
        "encoding": "png16-unorm",
        "texture_size": [32, 32],
    }
    assert len(ext["textures"]) == 3 * 3  # C * ceil(9 / 4)
    for i, e in enumerate(ext["textures"]):
        ch, q = divmod(i, 3)
        assert e["texCoord"] == 0 and e["channel"] == ch
        assert e["coefficients"] == [4 * q + j if 4 * q + j < 9 else -1 for j in range(4)]
        image = doc["images"][doc["textures"][e["index"]]["source"]]
        assert image["mimeType"] == "image/png" and "uri" not in image
        view = doc["bufferViews"][image["bufferView"]]
        png = bytes(blob[view.get("byteOffset", 0) : view.get("byteOffset", 0) + view["byteLength"]])
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and png[24:26] == bytes([16, 6])  # 16-bit RGBA
    assert json.dumps(ext).count("NaN") == 0


def test_glb_passes_the_khronos_validator(baked):
    d, _, _ = baked
    r = validate([d / "t.glb"])[str(d / "t.glb")]
    assert r["errors"] == 0 and r["warnings"] == 0, r
    # What remains are infos: the validator knows no PRTKIT_ extension, so the textures only it uses are "unused".
    assert set(r["codes"]) <= {"UNSUPPORTED_EXTENSION", "UNUSED_OBJECT"}, r


def test_quantisation_error_is_within_half_a_step(baked):
    """prtkit's reader against the .npz: every value within half its 16-bit step (scale / 131070)."""
    d, bake, _ = baked
    got = load_texture_glb(d / "t.glb")
    steps = _steps(_glb(d / "t.glb")[0]["materials"][0]["extensions"][EXT], bake)
    np.testing.assert_array_equal(got.texel_index, bake.texel_index)
    ratio = 0.0
    for (ch, k), step in steps.items():
        err = np.abs(got.transfer[:, ch, k].astype(np.float64) - bake.transfer[:, ch, k])
        assert err.max() <= 0.5 * step + 1e-7, (ch, k, err.max(), step)
        ratio = max(ratio, float(err.max() / step))
    assert ratio > 0.3  # the bound is tight: values do land near half a step from the grid


def test_relit_lightmap_of_the_glb_is_within_the_quantisation_bound(baked):
    """``relight X.glb`` against the .npz's radiance: |error| <= sum_k |L_k| * step_k / 2 per colour."""
    d, bake, light = baked
    got = relight_texture_bake(load_texture_glb(d / "t.glb"), light)
    expect = relight_texture_bake(bake, light)
    steps = _steps(_glb(d / "t.glb")[0]["materials"][0]["extensions"][EXT], bake)
    for c in range(3):
        bound = sum(abs(light[k, c]) * steps[(c, k)] / 2 for k in range(9))
        err = np.abs(got[:, c].astype(np.float64) - expect[:, c]).max()
        assert err <= bound + 1e-6, (c, err, bound)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda doc, ext: ext["textures"][0].update(index=99), "texture 99 does not exist"),
        (lambda doc, ext: ext["textures"][1].update(coefficients=[0, 5, 6, 7]), "coefficient 0 is held twice"),
        (
            lambda doc, ext: ext["textures"][0].update(coefficients=[0, 1, 2, -1]),
            "no texture holds channel 0 coefficient 3",
        ),
        (lambda doc, ext: ext["textures"][0].update(scale=[1, 2, 3]), "scale must be 4 finite numbers"),
        (lambda doc, ext: ext["textures"][0].update(channel=3), "channel 3 is not one of the 3 channels"),
        (lambda doc, ext: ext["textures"].pop(), "expected 9 transfer textures, found 8"),
        (lambda doc, ext: ext.update(encoding="png16-half"), "unsupported texture bake: encoding 'png16-half'"),
        (lambda doc, ext: doc["images"][1].update(mimeType="image/jpeg"), "is not a PNG in a bufferView"),
        (lambda doc, ext: doc["bufferViews"][doc["images"][1]["bufferView"]].update(byteLength=10**7), "runs past"),
    ],
    ids=["index", "twice", "missing", "scale", "channel", "count", "encoding", "mime", "view"],
)
def test_a_broken_extension_is_refused_in_one_line(baked, tmp_path, edit, message):
    d, _, _ = baked
    doc, blob = _glb(d / "t.glb")
    edit(doc, doc["materials"][0]["extensions"][EXT])
    _write_glb(tmp_path / "bad.glb", doc, blob)
    with pytest.raises(InputError, match=message):
        load_texture_glb(tmp_path / "bad.glb")


# ------------------------------------------------------------------ three.js in Chromium

PAGE = """
await page.route("http://prtkit.test/**", async (route) => {
  const path = decodeURIComponent(new URL(route.request().url()).pathname);
  if (path === "/") return route.fulfill({ contentType: "text/html", body: cfg.html });
  const file = path.startsWith("/three/") ? join(cfg.three, path.slice(7)) : cfg.files[path.slice(1)];
  if (!file) return route.fulfill({ status: 404, body: "" });
  const type = file.endsWith(".js") ? "text/javascript" : "application/octet-stream";
  return route.fulfill({ path: file, contentType: type });
});
await page.goto("http://prtkit.test/");
res.out = await page.evaluate(async (ktxNames) => {
  const THREE = await import("three");
  const { GLTFLoader } = await import("three/addons/loaders/GLTFLoader.js");
  const { KTX2Loader } = await import("three/addons/loaders/KTX2Loader.js");
  const gltf = await new GLTFLoader().parseAsync(await (await fetch("/t.glb")).arrayBuffer(), "");
  const ext = gltf.parser.json.materials[0].extensions.PRTKIT_texture_transfer;
  // Each transfer texture as three.js loaded it (an ImageBitmap the browser decoded), read back through WebGL.
  const gl = document.createElement("canvas").getContext("webgl2");
  const textures = [];
  for (const e of ext.textures) {
    const tex = await gltf.parser.getDependency("texture", e.index);
    const img = tex.image;
    const t = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, t);
    gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, false);
    gl.pixelStorei(gl.UNPACK_COLORSPACE_CONVERSION_WEBGL, gl.NONE);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA8, gl.RGBA, gl.UNSIGNED_BYTE, img);
    const fb = gl.createFramebuffer();
    gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
    gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, t, 0);
    const px = new Uint8Array(img.width * img.height * 4);
    gl.readPixels(0, 0, img.width, img.height, gl.RGBA, gl.UNSIGNED_BYTE, px);
    textures.push({ kind: img.constructor.name, width: img.width, height: img.height, colorSpace: tex.colorSpace,
                    pixels: Array.from(px) });
  }
  const renderer = new THREE.WebGLRenderer({ canvas: document.createElement("canvas") });
  const loader = new KTX2Loader().detectSupport(renderer);
  const ktx = {};
  for (const name of ktxNames) {
    const buf = await (await fetch("/" + name)).arrayBuffer();
    const k = await new Promise((ok, bad) => loader.parse(buf, ok, bad));
    const level = k.mipmaps[0];
    ktx[name] = { format: k.format, type: k.type, colorSpace: k.colorSpace, width: level.width, height: level.height,
                  halfFloat: k.type === THREE.HalfFloatType, rgba: k.format === THREE.RGBAFormat,
                  data: Array.from(level.data) };
  }
  renderer.dispose();
  return { textures, ktx, linear: THREE.LinearSRGBColorSpace };
}, cfg.ktx);
"""

HTML = """<!doctype html><html><head><script type="importmap">
{"imports": {"three": "/three/build/three.module.js", "three/addons/": "/three/examples/jsm/"}}
</script></head><body></body></html>"""


@pytest.fixture(scope="module")
def three(baked, tmp_path_factory):
    """What three.js read of the .glb's transfer textures and of the two .ktx2 lightmaps (one page run)."""
    from browser import run_page

    d, _, _ = baked
    out = tmp_path_factory.mktemp("three")
    files = {name: str(d / name) for name in ("t.glb", "t.npz.ktx2", "t.glb.ktx2")}
    cfg = {"html": HTML, "three": str(THREE), "files": files, "ktx": ["t.npz.ktx2", "t.glb.ktx2"]}
    return run_page(PAGE, cfg, out, "texture_lightmaps", timeout=180)["out"]


@needs_chromium
def test_threejs_gltfloader_reads_the_transfer_textures(baked, three):
    """The browser's 8-bit decode of each transfer texture, with the extension's offset + scale * n / 255,
    matches the .npz texels within one 8-bit step (scale / 255) plus the file's half 16-bit step."""
    d, bake, _ = baked
    ext = _glb(d / "t.glb")[0]["materials"][0]["extensions"][EXT]
    c, r = bake.texel_index[:, 0], bake.texel_index[:, 1]
    worst = 0.0
    for e, t in zip(ext["textures"], three["textures"], strict=True):
        assert (t["kind"], t["width"], t["height"]) == ("ImageBitmap", 32, 32)
        px = np.asarray(t["pixels"], np.float64).reshape(32, 32, 4)  # rows top first, as the PNG
        for j, k in enumerate(e["coefficients"]):
            if k < 0:
                continue
            value = e["offset"][j] + e["scale"][j] * px[r, c, j] / 255
            err = np.abs(value - bake.transfer[:, e["channel"], k])
            bound = e["scale"][j] * (1 / 255 + 1 / 131070) + 1e-7
            assert err.max() <= bound, (e["channel"], k, err.max(), bound)
            worst = max(worst, float(err.max() / (e["scale"][j] / 255)))
    assert worst > 0.2, worst  # an 8-bit decode, really: errors of that size occur


@needs_chromium
@pytest.mark.parametrize("source", ["t.npz", "t.glb"])
def test_threejs_ktx2loader_reads_the_lightmap(baked, three, source):
    """``relight X -o lightmap.ktx2`` through three.js's KTX2Loader: RGBA half floats, linear, rows top first,
    equal to the .npz's lightmap within half-float rounding (and, from the .glb, the quantisation bound)."""
    d, bake, light = baked
    k = three["ktx"][f"{source}.ktx2"]
    assert k["halfFloat"] and k["rgba"] and (k["width"], k["height"]) == (32, 32), {x: k[x] for x in k if x != "data"}
    assert k["colorSpace"] == three["linear"]
    got = np.asarray(k["data"], np.uint16).view(np.float16).astype(np.float64).reshape(32, 32, 4)
    expect = lightmap(bake, relight_texture_bake(bake, light)).astype(np.float64)
    np.testing.assert_array_equal(got[..., 3], 1.0)
    tol = np.abs(expect) * 2.0**-11 + 2.0**-25  # half of a binary16 ulp (normal or subnormal)
    if source == "t.glb":
        steps = _steps(_glb(d / "t.glb")[0]["materials"][0]["extensions"][EXT], bake)
        tol = tol + np.array([sum(abs(light[i, ch]) * steps[(ch, i)] / 2 for i in range(9)) for ch in range(3)])
    err = np.abs(got[..., :3] - expect)
    assert np.all(err <= tol * 1.01 + 1e-7), (err.max(), float((err / tol).max()))


@needs_node
def test_ktx2_container_by_ktx_parse(baked):
    """npm ktx-parse (the KTX 2.0 reader glTF-Transform uses): header, DFD and key/value data as the spec has
    them for an uncompressed RGBA16F 2D texture."""
    d, bake, light = baked
    if not (VIEWER / "node_modules" / "ktx-parse").is_dir():
        pytest.skip("viewer/node_modules/ktx-parse is missing")
    script = VIEWER / "tests" / ".ktx_parse_tmp.mjs"
    script.write_text(
        'import { readFileSync } from "node:fs";\n'
        'import { read } from "ktx-parse";\n'
        "const c = read(new Uint8Array(readFileSync(process.argv[2])));\n"
        "const kv = Object.fromEntries(Object.entries(c.keyValue).map(([k, v]) =>\n"
        "  [k, typeof v === 'string' ? v : new TextDecoder().decode(v).replace(/\\0$/, '')]));\n"
        "const level = c.levels[0];\n"
        "console.log(JSON.stringify({ vkFormat: c.vkFormat, typeSize: c.typeSize, size: [c.pixelWidth,\n"
        "  c.pixelHeight, c.pixelDepth], layers: c.layerCount, faces: c.faceCount, levels: c.levels.length,\n"
        "  scheme: c.supercompressionScheme, dfd: c.dataFormatDescriptor, kv, bytes: level.levelData.byteLength,\n"
        "  first: Array.from(new Uint16Array(level.levelData.slice().buffer, 0, 4)) }));\n"
    )
    try:
        r = subprocess.run(
            [NODE or "node", str(script), str(d / "t.npz.ktx2")], capture_output=True, text=True, cwd=VIEWER
        )
    finally:
        script.unlink(missing_ok=True)
    assert r.returncode == 0, r.stderr[-2000:]
    c = json.loads(r.stdout)
    assert (c["vkFormat"], c["typeSize"], c["size"], c["layers"], c["faces"], c["levels"], c["scheme"]) == (
        97,
        2,
        [32, 32, 0],
        0,
        1,
        1,
        0,
    )
    (dfd,) = c["dfd"]
    assert (dfd["vendorId"], dfd["descriptorType"], dfd["versionNumber"]) == (0, 0, 2)
    assert (dfd["colorModel"], dfd["colorPrimaries"], dfd["transferFunction"], dfd["flags"]) == (1, 1, 1, 0)
    assert dfd["bytesPlane"][:1] == [8] and dfd["texelBlockDimension"] == [0, 0, 0, 0]
    for i, (s, channel) in enumerate(zip(dfd["samples"], (0, 1, 2, 15), strict=True)):
        assert (s["bitOffset"], s["bitLength"], s["channelType"]) == (16 * i, 15, 0xC0 | channel)
        assert struct.pack("<i", s["sampleLower"]) == struct.pack("<f", -1.0)
        assert struct.pack("<i", s["sampleUpper"]) == struct.pack("<f", 1.0)
    assert c["kv"]["KTXorientation"] == "rd" and c["kv"]["KTXwriter"].startswith("prtkit")
    assert c["bytes"] == 32 * 32 * 8
    expect = lightmap(bake, relight_texture_bake(bake, light))[0, 0]
    np.testing.assert_array_equal(np.asarray(c["first"], np.uint16).view(np.float16)[:3], expect.astype(np.float16))


def test_ktx2_refuses_what_half_floats_cannot_hold(baked, tmp_path):
    d, bake, _ = baked
    save_light(tmp_path / "bright.json", np.full((9, 3), 1e6))
    out = tmp_path / "lm.ktx2"
    from hostile import assert_refused, run_prtkit

    r = run_prtkit(["relight", d / "t.npz", "--light", tmp_path / "bright.json", "-o", out])
    assert_refused(r, tmp_path, [out], "does not fit RGBA16F")


# ------------------------------------------------------------------ the old layout


def _save_old_layout_glb(path: Path, bake) -> None:
    """The .glb of prtkit before issue 24 (kept here to write old files): the transfer as data URIs of 16-bit
    PNGs holding float16 bit patterns in material 0's extras.prtkit, the occlusion as texture 0."""
    import cv2
    import pygltflib as g

    from prtkit.io.glb_builder import GlbBuilder

    img = transfer_image(bake)
    h, w, c, n2 = img.shape
    q = -(-n2 // 4)
    padded = np.zeros((h, w, c, 4 * q), np.float32)
    padded[..., :n2] = img

    def png(a: np.ndarray) -> bytes:
        ok, buf = cv2.imencode(".png", np.ascontiguousarray(a[:, :, [2, 1, 0, 3]] if a.shape[2] == 4 else a))
        assert ok
        return buf.tobytes()

    uris = [
        "data:image/png;base64,"
        + base64.b64encode(png(padded[:, :, ch, 4 * k : 4 * k + 4].astype(np.float16).view(np.uint16))).decode()
        for ch in range(c)
        for k in range(q)
    ]
    b = GlbBuilder()
    attrs = g.Attributes(
        POSITION=b.add(bake.positions.astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER, minmax=True),
        NORMAL=b.add(bake.normals.astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER),
        TEXCOORD_0=b.add(bake.uvs.astype(np.float32), "VEC2", g.FLOAT, g.ARRAY_BUFFER),
    )
    indices = b.add(bake.faces.astype(np.uint32).reshape(-1, 1), "SCALAR", g.UNSIGNED_INT, g.ELEMENT_ARRAY_BUFFER)
    ao = png(np.full((h, w, 3), 200, np.uint8))
    b.blob.extend(b"\0" * (-len(b.blob) % 4))
    b.views.append(g.BufferView(buffer=0, byteOffset=len(b.blob), byteLength=len(ao)))
    b.blob.extend(ao)
    info = {
        "format": "prtkit-texture-bake",
        "convention": "prtkit-sh-v1",
        "order": bake.order,
        "channels": c,
        "mode": bake.mode,
        "texture_size": [w, h],
        "padding": bake.padding,
        "encoding": "png16-half",
        "meta": bake.meta,
        "transfer_images": uris,
    }
    gltf = g.GLTF2(
        asset=g.Asset(version="2.0", generator="prtkit"),
        scene=0,
        scenes=[g.Scene(nodes=[0])],
        nodes=[g.Node(mesh=0)],
        meshes=[g.Mesh(primitives=[g.Primitive(attributes=attrs, indices=indices, material=0, mode=4)])],
        materials=[g.Material(extras={"prtkit": info}, occlusionTexture=g.OcclusionTextureInfo(index=0))],
        textures=[g.Texture(source=0, sampler=0)],
        samplers=[g.Sampler(magFilter=9729, minFilter=9729, wrapS=33071, wrapT=33071)],
        images=[g.Image(bufferView=len(b.views) - 1, mimeType="image/png")],
    )
    path.write_bytes(b.finish(gltf))


@pytest.fixture(scope="module")
def old(baked):
    d, bake, _ = baked
    _save_old_layout_glb(d / "old.glb", bake)
    return d / "old.glb"


def test_old_layout_is_still_read(baked, old, tmp_path):
    d, bake, light = baked
    assert kind_of(old).name == "texture"
    got = load_texture_glb(old)
    np.testing.assert_array_equal(got.texel_index, bake.texel_index)
    np.testing.assert_array_equal(got.transfer, bake.transfer.astype(np.float16).astype(np.float32))
    assert main(["relight", str(old), "--light", str(d / "light.json"), "-o", str(tmp_path / "old.exr"), "-q"]) == 0
    assert main(["info", str(old)]) == 0


def test_old_layout_png_header_is_checked_before_decoding(old, tmp_path):
    """A transfer data URI claiming 16000 x 16000 (a few bytes) is refused by its header, as before."""
    doc, blob = _glb(old)
    bomb = b"\x89PNG\r\n\x1a\n" + struct.pack(">I4sIIBBBBB", 13, b"IHDR", 16000, 16000, 16, 6, 0, 0, 0) + b"\0" * 4
    doc["materials"][0]["extras"]["prtkit"]["transfer_images"][0] = "data:image/png;base64," + base64.b64encode(
        bomb
    ).decode("ascii")
    _write_glb(tmp_path / "bomb.glb", doc, blob)
    with pytest.raises(InputError, match="transfer image 0: its PNG header claims 16000 x 16000"):
        load_texture_glb(tmp_path / "bomb.glb")


VIEWER_READ = """
import { readFileSync } from "node:fs";
import { readTextureBake, isTextureBake, halfToFloat } from "../src/kinds/texture/texture_bake.js";
const out = {};
for (const f of process.argv.slice(2)) {
  const b = readFileSync(f), buf = b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength);
  const t = await readTextureBake(buf, f);
  out[f] = { sniffed: isTextureBake(buf), layers: t.texture.layers, values: Array.from(t.texture.data, halfToFloat) };
}
console.log(JSON.stringify(out));
"""


@needs_node
def test_viewer_reads_both_layouts(baked, old):
    """viewer/src/kinds/texture/texture_bake.js: the new layout dequantised to the half floats numpy makes of
    prtkit's reading, the old one's half floats as stored."""
    from prtkit.runtimes.gl.texture_gl import transfer_layers

    d, bake, _ = baked
    script = VIEWER / "tests" / ".texture_layouts_tmp.mjs"
    script.write_text(VIEWER_READ)
    try:
        r = subprocess.run(
            [NODE or "node", str(script), str(d / "t.glb"), str(old)], capture_output=True, text=True, cwd=VIEWER
        )
    finally:
        script.unlink(missing_ok=True)
    assert r.returncode == 0, r.stderr[-2000:]
    got = json.loads(r.stdout)
    c, rows = bake.texel_index[:, 0], bake.texel_index[:, 1]
    for f, reference in ((d / "t.glb", load_texture_glb(d / "t.glb")), (old, bake)):
        g = got[str(f)]
        layers = transfer_layers(transfer_image(reference)).astype(np.float32)
        assert g["sniffed"] and g["layers"] == len(layers) == 9
        values = np.asarray(g["values"], np.float32).reshape(layers.shape)
        np.testing.assert_array_equal(values[:, rows, c], layers[:, rows, c])
