"""Source radiance fields of a lamp whose glTF material has an ``emissiveTexture``: a half-lit quad.

The glTF is written here with pygltflib (a 16 x 16 PNG in a bufferView, left half lit in sRGB, right half
black, times emissiveFactor x KHR_materials_emissive_strength).  References written in the test: the sRGB
decoding formula (IEC 61966-2-1) at each vertex's texture coordinates; and the SH of the radiance arriving
at each sample point below the quad, by numeric integration over the quad's lit half (the texture's texels
are constant, so the lit half is a rectangle):  S_k(p) = integral L Y_k(w) cos(theta') / r^2 dA.
"""

from __future__ import annotations

import struct

import cv2
import numpy as np
import pygltflib as g
import pytest

from prtkit.errors import InputError
from prtkit.io.gltf_emissive import mesh_emission
from prtkit.io.gltf_scene import read_mesh_local, read_scene
from prtkit.sh import eval_basis
from prtkit.transfer.shadow_field import FieldOptions, sample_points
from prtkit.transfer.source_field import bake_source_field

N = 16  # quads per side of the lamp
LIT_SRGB = (255, 188, 0)
STRENGTH = 3.0


def _srgb(c: float) -> float:
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def _quad():
    """A 1 x 1 panel in y = 0 (x, z in [-0.5, 0.5]) of N x N quads, wound counter-clockwise seen from -Y (it
    emits downward), texture coordinates u = x + 0.5, v = z + 0.5."""
    s = np.linspace(-0.5, 0.5, N + 1)
    x, z = np.meshgrid(s, s, indexing="ij")
    pos = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], 1)
    uv = np.stack([x.ravel() + 0.5, z.ravel() + 0.5], 1)
    idx = np.arange((N + 1) ** 2).reshape(N + 1, N + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel()
    faces = np.vstack([np.stack([a, b, c], 1), np.stack([b, d, c], 1)])
    e1, e2 = pos[faces[:, 1]] - pos[faces[:, 0]], pos[faces[:, 2]] - pos[faces[:, 0]]
    assert np.all(np.cross(e1, e2)[:, 1] < 0)  # the front faces -Y
    return pos, uv, faces


def _png_header(width: int, height: int) -> bytes:
    """A PNG signature and IHDR claiming ``width`` x ``height`` RGB pixels, and nothing else."""
    import zlib

    ihdr = b"IHDR" + struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return bytes.fromhex("89504e470d0a1a0a") + struct.pack(">I", 13) + ihdr + struct.pack(">I", zlib.crc32(ihdr))


def _png() -> bytes:
    img = np.zeros((N, N, 3), np.uint8)
    img[:, : N // 2] = LIT_SRGB  # columns (u) left of the middle
    ok, data = cv2.imencode(".png", img[:, :, ::-1])
    assert ok
    return data.tobytes()


def write_lamp(path, *, texcoord=True, transform=False, png=None, floor=None):
    """The lamp alone, or with ``floor`` = (positions, faces) as a second node (white, no material)."""
    pos, uv, faces = _quad()
    blobs = [pos.astype("<f4").tobytes(), uv.astype("<f4").tobytes(), faces.astype("<u4").tobytes(), png or _png()]
    if floor is not None:
        blobs += [np.asarray(floor[0], "<f4").tobytes(), np.asarray(floor[1], "<u4").tobytes()]
    views, offset = [], 0
    for blob in blobs:
        views.append(g.BufferView(buffer=0, byteOffset=offset, byteLength=len(blob)))
        offset += (len(blob) + 3) // 4 * 4
    binary = b"".join(b.ljust((len(b) + 3) // 4 * 4, b"\0") for b in blobs)
    attrs = g.Attributes(POSITION=0, TEXCOORD_0=1 if texcoord else None)
    info = g.TextureInfo(index=0, extensions={"KHR_texture_transform": {"scale": [2, 2]}} if transform else {})
    doc = g.GLTF2(
        scene=0, scenes=[g.Scene(nodes=[0])], nodes=[g.Node(mesh=0, name="lamp")],
        meshes=[g.Mesh(primitives=[g.Primitive(attributes=attrs, indices=2, material=0)])],
        materials=[g.Material(emissiveFactor=[1.0, 1.0, 1.0], emissiveTexture=info,
                              extensions={"KHR_materials_emissive_strength": {"emissiveStrength": STRENGTH}})],
        textures=[g.Texture(source=0, sampler=0)], samplers=[g.Sampler(wrapS=33071, wrapT=33071)],
        images=[g.Image(bufferView=3, mimeType="image/png")],
        accessors=[
            g.Accessor(bufferView=0, componentType=5126, count=len(pos), type="VEC3", min=pos.min(0).tolist(),
                       max=pos.max(0).tolist()),
            g.Accessor(bufferView=1, componentType=5126, count=len(uv), type="VEC2"),
            g.Accessor(bufferView=2, componentType=5125, count=faces.size, type="SCALAR"),
        ],
        bufferViews=views, buffers=[g.Buffer(byteLength=len(binary))],
    )  # fmt: skip
    if floor is not None:
        fp = np.asarray(floor[0], float)
        doc.accessors += [
            g.Accessor(bufferView=4, componentType=5126, count=len(fp), type="VEC3", min=fp.min(0).tolist(),
                       max=fp.max(0).tolist()),
            g.Accessor(bufferView=5, componentType=5125, count=int(np.size(floor[1])), type="SCALAR"),
        ]  # fmt: skip
        doc.meshes.append(g.Mesh(primitives=[g.Primitive(attributes=g.Attributes(POSITION=3), indices=4)]))
        doc.nodes.append(g.Node(mesh=1, name="floor"))
        doc.scenes[0].nodes.append(1)
    doc.set_binary_blob(binary)
    doc.save_binary(str(path))
    return pos, uv, faces


def _reference(points: np.ndarray, order: int, radiance: np.ndarray, cells: int = 240) -> np.ndarray:
    """S (P, n^2, 3): midpoint rule over the lit half x in [-0.5, 0], z in [-0.5, 0.5] of the y = 0 panel."""
    h = 0.5 / cells
    xs = -0.5 + h * (np.arange(cells) + 0.5)
    zs = -0.5 + h * (np.arange(2 * cells) + 0.5)
    x, z = np.meshgrid(xs, zs, indexing="ij")
    area = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], 1)
    out = np.zeros((len(points), order * order, 3))
    for i, p in enumerate(points):
        d = area - p
        r2 = np.einsum("ni,ni->n", d, d)
        w = d / np.sqrt(r2)[:, None]
        cos = np.abs(w[:, 1])  # the panel's normal is -Y; it faces points below
        y = eval_basis(w, order)
        out[i] = (y * (cos / r2 * h * h)[:, None]).sum(0)[:, None] * radiance[None, :]
    return out


@pytest.fixture(scope="module")
def lamp(tmp_path_factory):
    path = tmp_path_factory.mktemp("lamp") / "lamp.glb"
    pos, uv, faces = write_lamp(path)
    return path, pos, uv, faces


def test_vertex_emission_is_the_texture_in_linear_light(lamp):
    path, _, uv, faces = lamp
    emission, two = mesh_emission(read_scene(path), 0)
    assert emission.shape == (len(faces), 3, 3) and not two.any()
    lit = STRENGTH * np.array([_srgb(c / 255) for c in LIT_SRGB])
    # bilinear between texel centres (i + 0.5) / N: u <= 7/16 is all lit, 8/16 half way, 9/16 on all dark
    k = np.rint(uv[:, 0] * N)
    want = np.where(k[:, None] <= 7, lit, np.where(k[:, None] == 8, lit / 2, 0.0))
    np.testing.assert_allclose(emission, want[faces], atol=1e-12)


def test_the_field_of_a_half_lit_quad_against_numeric_integration(lamp):
    path, *_ = lamp
    scene = read_scene(path)
    pos, faces, _, _ = read_mesh_local(scene, 0)
    emission, two = mesh_emission(scene, 0)
    opt = FieldOptions(order=2, shells=3, n_theta=7, n_phi=8, rays=2048)
    f = bake_source_field(pos, faces, emission, opt, two, threads=2)
    pts = sample_points(f.center, f.radii, opt.n_theta, opt.n_phi).reshape(-1, 3)
    got = f.coeffs.reshape(-1, 4, 3).astype(np.float64)
    below = pts[:, 1] < -0.2
    lit = STRENGTH * np.array([_srgb(c / 255) for c in LIT_SRGB])
    ref = _reference(pts[below], 2, lit)
    scale = np.abs(ref[..., 0]).max()
    err = np.abs(got[below] - ref).max() / scale
    # the same points if the texture were read mirrored (the right half lit): far off
    mirrored = _reference(pts[below] * [-1, 1, 1], 2, lit) * np.array([1, 1, 1, -1])[None, :, None]
    err_mirror = np.abs(got[below] - mirrored).max() / scale
    print(f"{below.sum()} points below: max |S - ref| / max S00 = {err:.4f} (mirrored texture: {err_mirror:.3f})")
    assert err < 0.03 and err_mirror > 0.2
    assert np.all(got[pts[:, 1] > 1e-6] == 0)  # one-sided, facing down: nothing above
    again = bake_source_field(pos, faces, emission, opt, two, threads=1, block_points=5)
    assert again.coeffs.tobytes() == f.coeffs.tobytes()  # the same bits for any threads and blocks
    # flat emission per face (each face's mean) is the group path: near the interpolated one
    flat = bake_source_field(pos, faces, emission.mean(axis=1), opt, two).coeffs.astype(np.float64)
    assert np.abs(flat.reshape(-1, 4, 3)[below] - ref).max() / scale < 0.04


def test_a_floor_under_the_textured_lamp_in_a_dynamic_scene(tmp_path):
    """The scene path (prepare_scene, prepare_sources and its cache, shade_frame_sources): the floor's
    radiance from the lamp against T . S_ref, S_ref by numeric integration over the lit half at each floor
    vertex (the SH order's own truncation left out), and against the exact irradiance / pi."""
    from meshes import grid_plane
    from prtkit.kinds.dynamic.scene import prepare_scene
    from prtkit.kinds.dynamic.sources import prepare_sources, shade_frame_sources, sources_cache_path
    from prtkit.transfer import BakeOptions

    plane = grid_plane(10, 2.0, y=-0.6)
    path = tmp_path / "room.glb"
    write_lamp(path, floor=(plane.positions, plane.faces))
    order = 4
    ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=order, rays=64), spheres=1, cache=False)
    opt = FieldOptions(order=order, shells=8, n_theta=13, n_phi=24, rays=1024)
    sources = prepare_sources(ps, opt)
    assert ps.stats["sources"] == "miss" and sources[0] is not None and sources[1] is None
    assert sources_cache_path(path).is_file()
    again = prepare_sources(ps, opt)
    assert ps.stats["sources"] == "hit" and again[0].coeffs.tobytes() == sources[0].coeffs.tobytes()
    b = shade_frame_sources(ps, None, sources, 0.0)
    floor = next(i for i, o in enumerate(ps.objects) if o.mesh.n_vertices == plane.n_vertices)
    start = sum(o.mesh.n_vertices for o in ps.objects[:floor])
    got = b[start : start + plane.n_vertices]
    lit = STRENGTH * np.array([_srgb(c / 255) for c in LIT_SRGB])
    pts = ps.objects[floor].mesh.positions
    s_ref = _reference(pts, order, lit, cells=120)
    want = np.einsum("vk,vkc->vc", ps.objects[floor].transfer[:, 0], s_ref)
    exact = np.stack([_irradiance(p, lit) for p in pts]) / np.pi
    peak = want[:, 0].max()
    e_sh, e_exact = rms(got, want) / peak, rms(got, exact) / peak
    print(f"floor under the textured lamp: rms / peak vs T . S_ref {e_sh:.4f}, vs exact E / pi {e_exact:.4f}")
    assert e_sh < 0.03 and e_exact < 0.06
    left = pts[:, 0] < -0.3
    right = pts[:, 0] > 0.3
    assert got[left, 0].mean() > 2 * got[right, 0].mean()  # the lit half is the texture's left (u < 0.5)


def _irradiance(p, radiance, cells: int = 120) -> np.ndarray:
    """E (3,) at a floor point p (normal +Y) from the lit half of the panel: integral L cos cos' / r^2 dA."""
    h = 0.5 / cells
    x, z = np.meshgrid(-0.5 + h * (np.arange(cells) + 0.5), -0.5 + h * (np.arange(2 * cells) + 0.5), indexing="ij")
    d = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], 1) - p
    r2 = np.einsum("ni,ni->n", d, d)
    cos = d[:, 1] / np.sqrt(r2)  # the floor's normal +Y and the panel's -Y see the same angle
    return float((cos * cos / r2).sum() * h * h) * radiance


def rms(a, b) -> float:
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


def test_an_untextured_material_keeps_one_radiance_per_face(tmp_path):
    from prtkit.io.gltf_scene import NodeSpec, scene_glb

    glb = scene_glb([NodeSpec("lamp", np.eye(3), [[0, 1, 2]])])
    n = struct.unpack_from("<I", glb, 12)[0]
    import json

    doc = json.loads(glb[20 : 20 + n])
    doc["materials"][0]["emissiveFactor"] = [0.5, 0.5, 0.5]
    text = json.dumps(doc).encode()
    text = text.ljust((len(text) + 3) // 4 * 4)
    rest = glb[20 + n :]
    (tmp_path / "s.glb").write_bytes(b"glTF" + struct.pack("<II", 2, 20 + len(text) + len(rest))
                                     + struct.pack("<I", len(text)) + b"JSON" + text + rest)  # fmt: skip
    emission, _ = mesh_emission(read_scene(tmp_path / "s.glb"), 0)
    assert emission.tolist() == [[0.5, 0.5, 0.5]]


@pytest.mark.parametrize(
    "kw, message",
    [
        (dict(texcoord=False), "TEXCOORD_0, which is missing"),
        (dict(transform=True), "KHR_texture_transform is not read"),
        (dict(png=b"not a png at all"), "cannot decode the image"),
        (dict(png=_png_header(20000, 20000)), "20000 x 20000"),  # a decompression bomb's claim, refused unread
        (dict(png=_png_header(16, 16)), "truncated or corrupt"),  # the header alone, no pixel data
    ],
)
def test_refusals(tmp_path, kw, message):
    path = tmp_path / "bad.glb"
    write_lamp(path, **kw)
    with pytest.raises(InputError) as exc:
        mesh_emission(read_scene(path), 0)
    text = str(exc.value)
    assert "\n" not in text and str(path) in text and message in text, text


def test_sampler_wrap_filter_and_16_bit():
    from prtkit.io.emissive_texture import CLAMP_TO_EDGE, MIRRORED_REPEAT, REPEAT, decode_srgb, sample_texture

    img = np.arange(4.0)[None, :, None] * np.ones((2, 1, 3))  # 2 x 4 texels, value = column
    u = np.array([0.125, 0.25, -0.125, 1.125])  # a texel centre, half way between 0 and 1, beyond each edge
    uv = np.stack([u, np.full(4, 0.25)], 1)
    # by hand: x = u W - 0.5 = 0, 0.5, -1, 4 (texel columns, beyond the edges folded by the wrap mode)
    assert sample_texture(img, uv, (REPEAT, REPEAT))[:, 0].tolist() == [0.0, 0.5, 3.0, 0.0]
    assert sample_texture(img, uv, (CLAMP_TO_EDGE, REPEAT))[:, 0].tolist() == [0.0, 0.5, 0.0, 3.0]
    assert sample_texture(img, uv, (MIRRORED_REPEAT, REPEAT))[:, 0].tolist() == [0.0, 0.5, 0.0, 3.0]
    mirrored = sample_texture(img, np.array([[-0.375, 0.25]]), (MIRRORED_REPEAT, REPEAT))[0, 0]
    assert mirrored == 1.0  # x = -2: column 1 of the mirror image
    assert sample_texture(img, np.array([[0.3, 0.25]]), nearest=True)[0, 0] == 1.0  # x = 0.7: texel 1
    grey = np.full((2, 2, 3), 32768, np.uint16)
    ok, data = cv2.imencode(".png", grey)
    assert ok
    np.testing.assert_allclose(decode_srgb(data.tobytes(), "t.png", "image"), _srgb(32768 / 65535), rtol=1e-12)


@pytest.mark.parametrize("component", [5121, 5123, 5125])
def test_integer_texcoords_must_be_normalized(tmp_path, component):
    # glTF 2.0, 3.7.2.1: TEXCOORD is FLOAT or normalized UNSIGNED_BYTE / UNSIGNED_SHORT; 0..255 read as UVs would
    # sample the texture at the wrong place with exit 0
    import json

    path = tmp_path / "lamp.glb"
    write_lamp(path)
    glb = path.read_bytes()
    n = struct.unpack_from("<I", glb, 12)[0]
    doc = json.loads(glb[20 : 20 + n])
    doc["accessors"][1]["componentType"] = component
    doc["accessors"][1].pop("normalized", None)
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    rest = glb[20 + n :]
    path.write_bytes(b"glTF" + struct.pack("<III", 2, 20 + len(text) + len(rest), len(text)) + b"JSON" + text + rest)
    with pytest.raises(InputError, match="TEXCOORD_0 must be FLOAT or normalized") as exc:
        mesh_emission(read_scene(path), 0)
    assert "\n" not in str(exc.value) and str(path) in str(exc.value)
