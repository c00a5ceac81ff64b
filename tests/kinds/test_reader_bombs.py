"""Memory bombs in the wave-2 readers (issue 31): the dynamic-scene cache, a texture .glb's embedded PNGs
(its transfer textures' bufferViews; the old layout's data URIs: tests/kinds/test_texture_lightmaps.py),
and a texture bake claiming a far larger texture than its texels fill.

Every hostile file is built here, small on disk: zip and PNG bombs are deflate streams of zeros made
by repeating one fully flushed segment (a few MB, in well under a second), so neither the test nor a
correct prtkit ever holds what they claim.  The CLI runs in a child under an address-space cap, and
its peak resident memory is read with ``wait4``.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import resource
import signal
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

from hostile import Result, assert_refused
from meshes import grid_plane, icosphere
from prtkit.errors import InputError
from prtkit.geometry import finish_mesh
from prtkit.io.gltf_scene import NodeSpec, scene_glb
from prtkit.io.npz import deterministic_npz
from prtkit.kinds.dynamic.scene import cache_path, prepare_scene
from prtkit.kinds.texture.glb import load_texture_glb, save_texture_glb
from prtkit.kinds.texture.model import bake_texture_mesh, load_texture_npz, save_texture_npz
from prtkit.lights import constant, save_light
from prtkit.transfer import BakeOptions

GiB = 1 << 30
#: The address-space cap of every child: far below what the bombs claim, far above what a refusal needs.
CAP = 3 * GiB
#: Peak resident memory a refusal (or a cache miss) of these small files may reach.
RSS_BOUND = 700 << 20


# ------------------------------------------------------------------ bombs, built cheaply


def _deflate_zeros(n: int, prefix: bytes = b"") -> bytes:
    """Raw deflate of ``prefix`` then ``n`` zero bytes: one 16 MiB segment of zeros ended by a full flush
    (which resets the window, so the segment decodes alike wherever it stands), repeated."""
    c = zlib.compressobj(9, zlib.DEFLATED, -15)
    out = [c.compress(prefix) + c.flush(zlib.Z_FULL_FLUSH)]
    seg_len = 1 << 24
    k, rest = divmod(n, seg_len)
    if k:
        seg = c.compress(bytes(seg_len)) + c.flush(zlib.Z_FULL_FLUSH)
        out.append(seg * k)
    out.append(c.compress(bytes(rest)) + c.flush())
    return b"".join(out)


def _crc_zeros(n: int, crc: int) -> int:
    chunk = bytes(1 << 24)
    while n:
        m = min(n, len(chunk))
        crc = zlib.crc32(chunk[:m] if m < len(chunk) else chunk, crc)
        n -= m
    return crc


def _npy_header(shape: tuple[int, ...], descr: str) -> bytes:
    b = io.BytesIO()
    np.lib.format.write_array_header_1_0(b, {"descr": descr, "fortran_order": False, "shape": shape})
    return b.getvalue()


def _zip(members: list[tuple[str, int, int, bytes]]) -> bytes:
    """A zip of deflated members (name, uncompressed size, CRC-32, raw deflate bytes), made by hand."""
    local, central = bytearray(), bytearray()
    for name, size, crc, comp in members:
        off, nb = len(local), name.encode()
        local += struct.pack("<IHHHHHIIIHH", 0x04034B50, 20, 0, 8, 0, 0x21, crc, len(comp), size, len(nb), 0)
        local += nb + comp
        central += struct.pack(
            "<IHHHHHHIIIHHHHHII", 0x02014B50, 20, 20, 0, 8, 0, 0x21, crc, len(comp), size, len(nb), 0, 0, 0, 0, 0, off
        )
        central += nb
    end = struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, len(members), len(members), len(central), len(local), 0)
    return bytes(local + central + end)


def _member(name: str, arr: np.ndarray) -> tuple[str, int, int, bytes]:
    b = io.BytesIO()
    np.lib.format.write_array(b, np.asarray(arr), allow_pickle=False)
    data = b.getvalue()
    return name + ".npy", len(data), zlib.crc32(data), _deflate_zeros(0, data)


def _bomb_member(name: str, nbytes: int) -> tuple[str, int, int, bytes]:
    """A float32 member of ``nbytes`` zeros: a valid zip entry whose deflate ratio is about 1030:1."""
    head = _npy_header((nbytes // 4,), "<f4")
    return name + ".npy", len(head) + nbytes, _crc_zeros(nbytes, zlib.crc32(head)), _deflate_zeros(nbytes, head)


def _png_zeros(w: int, h: int) -> bytes:
    """A real w x h RGBA 16-bit PNG of zeros (what libpng and OpenCV decode), deflated about 1030:1."""
    n = h * (1 + w * 8)  # a filter byte (0) and 8 zero bytes per pixel, each row
    idat = b"\x78\xda" + _deflate_zeros(n) + struct.pack(">I", ((n % 65521) << 16) | 1)  # adler32 of n zeros

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", w, h, 16, 6, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")


# ------------------------------------------------------------------ the CLI in a capped child


def _run(args, cwd, *, timeout: float = 60) -> tuple[int, str, str, int]:
    """``python -m prtkit ARGS`` under the address-space cap: (exit status, stdout, stderr, peak RSS in bytes)."""

    def limits():
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        resource.setrlimit(resource.RLIMIT_AS, (CAP, CAP))

    with open(cwd / "child.out", "w+") as out, open(cwd / "child.err", "w+") as err:
        proc = subprocess.Popen(
            [sys.executable, "-m", "prtkit", *map(str, args)], cwd=cwd, stdout=out, stderr=err, preexec_fn=limits
        )
        # wait4 gives this child's own peak RSS (RUSAGE_CHILDREN would be the largest of every child so far).
        deadline = time.monotonic() + timeout
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.monotonic() > deadline:
                proc.kill()
                os.wait4(proc.pid, 0)
                proc.returncode = -9
                pytest.fail(f"prtkit {args[0]} still ran after {timeout} s (blocked)")
            time.sleep(0.02)
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        return proc.returncode, out.read(), err.read(), usage.ru_maxrss * 1024


def _one_warning(stderr: str, name: str) -> str:
    """The single ``prtkit: warning:`` line about cache file ``name``; no traceback, no error line."""
    assert "Traceback" not in stderr, stderr
    warnings = [x for x in stderr.splitlines() if x.startswith("prtkit: warning:")]
    assert len(warnings) == 1, f"not one warning line: {stderr!r}"
    assert name in warnings[0] and warnings[0].endswith("; preparing the scene again"), warnings[0]
    assert "prtkit: error" not in stderr, stderr
    return warnings[0]


# ------------------------------------------------------------------ 1. the dynamic-scene cache


def _scene(folder: Path) -> Path:
    plane, ball = grid_plane(2, 4.0), icosphere(1, 0.5)
    specs = [
        NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1)),
        NodeSpec("ball", ball.positions, ball.faces, color=(1, 1, 1), translation=(0, 1, 0)),
    ]
    path = folder / "scene.glb"
    path.write_bytes(scene_glb(specs))
    return path


ANIMATE = ["--order", "3", "--spheres", "2", "--frames", "2", "--mode", "unshadowed", "--light", "white.json"]


@pytest.fixture(scope="module")
def animated(tmp_path_factory):
    """A scene, its light, a cache that ``prtkit animate`` wrote, and that run's frames."""
    d = tmp_path_factory.mktemp("cache")
    scene = _scene(d)
    save_light(d / "white.json", constant(1.0, 3))
    rc, _, err, _ = _run(["animate", scene, *ANIMATE, "-o", d / "good.npz"], d)
    assert rc == 0 and "(cache miss)" in err, err
    with np.load(cache_path(scene)) as z:
        members = {k: z[k] for k in z.files}
    with np.load(d / "good.npz") as z:
        radiance = z["radiance"]
    return d, scene, members, radiance


@pytest.mark.parametrize("where", ["beside", "transfer"])
def test_cache_zip_bomb_is_a_miss_read_in_little_memory(animated, where):
    # The right key and three 1 GiB members of zeros (3.1 MB on disk): np.load used to inflate them all
    # (3.1 GB resident) and call it a hit.  Beside the real members, or in a transfer's place.
    d, scene, members, radiance = animated
    real = [_member(k, v) for k, v in members.items() if not (where == "transfer" and k == "transfer_1")]
    _, size, crc, data = _bomb_member("", GiB)
    names = ["transfer_1"] if where == "transfer" else ["extra_0", "extra_1", "extra_2"]
    cache = cache_path(scene)
    cache.write_bytes(_zip(real + [(name + ".npy", size, crc, data) for name in names]))
    assert cache.stat().st_size < 4 << 20
    rc, _, err, rss = _run(["animate", scene, *ANIMATE, "-o", d / "out.npz"], d)
    assert rc == 0, err
    _one_warning(err, "scene.dynamic.npz")
    assert "(cache miss)" in err and rss < RSS_BOUND, (err, rss)
    with np.load(d / "out.npz") as z:
        np.testing.assert_array_equal(z["radiance"], radiance)
    assert cache.stat().st_size < 1 << 20  # prepared again and the cache rewritten
    rc, _, err, _ = _run(["animate", scene, *ANIMATE, "-o", d / "out.npz"], d)
    assert rc == 0 and "(cache hit)" in err and "warning" not in err, err


def test_cache_fifo_is_a_miss_and_never_blocks(animated):
    d, scene, _, radiance = animated
    cache = cache_path(scene)
    cache.unlink()
    os.mkfifo(cache)
    try:
        rc, _, err, _ = _run(["animate", scene, *ANIMATE, "-o", d / "fifo.npz"], d, timeout=30)
        assert rc == 0, err
        assert "regular file" in _one_warning(err, "scene.dynamic.npz")
        with np.load(d / "fifo.npz") as z:
            np.testing.assert_array_equal(z["radiance"], radiance)
    finally:
        cache.unlink()


def _bad(members: dict, name: str, value) -> dict:
    return {**members, name: value}


BAD_CACHES = {
    "1-D transfer": lambda m: _bad(m, "transfer_1", m["transfer_1"].ravel()),
    "NaN transfer": lambda m: _bad(
        m,
        "transfer_1",
        np.where(np.arange(m["transfer_1"].size) == 3, np.nan, m["transfer_1"].ravel())
        .reshape(m["transfer_1"].shape)
        .astype(np.float32),
    ),
    "Inf transfer": lambda m: _bad(m, "transfer_0", np.full_like(m["transfer_0"], np.inf)),
    "rows of another mesh": lambda m: _bad(m, "transfer_1", m["transfer_0"]),
    "NaN radius": lambda m: _bad(m, "radii_1", np.full_like(m["radii_1"], np.nan)),
    "negative radius": lambda m: _bad(m, "radii_1", -m["radii_1"]),
    "centres of another shape": lambda m: _bad(m, "centers_1", m["centers_1"][:, :2]),
    "more spheres than asked": lambda m: {
        **m,
        "centers_1": np.zeros((300, 3)),
        "radii_1": np.ones(300),
    },
    "a missing member": lambda m: {k: v for k, v in m.items() if k != "radii_0"},
    "a text transfer": lambda m: _bad(m, "transfer_0", np.array(["x"] * 3)),
    "not a zip": None,
}


@pytest.mark.parametrize("case", list(BAD_CACHES))
def test_bad_cache_is_a_miss_with_one_warning(tmp_path, capsys, case):
    # A 1-D transfer used to be a traceback, a NaN one NaN radiance: a bad cache is never data.
    scene = _scene(tmp_path)
    opt = BakeOptions(mode="unshadowed", order=3, rays=16)
    fresh = prepare_scene(scene, opt, spheres=2)
    cache = cache_path(scene)
    with np.load(cache) as z:
        members = {k: z[k] for k in z.files}
    edit = BAD_CACHES[case]
    cache.write_bytes(b"PK\3\4 not a zip" if edit is None else deterministic_npz(edit(members)))
    capsys.readouterr()
    again = prepare_scene(scene, opt, spheres=2)
    _one_warning(capsys.readouterr().err, str(cache))
    assert again.stats["cache"] == "miss"
    for a, b in zip(again.objects, fresh.objects):
        np.testing.assert_array_equal(a.transfer, b.transfer)
        assert (a.spheres is None) == (b.spheres is None)
        if a.spheres is not None:
            np.testing.assert_array_equal(a.spheres.radii, b.spheres.radii)
    assert prepare_scene(scene, opt, spheres=2).stats["cache"] == "hit"  # rewritten
    assert capsys.readouterr().err == ""


def test_stale_or_missing_cache_is_a_quiet_miss(tmp_path, capsys):
    scene = _scene(tmp_path)
    opt = BakeOptions(mode="unshadowed", order=3, rays=16)
    assert prepare_scene(scene, opt, spheres=2).stats["cache"] == "miss"
    assert prepare_scene(scene, BakeOptions(mode="unshadowed", order=3, rays=32), spheres=2).stats["cache"] == "miss"
    assert capsys.readouterr().err == ""


# ------------------------------------------------------------------ 2. and 3. texture bakes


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


def _with_transfer_png(doc: dict, blob: bytearray, png: bytes, every: bool = False) -> dict:
    """Point the first (``every``: each) transfer texture's image at ``png``, appended to the BIN chunk as a
    new bufferView; returns the material's PRTKIT_texture_transfer object."""
    ext = doc["materials"][0]["extensions"]["PRTKIT_texture_transfer"]
    blob.extend(b"\0" * (-len(blob) % 4))
    doc["bufferViews"].append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(png)})
    blob.extend(png)
    doc["buffers"][0]["byteLength"] = len(blob)
    for e in ext["textures"] if every else ext["textures"][:1]:
        doc["images"][doc["textures"][e["index"]]["source"]]["bufferView"] = len(doc["bufferViews"]) - 1
    return ext


@pytest.fixture(scope="module")
def textured(tmp_path_factory):
    """A 32 x 32 texture bake of an icosphere (a few hundred texels), as .npz and .glb, and a light."""
    d = tmp_path_factory.mktemp("texture")
    ico = icosphere(1, 1.0)
    mesh = finish_mesh("ico", ico.positions, ico.faces)
    bake = bake_texture_mesh(mesh, 32, BakeOptions(mode="unshadowed", order=2, rays=16))
    assert 100 < bake.n_texels < 600
    save_texture_npz(d / "t.npz", bake)
    save_texture_glb(d / "t.glb", bake)
    save_light(d / "light.json", constant(1.0, 2))
    return d, bake


def _refused(args, cwd, message: str) -> str:
    rc, out, err, rss = _run(args, cwd)
    line = assert_refused(Result(rc, out, err), message=message)
    assert rc == 2 and rss < RSS_BOUND, (rc, rss, err)
    return line


def test_glb_transfer_png_header_is_checked_before_decoding(textured, tmp_path):
    # The first transfer image a real 16000 x 16000 RGBA16 PNG (2 MB of deflated zeros): OpenCV decoded
    # 2 GB before the size was compared (4 GB peak; a cv2.error traceback under a lower limit).
    d, _ = textured
    doc, blob = _glb(d / "t.glb")
    png = _png_zeros(16000, 16000)
    assert len(png) < 3 << 20
    _with_transfer_png(doc, blob, png)
    bomb = tmp_path / "bomb.glb"
    _write_glb(bomb, doc, blob)
    line = _refused(["info", bomb], tmp_path, "transfer image 0")
    assert str(bomb) in line and "16000" in line
    _refused(["relight", bomb, "--light", d / "light.json", "-o", tmp_path / "lm.exr"], tmp_path, "transfer image 0")
    assert not (tmp_path / "lm.exr").exists()


@pytest.mark.parametrize(
    "png, problem",
    [
        (_png_zeros(32, 16), "32 x 16"),  # the wrong size: refused by its header, not after decoding
        (_png_zeros(32, 32)[:33], "holds 33"),  # the right header, but fewer bytes than its pixels need
    ],
    ids=["wrong size", "truncated"],
)
def test_glb_transfer_png_of_the_wrong_size_or_truncated(textured, tmp_path, png, problem):
    d, _ = textured
    doc, blob = _glb(d / "t.glb")
    _with_transfer_png(doc, blob, png)
    bad = tmp_path / "bad.glb"
    _write_glb(bad, doc, blob)
    with pytest.raises(InputError, match=rf"^{bad}: transfer image 0.*{problem}"):
        load_texture_glb(bad)


def test_texture_size_is_held_to_the_image_limit(textured, monkeypatch):
    # The limit of one image's pixels holds for a texture bake's texture too (both files).
    d, _ = textured
    monkeypatch.setenv("PRTKIT_MAX_IMAGE_PIXELS", "1000")
    for name in ("t.npz", "t.glb"):
        with pytest.raises(InputError, match=rf"{name}: .*32 x 32.*PRTKIT_MAX_IMAGE_PIXELS"):
            (load_texture_npz if name.endswith(".npz") else load_texture_glb)(d / name)


def _npz_claiming(source: Path, folder: Path, size: int) -> Path:
    with np.load(source) as z:
        members = {k: z[k] for k in z.files}
    members["texture_size"] = np.array([size, size], np.int32)
    out = folder / f"claims{size}.npz"
    out.write_bytes(deterministic_npz(members))
    return out


def test_npz_texture_far_larger_than_its_texels_is_refused(textured, tmp_path):
    # A few hundred texels claiming an 8192 x 8192 texture: view, relight -o .exr and render went past
    # 3.2 GB, then a MemoryError traceback.
    d, bake = textured
    claims = _npz_claiming(d / "t.npz", tmp_path, 8192)
    assert claims.stat().st_size < 100_000
    light = d / "light.json"
    for args in (
        ["view", claims, "--no-open", "--port", "0"],
        ["relight", claims, "--light", light, "-o", tmp_path / "lm.exr"],
        ["render", claims, "--light", light, "-o", tmp_path / "r.png", "--size", "32x32"],
        ["info", claims],
    ):
        line = _refused(args, tmp_path, str(claims))
        assert "8192 x 8192" in line and f"{bake.n_texels} texels" in line, line
    assert not (tmp_path / "lm.exr").exists() and not (tmp_path / "r.png").exists()
    # A sparse atlas of a few texels is fine while its texture stays small.
    assert load_texture_npz(_npz_claiming(d / "t.npz", tmp_path, 2048)).texture_size == (2048, 2048)


def test_glb_texture_far_larger_than_its_texels_is_refused(textured, tmp_path):
    # The .glb has no texel list: its texels are its UVs rasterised at the claimed size.  UVs squeezed
    # into a corner and 8192 x 8192 transfer PNGs of zeros (0.5 MB each) give a few hundred texels.
    d, bake = textured
    doc, blob = _glb(d / "t.glb")
    info = _with_transfer_png(doc, blob, _png_zeros(8192, 8192), every=True)
    info["texture_size"] = [8192, 8192]
    acc = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"]]
    view = doc["bufferViews"][acc["bufferView"]]
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    uv = np.frombuffer(blob, np.float32, acc["count"] * 2, start)
    blob[start : start + uv.nbytes] = (uv * (32 / 8192)).astype(np.float32).tobytes()
    sparse = tmp_path / "sparse.glb"
    _write_glb(sparse, doc, blob)
    assert sparse.stat().st_size < 2 << 20
    line = _refused(
        ["relight", sparse, "--light", d / "light.json", "-o", tmp_path / "lm.exr"], tmp_path, "8192 x 8192"
    )
    assert str(sparse) in line and "texels" in line


def test_a_dynamic_cache_that_is_a_symlink_is_a_warned_miss(tmp_path):
    """A cache replaced by a link to a file elsewhere is never read through (issue 31: no file but ours)."""
    from prtkit.kinds.dynamic.scene import _read_cache

    outside = tmp_path / "outside.npz"
    np.savez(outside, key=np.array("k"))
    link = tmp_path / "scene.dynamic.npz"
    link.symlink_to(outside)
    before = outside.read_bytes()
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert _read_cache(link, "k", {}, BakeOptions(), 4) is None
    assert "is a symbolic link" in err.getvalue() and err.getvalue().count("\n") == 1
    assert outside.read_bytes() == before
