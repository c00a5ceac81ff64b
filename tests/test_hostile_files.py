"""Hostile images, .npz bakes and light JSON (issue 13): clean refusals, bounded memory, no tracebacks.

Each defect has a test that runs the CLI under ``hostile.run_prtkit`` (an
address-space limit far below what the bomb asked for) and checks the
refusal contract of ``hostile.assert_refused``; the property-based tests at
the end corrupt small valid files written by prtkit itself and require every
reader to return its object or raise :class:`InputError`, nothing else.
"""

from __future__ import annotations

import io
import json
import os
import struct
import zipfile
import zlib
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image as PILImage

from hostile import assert_refused, run_prtkit
from meshes import icosphere
from prtkit.errors import InputError
from prtkit.io.images import Image, read_image, write_image
from prtkit.kinds.registry import load_bake, save_bake
from prtkit.kinds.sh.model import Bake
from prtkit.lights import save_light
from prtkit.lights.envmap import load_environment
from prtkit.lights.io import load_light
from prtkit.lights.projection import project_environment

# ------------------------------------------------------------------ helpers


def small_bake(order: int = 3) -> Bake:
    m = icosphere(1)
    t = np.random.default_rng(0).normal(size=(m.n_vertices, 3, order * order)).astype(np.float32)
    return Bake(m.positions, m.normals, m.faces, t, order, "interreflected", {"interreflected": t}, {"rays": 8})


def good_light(path: Path, order: int = 3) -> Path:
    c = np.zeros((order * order, 3))
    c[0] = 1.0
    save_light(path, c)
    return path


def npz_bytes(arrays: dict) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def bake_arrays(tmp_path: Path) -> dict:
    save_bake(tmp_path / "ok.npz", small_bake())
    with np.load(tmp_path / "ok.npz") as z:
        return {k: z[k] for k in z.files}


def png_claim(path: Path, width: int, height: int, colour_type: int = 2, idat: bytes = b"") -> Path:
    """A PNG whose IHDR claims width x height, holding only ``idat`` (a header-only memory bomb)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, colour_type, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(idat)) + chunk(b"IEND", b"")
    )
    return path


def hdr_claim(path: Path, width: int, height: int, body: bytes = b"\0" * 64) -> Path:
    path.write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n" + f"-Y {height} +X {width}\n".encode() + body)
    return path


def exr_claim(path: Path, width: int, height: int) -> Path:
    """A valid 8 x 4 EXR whose dataWindow is patched to claim width x height."""
    write_image(path, np.ones((4, 8, 3), np.float32))
    data = bytearray(path.read_bytes())
    at = data.index(b"dataWindow\0box2i\0") + len(b"dataWindow\0box2i\0") + 4
    data[at : at + 16] = struct.pack("<iiii", 0, 0, width - 1, height - 1)
    path.write_bytes(bytes(data))
    return path


def refused(load, path, message: str) -> str:
    """In-process form of the refusal contract: InputError, one line, naming ``path``, containing ``message``."""
    with pytest.raises(InputError) as exc:
        load(path)
    line = str(exc.value)
    assert "\n" not in line and line.startswith(str(path)), line
    assert message in line, f"{message!r} not in {line!r}"
    return line


@contextmanager
def env(**values):
    """Environment variables set for the block (in-process limits; hypothesis forbids monkeypatch here)."""
    saved = {k: os.environ.get(k) for k in values}
    os.environ.update({k: str(v) for k, v in values.items()})
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


# --------------------------------------------------------- 1. image bombs


def test_png_bomb_12000x6000_refused_before_decoding(tmp_path):
    # A real, decodable PNG: 72 MB of black pixels deflate to about 70 KB.
    big = tmp_path / "big.png"
    PILImage.fromarray(np.zeros((6000, 12000), np.uint8), "L").save(big)
    assert big.stat().st_size < 300_000
    out = tmp_path / "x.json"
    r = run_prtkit(["light", big, "-o", out], tmp_path)
    line = assert_refused(r, tmp_path, [out], "12000 x 6000")
    assert str(big) in line and "PRTKIT_MAX_IMAGE_PIXELS" in line


def test_png_limit_is_configurable(tmp_path):
    p = tmp_path / "e.png"
    write_image(p, np.full((8, 16, 3), 0.5))
    with env(PRTKIT_MAX_IMAGE_PIXELS=127):
        with pytest.raises(InputError, match="16 x 8 is 128 pixels, over the limit of 127"):
            read_image(p)
    with env(PRTKIT_MAX_IMAGE_PIXELS=128):
        assert read_image(p).pixels.shape == (8, 16, 3)


@pytest.mark.parametrize(
    "name,make,message",
    [
        ("huge.png", lambda p: png_claim(p, 200_000, 100_000), "200000 x 100000"),
        ("huge.hdr", lambda p: hdr_claim(p, 200_000, 100_000), "200000 x 100000"),
        ("huge.exr", lambda p: exr_claim(p, 200_000, 100_000), "200000 x 100000"),
        # Within the pixel limit, but the file is far too small to hold the pixels it claims.
        ("thin.png", lambda p: png_claim(p, 8000, 4000), "needs at least"),
        ("thin.hdr", lambda p: hdr_claim(p, 8000, 4000), "needs at least"),
        ("thin.exr", lambda p: exr_claim(p, 8000, 4000), "needs at least"),
    ],
)
def test_image_header_claims_refused(tmp_path, name, make, message):
    refused(read_image, make(tmp_path / name), message)


@pytest.mark.parametrize("name,make", [("huge.hdr", hdr_claim), ("huge.exr", exr_claim)])
def test_image_header_bombs_cli(tmp_path, name, make):
    # Before: OpenCV aborted on the .hdr (native assertion, traceback); the EXR bindings tried to allocate.
    p = make(tmp_path / name, 200_000, 100_000)
    out = tmp_path / "x.json"
    line = assert_refused(run_prtkit(["light", p, "-o", out], tmp_path), tmp_path, [out], "200000 x 100000")
    assert str(p) in line


def test_header_limit_checked_for_jpeg(tmp_path):
    p = tmp_path / "a.jpg"
    PILImage.fromarray(np.zeros((20, 40, 3), np.uint8)).save(p)
    with env(PRTKIT_MAX_IMAGE_PIXELS=799):
        with pytest.raises(InputError, match="40 x 20 is 800 pixels"):
            read_image(p)


def test_decoded_bytes_limit(tmp_path):
    p = tmp_path / "e.exr"
    write_image(p, np.ones((8, 16, 3), np.float32))
    with env(PRTKIT_MAX_ARRAY_BYTES=1000):
        with pytest.raises(InputError, match="decoding the image of 16 x 8"):
            read_image(p)


def test_srgb_table_matches_the_formula(tmp_path):
    # The 8-bit decoding table must give exactly what the IEC 61966-2-1 formula gives per pixel.
    codes = np.arange(256, dtype=np.uint8)
    p = tmp_path / "ramp.png"
    PILImage.fromarray(np.stack([codes.reshape(16, 16)] * 3, axis=-1)).save(p)
    v = codes / 255.0
    ref = np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4).astype(np.float32)
    np.testing.assert_array_equal(read_image(p).pixels[..., 0].ravel(), ref)


# ------------------------------------------------------------- 2. .npz bakes


def _zip_entry(name: bytes, data: bytes, crc: int, usize: int, method: int):
    local = struct.pack("<IHHHHHIIIHH", 0x04034B50, 20, 0, method, 0, 0x21, crc, len(data), usize, len(name), 0)
    return local + name + data


def zip_bomb(src: Path, dst: Path, n_bytes: int = 1 << 30) -> None:
    """``src``'s members plus an unused ``junk.npy`` of ``n_bytes`` zeros deflated to about n_bytes / 1000."""
    entries = []  # (name, method, crc, compressed bytes, uncompressed size)
    with zipfile.ZipFile(src) as z, open(src, "rb") as f:
        for info in z.infolist():
            f.seek(info.header_offset + 26)
            n, m = struct.unpack("<HH", f.read(4))
            f.seek(info.header_offset + 30 + n + m)
            raw = f.read(info.compress_size)
            entries.append((info.filename.encode(), info.compress_type, info.CRC, raw, info.file_size))
    head = io.BytesIO()
    np.lib.format.write_array_header_1_0(head, {"descr": "|u1", "fortran_order": False, "shape": (n_bytes,)})
    block = bytes(1 << 22)
    co = zlib.compressobj(9, zlib.DEFLATED, -15)
    first = co.compress(head.getvalue()) + co.flush(zlib.Z_FULL_FLUSH)
    each = co.compress(block) + co.flush(zlib.Z_FULL_FLUSH)  # identical for every block after a full flush
    crc = zlib.crc32(head.getvalue())
    for _ in range(n_bytes // len(block)):
        crc = zlib.crc32(block, crc)
    data = first + each * (n_bytes // len(block)) + co.flush()
    entries.append((b"junk.npy", zipfile.ZIP_DEFLATED, crc, data, len(head.getvalue()) + n_bytes))
    out, central = bytearray(), bytearray()
    for name, method, crc, comp, usize in entries:
        offset = len(out)
        out += _zip_entry(name, comp, crc, usize, method)
        central += struct.pack(
            "<IHHHHHHIIIHHHHHII",
            0x02014B50,
            20,
            20,
            0,
            method,
            0,
            0x21,
            crc,
            len(comp),
            usize,
            len(name),
            0,
            0,
            0,
            0,
            0,
            offset,
        )
        central += name
    eocd = struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, len(entries), len(entries), len(central), len(out), 0)
    dst.write_bytes(bytes(out + central + eocd))


def test_npz_zip_bomb_members_are_never_decompressed(tmp_path):
    save_bake(tmp_path / "ok.npz", small_bake())
    bomb = tmp_path / "bomb.npz"
    zip_bomb(tmp_path / "ok.npz", bomb)
    assert bomb.stat().st_size < 2_000_000
    with zipfile.ZipFile(bomb) as z:  # an honest bomb: the junk member really holds 1 GiB
        assert z.getinfo("junk.npy").file_size > 1 << 30
    # 1 GiB of address space: loading the junk member alone would not fit.
    r = run_prtkit(["info", bomb], tmp_path, memory=1 << 30)
    assert r.returncode == 0, r.stderr
    assert "vertices: 42" in r.stdout


def _with(arrays: dict, **changes) -> bytes:
    d = dict(arrays)
    for k, v in changes.items():
        if v is None:
            d.pop(k, None)
        else:
            d[k] = v
    return npz_bytes(d)


def _npy_claim(shape) -> bytes:
    """An .npy member whose header claims ``shape`` of float32 but holds 12 bytes."""
    b = io.BytesIO()
    np.lib.format.write_array_header_1_0(b, {"descr": "<f4", "fortran_order": False, "shape": shape})
    return b.getvalue() + bytes(12)


@pytest.mark.parametrize(
    "case,message",
    [
        ("meta_list", "metadata must be a JSON object"),
        ("meta_deep", "nested too deeply"),
        ("order_array", "'order' must be an integer"),
        ("nan_positions", "positions contain NaN or Inf"),
        ("inf_normals", "normals contain NaN or Inf"),
        ("huge_shape", "claims shape (1000000000, 3)"),
        ("object_member", "'positions'"),
        ("set_of_wrong_rows", "'transfer_shadowed' has shape"),
        ("string_positions", "'positions' has type"),
    ],
)
def test_bad_npz_bakes_refused(tmp_path, case, message):
    a = bake_arrays(tmp_path)
    pos = a["positions"].copy()
    if case == "meta_list":
        data = _with(a, meta=np.array("[1, 2, 3]"))
    elif case == "meta_deep":
        data = _with(a, meta=np.array("[" * 100_000 + "]" * 100_000))
    elif case == "order_array":
        data = _with(a, order=np.array([3, 3]))
    elif case == "nan_positions":
        pos[5, 1] = np.nan
        data = _with(a, positions=pos)
    elif case == "inf_normals":
        nrm = a["normals"].copy()
        nrm[0, 0] = np.inf
        data = _with(a, normals=nrm)
    elif case == "huge_shape":
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w") as z:
            for k, v in a.items():
                b = io.BytesIO()
                np.lib.format.write_array(b, v)
                z.writestr(f"{k}.npy", _npy_claim((10**9, 3)) if k == "positions" else b.getvalue())
        data = buf.getvalue()
    elif case == "object_member":
        buf = io.BytesIO()
        np.savez(buf, **{**a, "positions": np.array([{"a": 1}], dtype=object)})
        data = buf.getvalue()
    elif case == "set_of_wrong_rows":
        data = _with(a, transfer_shadowed=np.zeros((7, 3, 9), np.float32))
    else:
        data = _with(a, positions=pos.astype(str))
    bad = tmp_path / "bad.npz"
    bad.write_bytes(data)
    refused(load_bake, bad, message)


def test_bad_npz_bake_cli(tmp_path):
    # Before: meta nested 100000 deep ended in a RecursionError traceback.
    bad = tmp_path / "bad.npz"
    bad.write_bytes(_with(bake_arrays(tmp_path), meta=np.array("[" * 100_000 + "]" * 100_000)))
    out = tmp_path / "out.npz"
    r = run_prtkit(["relight", bad, "--light", good_light(tmp_path / "l.json"), "-o", out], tmp_path)
    assert str(bad) in assert_refused(r, tmp_path, [out], "metadata is nested too deeply")


def test_npz_reader_reads_only_what_it_is_asked(tmp_path):
    from prtkit.io.npz import NpzReader

    p = tmp_path / "a.npz"
    p.write_bytes(npz_bytes({"a": np.arange(3), "b": np.arange(4.0).reshape(2, 2), "s": np.array("x")}))
    with NpzReader(p) as z:
        assert z.names == ["a", "b", "s"]
        assert z.header("b") == ((2, 2), np.dtype("<f8"))
        np.testing.assert_array_equal(z.read("b"), [[0, 1], [2, 3]])
        assert z.read_scalar("s", "U", "text") == "x"
        with pytest.raises(InputError, match="'a' must be text"):
            z.read_scalar("a", "U", "text")


# ---------------------------------------------------------- 3. light JSON

_CONV = "prtkit-sh-v1: real orthonormal, k=l(l+1)+m, no Condon-Shortley phase, +Y polar axis, glTF frame"


def _light_text(coefficients, order: int = 1, **extra) -> str:
    doc = {"format": "prtkit-light", "version": 1, "order": order, "convention": _CONV, **extra}
    return json.dumps(doc)[:-1] + ', "coefficients": ' + coefficients + "}"


@pytest.mark.parametrize(
    "text,message",
    [
        ('{"a": ' * 50_000 + "1" + "}" * 50_000, "nested too deeply"),
        (_light_text("[" * 50_000 + "]" * 50_000), "nested too deeply"),
        (_light_text("[[1e31, 0, 0]]"), "exceeds 1e+30"),
        (_light_text("[[1" + "0" * 400 + ", 0, 0]]"), "coefficient row 0"),
        (_light_text("[[1e400, 0, 0]]"), "coefficient row 0"),
        (_light_text("[[NaN, 0, 0]]"), "NaN"),
        (_light_text("[[1, 2]]"), "row 0 is not [r, g, b]"),
        (_light_text("[1]"), "row 0 is not [r, g, b]"),
        (_light_text("[[1, 2, 3]]", order=[[3]]), '"order" must be an integer'),
        (_light_text("[[1, 2, 3]]").replace('"prtkit-light"', "[[[2]]]"), "format is a JSON array"),
    ],
)
def test_bad_light_json_refused(tmp_path, text, message):
    bad = tmp_path / "bad.json"
    bad.write_text(text)
    refused(load_light, bad, message)


def test_bad_light_json_cli(tmp_path):
    # Before: a RecursionError traceback.
    b = tmp_path / "b.npz"
    save_bake(b, small_bake())
    bad = tmp_path / "bad.json"
    bad.write_text('{"a": ' * 50_000 + "1" + "}" * 50_000)
    out = tmp_path / "out.npz"
    r = run_prtkit(["relight", b, "--light", bad, "-o", out], tmp_path)
    assert str(bad) in assert_refused(r, tmp_path, [out], "nested too deeply")


def test_light_json_size_limit(tmp_path):
    p = good_light(tmp_path / "l.json")
    size = p.stat().st_size
    with env(PRTKIT_MAX_JSON_BYTES=size - 1):
        with pytest.raises(InputError, match=f"light file is {size:,} bytes, over the limit of {size - 1:,}"):
            load_light(p)
    with env(PRTKIT_MAX_JSON_BYTES=size):
        assert load_light(p).shape == (9, 3)


def test_save_light_refuses_what_load_would(tmp_path):
    with pytest.raises(ValueError, match="exceeds"):
        save_light(tmp_path / "l.json", np.full((1, 3), 2e30))
    assert not (tmp_path / "l.json").exists()


# ------------------------------------------------------ 4. environment maps


def _faces(folder: Path, sizes) -> Path:
    folder.mkdir()
    for name, s in zip(("px", "nx", "py", "ny", "pz", "nz"), sizes):
        write_image(folder / f"{name}.png", np.full((s, s, 3), 0.5))
    return folder


@pytest.mark.parametrize(
    "case,message",
    [
        ("cross_wrong_aspect", "cross-h cubemap needs 4:3"),
        ("mismatched_faces", "all faces must be the same size"),
        ("face_bomb", "over the limit"),
        ("non_square_face", "faces must be square"),
        ("nan_pixels", "NaN or Inf"),
        ("too_bright", "over the 1e+30 a light may hold"),
    ],
)
def test_bad_environment_maps_refused(tmp_path, case, message):
    layout = "auto"
    if case == "cross_wrong_aspect":
        src = tmp_path / "e.exr"
        write_image(src, np.ones((8, 16, 3)))
        layout = "cross-h"
    elif case == "mismatched_faces":
        src = _faces(tmp_path / "cube", [4, 4, 4, 8, 4, 4])
    elif case == "face_bomb":
        src = _faces(tmp_path / "cube", [4] * 6)
        png_claim(src / "ny.png", 100_000, 100_000)
    elif case == "non_square_face":
        src = _faces(tmp_path / "cube", [4] * 6)
        write_image(src / "pz.png", np.ones((4, 8, 3)))
    elif case == "nan_pixels":
        src = tmp_path / "e.exr"
        px = np.ones((8, 16, 3), np.float32)
        px[3, 4, 0] = np.nan
        write_image(src, px)
    else:
        src = tmp_path / "e.exr"
        write_image(src, np.full((8, 16, 3), 3e38, np.float32))
    with pytest.raises(InputError) as exc:
        project_environment(load_environment(src, layout), 3)
    assert message in str(exc.value) and "\n" not in str(exc.value)
    assert str(exc.value).startswith(str(src))


@pytest.mark.parametrize("case", ["face_bomb", "too_bright"])
def test_bad_environment_maps_cli(tmp_path, case):
    if case == "face_bomb":
        src = _faces(tmp_path / "cube", [4] * 6)
        bomb = png_claim(src / "ny.png", 100_000, 100_000)
        message = f"{bomb}: image of 100000 x 100000"
    else:  # before: exit 0 and a light file of 1e39 coefficients that nothing could use
        src = tmp_path / "e.exr"
        write_image(src, np.full((8, 16, 3), 3e38, np.float32))
        message = f"{src}: radiance up to 3e+38"
    out = tmp_path / "x.json"
    assert_refused(run_prtkit(["light", src, "-o", out], tmp_path), tmp_path, [out], message)


def test_faces_checked_before_decoding(tmp_path, monkeypatch):
    # A mismatched set is refused from the headers alone: no face is decoded.
    src = _faces(tmp_path / "cube", [4, 4, 4, 4, 4, 8])
    import prtkit.lights.envmap as envmap

    def no_decoding(*a, **k):
        raise AssertionError("decoded a face before checking the headers")

    monkeypatch.setattr(envmap, "read_image", no_decoding)
    with pytest.raises(InputError, match="all faces must be the same size"):
        load_environment(src)


# ----------------------------------------------- 5. property-based corruption

_PROPERTY = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _corrupt(data: bytes, edits) -> bytes:
    """Apply (kind, position, value) edits: flip a byte, truncate, or insert bytes."""
    b = bytearray(data)
    for kind, pos, value in edits:
        if not b:
            break
        i = pos % len(b)
        if kind == "flip":
            b[i] ^= value or 1
        elif kind == "cut":
            del b[i:]
        else:
            b[i:i] = bytes([value]) * (1 + value % 7)
    return bytes(b)


EDITS = st.lists(
    st.tuples(st.sampled_from(["flip", "flip", "flip", "cut", "insert"]), st.integers(0, 1 << 20), st.integers(0, 255)),
    min_size=1,
    max_size=6,
)


@pytest.fixture(scope="module")
def valid_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("valid")
    save_bake(d / "b.npz", small_bake())
    good_light(d / "l.json")
    px = np.random.default_rng(1).random((8, 16, 3)).astype(np.float32) * 4
    for ext in (".hdr", ".png", ".exr"):
        write_image(d / f"i{ext}", px)
    return _Files({p.name: p.read_bytes() for p in d.iterdir()})


class _Files(dict):
    """The valid files' bytes by name; a short repr keeps failure reports readable."""

    def __repr__(self) -> str:
        return f"<valid files {', '.join(self)}>"


def _check(path: Path, load, kind) -> None:
    try:
        got = load(path)
    except InputError as exc:
        assert str(exc).startswith(str(path)) and "\n" not in str(exc)
    else:
        assert isinstance(got, kind)


@_PROPERTY
@given(edits=EDITS)
def test_corrupt_bake_npz(tmp_path, valid_files, edits):
    p = tmp_path / "c.npz"
    p.write_bytes(_corrupt(valid_files["b.npz"], edits))
    _check(p, load_bake, Bake)


@_PROPERTY
@given(
    member=st.sampled_from(
        ["positions", "normals", "faces", "transfer", "order", "mode", "meta", "convention", "seed"]
    ),
    value=st.one_of(
        st.integers(-(2**70), 2**70).map(lambda v: np.array(v if abs(v) < 2**63 else str(v))),
        st.text(max_size=30).map(np.array),
        st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=12).map(np.array),
        st.sampled_from([(0,), (42,), (42, 3), (42, 3, 9), (42, 1, 9), (3, 3), (80, 3)]).flatmap(
            lambda s: st.sampled_from(["f4", "i8", "u1", "f8", "U3", "?", "c8"]).map(lambda t: np.ones(s, dtype=t))
        ),
        st.none(),
    ),
)
def test_bake_npz_with_a_member_replaced(tmp_path, valid_files, member, value):
    (tmp_path / "v.npz").write_bytes(valid_files["b.npz"])
    with np.load(tmp_path / "v.npz") as z:
        arrays = {k: z[k] for k in z.files}
    p = tmp_path / "m.npz"
    p.write_bytes(_with(arrays, **{member: value}))
    _check(p, load_bake, Bake)


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=10),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=12,
)


@_PROPERTY
@given(edits=EDITS)
def test_corrupt_light_json_bytes(tmp_path, valid_files, edits):
    p = tmp_path / "c.json"
    p.write_bytes(_corrupt(valid_files["l.json"], edits))
    _check(p, load_light, np.ndarray)


@_PROPERTY
@given(
    key=st.sampled_from(["format", "version", "order", "convention", "coefficients", "source", "extra"]),
    value=JSON_VALUES,
    row=st.integers(0, 8),
)
def test_light_json_with_a_value_replaced(tmp_path, valid_files, key, value, row):
    doc = json.loads(valid_files["l.json"])
    if key == "coefficients" and row % 2:
        doc["coefficients"][row] = value  # one row replaced
    else:
        doc[key] = value
    p = tmp_path / "v.json"
    p.write_text(json.dumps(doc))
    _check(p, load_light, np.ndarray)


@_PROPERTY
@given(ext=st.sampled_from([".hdr", ".png", ".exr"]), edits=EDITS)
def test_corrupt_images(tmp_path, valid_files, ext, edits):
    p = tmp_path / f"c{ext}"
    p.write_bytes(_corrupt(valid_files[f"i{ext}"], edits))
    # A small pixel limit: a corrupted header must not make a decoder allocate much, here or ever.
    with env(PRTKIT_MAX_IMAGE_PIXELS=1 << 16):
        _check(p, read_image, Image)
