"""prtkit.io.images: round trips against files written by the libraries directly, and bad input."""

from __future__ import annotations

import cv2
import numpy as np
import OpenEXR
import pytest
from PIL import Image as PILImage

from prtkit.errors import InputError
from prtkit.io.images import linear_to_srgb, read_image, srgb_to_linear, write_image

RNG = np.random.default_rng(7)


def _write_exr(path, rgb, dtype=np.float32, compression=OpenEXR.ZIP_COMPRESSION, separate=False):
    header = {"compression": compression, "type": OpenEXR.scanlineimage}
    a = np.ascontiguousarray(rgb, dtype=dtype)
    chans = {"R": a[..., 0].copy(), "G": a[..., 1].copy(), "B": a[..., 2].copy()} if separate else {"RGB": a}
    with OpenEXR.File(header, chans) as f:
        f.write(str(path))


@pytest.mark.parametrize(
    "dtype,compression,separate",
    [
        (np.float32, OpenEXR.ZIP_COMPRESSION, False),
        (np.float16, OpenEXR.PIZ_COMPRESSION, True),
        (np.float16, OpenEXR.NO_COMPRESSION, False),
    ],
)
def test_exr_round_trip(tmp_path, dtype, compression, separate):
    rgb = (RNG.random((16, 32, 3)) * 50).astype(dtype)
    p = tmp_path / "a.exr"
    _write_exr(p, rgb, dtype, compression, separate)
    im = read_image(p)
    assert im.pixels.shape == (16, 32, 3) and im.pixels.dtype == np.float32
    np.testing.assert_array_equal(im.pixels, rgb.astype(np.float32))
    assert im.n_clamped == 0


def test_exr_lossy_dwab_and_negative_clamp(tmp_path):
    rgb = np.full((32, 64, 3), 0.5, np.float32)
    rgb[10:12, 20:22] = 20000.0  # a "sun": DWAB rings around it
    p = tmp_path / "sun.exr"
    _write_exr(p, rgb, np.float16, OpenEXR.DWAB_COMPRESSION)
    with OpenEXR.File(str(p)) as f:
        raw = f.channels()["RGB"].pixels
    im = read_image(p)
    assert im.n_clamped == int((raw < 0).sum())
    assert im.pixels.min() >= 0.0
    raw_clamped = np.maximum(raw.astype(np.float32), 0)
    np.testing.assert_array_equal(im.pixels, raw_clamped)
    assert read_image(p, clamp_negative=False).pixels.min() == raw.astype(np.float32).min()


def test_exr_negative_pixels_are_clamped_and_counted(tmp_path):
    rgb = np.ones((4, 8, 3), np.float32)
    rgb[1, 2] = [-0.5, 0.2, -3.0]
    p = tmp_path / "neg.exr"
    _write_exr(p, rgb)
    im = read_image(p)
    assert im.n_clamped == 2
    assert im.pixels[1, 2].tolist() == [0.0, pytest.approx(0.2), 0.0]


def test_exr_grey_channel(tmp_path):
    y = RNG.random((8, 16)).astype(np.float32)
    p = tmp_path / "y.exr"
    with OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}, {"Y": y}) as f:
        f.write(str(p))
    im = read_image(p)
    np.testing.assert_array_equal(im.pixels, np.repeat(y[:, :, None], 3, axis=2))


def test_hdr_round_trip_bgr_to_rgb(tmp_path):
    rgb = np.zeros((8, 16, 3), np.float32)
    rgb[..., 0] = 4.0  # pure red, so a channel swap cannot pass
    rgb[..., 2] = 0.25
    p = tmp_path / "a.hdr"
    assert cv2.imwrite(str(p), rgb[:, :, ::-1])
    im = read_image(p)
    np.testing.assert_allclose(im.pixels, rgb, rtol=1 / 128)
    assert im.pixels[0, 0, 0] > 3.9 and im.pixels[0, 0, 1] == 0


def test_png_8_and_16_bit_srgb_decoded(tmp_path):
    v8 = RNG.integers(0, 256, (6, 12, 3), dtype=np.uint8)
    p8 = tmp_path / "a.png"
    PILImage.fromarray(v8, "RGB").save(p8)
    np.testing.assert_allclose(read_image(p8).pixels, srgb_to_linear(v8 / 255.0), rtol=1e-6, atol=1e-7)
    v16 = RNG.integers(0, 65536, (6, 12, 3), dtype=np.uint16)
    p16 = tmp_path / "b.png"
    assert cv2.imwrite(str(p16), v16[:, :, ::-1])
    np.testing.assert_allclose(read_image(p16).pixels, srgb_to_linear(v16 / 65535.0), rtol=1e-6, atol=1e-7)


def test_jpeg_reads_as_linear(tmp_path):
    p = tmp_path / "a.jpg"
    PILImage.fromarray(np.full((8, 8, 3), 188, np.uint8)).save(p, quality=100)
    px = read_image(p).pixels
    assert px.shape == (8, 8, 3)
    np.testing.assert_allclose(px, srgb_to_linear(188 / 255.0), atol=2e-3)  # ~0.5 linear


def test_srgb_curve_inverse_and_known_values():
    x = np.linspace(0, 1, 101)
    np.testing.assert_allclose(srgb_to_linear(linear_to_srgb(x)), x, atol=1e-12)
    assert srgb_to_linear(0.5) == pytest.approx(0.214041, abs=1e-6)


def test_write_image_round_trips(tmp_path):
    rgb = (RNG.random((8, 16, 3)) * 10).astype(np.float32)
    write_image(tmp_path / "w.exr", rgb)
    np.testing.assert_array_equal(read_image(tmp_path / "w.exr").pixels, rgb)
    write_image(tmp_path / "w.hdr", rgb)
    # RGBE shares one exponent per pixel: 8-bit mantissas relative to the largest channel.
    err = np.abs(read_image(tmp_path / "w.hdr").pixels - rgb)
    assert np.all(err <= rgb.max(axis=2, keepdims=True) / 128)
    write_image(tmp_path / "w.png", rgb / 10)
    np.testing.assert_allclose(read_image(tmp_path / "w.png").pixels, rgb / 10, atol=0.01)


# ------------------------------------------------------------------ bad input


def _one_line(exc, path):
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith(str(path))
    return msg


@pytest.mark.parametrize("ext", [".exr", ".hdr", ".png", ".jpg"])
def test_truncated_files(tmp_path, ext, capfd):
    rgb = (RNG.random((64, 128, 3)) * 4).astype(np.float32)
    full = tmp_path / f"full{ext}"
    if ext == ".exr":
        _write_exr(full, rgb, np.float16)
    elif ext == ".hdr":
        cv2.imwrite(str(full), rgb)
    else:
        cv2.imwrite(str(full), (np.clip(rgb / 4, 0, 1) * 255).astype(np.uint8))
    data = full.read_bytes()
    cut = tmp_path / f"cut{ext}"
    cut.write_bytes(data[: len(data) // 2])
    capfd.readouterr()
    with pytest.raises(InputError) as e:
        read_image(cut)
    assert "truncated or corrupt" in _one_line(e, cut)
    out, err = capfd.readouterr()
    assert out == "" and err == ""  # native decoders' chatter is captured


@pytest.mark.parametrize(
    "content,ext,problem",
    [
        (b"", ".exr", "empty"),
        (b"not an image at all", ".hdr", "cannot decode"),
        (b"not an image at all", ".exr", "cannot decode"),
        (b"\x89PNG garbage", ".png", "cannot decode"),
    ],
)
def test_unreadable_files(tmp_path, content, ext, problem):
    p = tmp_path / f"bad{ext}"
    p.write_bytes(content)
    with pytest.raises(InputError) as e:
        read_image(p)
    assert problem in _one_line(e, p)


def test_missing_file_and_unknown_extension(tmp_path):
    with pytest.raises(InputError) as e:
        read_image(tmp_path / "nope.exr")
    assert "no such file" in _one_line(e, tmp_path / "nope.exr")
    (tmp_path / "a.tga").write_bytes(b"x")
    with pytest.raises(InputError) as e:
        read_image(tmp_path / "a.tga")
    assert "unknown image type" in _one_line(e, tmp_path / "a.tga")


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nan_inf_pixels(tmp_path, bad):
    rgb = np.ones((4, 8, 3), np.float32)
    rgb[2, 5, 1] = bad
    p = tmp_path / "nan.exr"
    _write_exr(p, rgb)
    with pytest.raises(InputError) as e:
        read_image(p)
    msg = _one_line(e, p)
    assert "NaN or Inf" in msg and "row 2, column 5" in msg
