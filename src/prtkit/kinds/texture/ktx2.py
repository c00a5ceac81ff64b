"""KTX 2.0 lightmaps: one uncompressed 2D level of VK_FORMAT_R16G16B16A16_SFLOAT (``prtkit relight -o X.ktx2``).

The container of the Khronos KTX 2.0 specification
(registry.khronos.org/KTX/specs/2.0/ktxspec.v2.html), written by hand for the
one case prtkit needs: the 12-byte identifier; the header (vkFormat 97,
typeSize 2, pixelWidth W, pixelHeight H, pixelDepth 0, layerCount 0,
faceCount 1, levelCount 1, supercompressionScheme 0); the index (DFD, KVD and
SGD offsets and lengths); the level index (one level); the Data Format
Descriptor (one basic block: colour model RGBSDA, BT.709 primaries, linear
transfer, straight alpha, 8 bytes per texel, four 16-bit samples R, G, B, A
with the FLOAT and SIGNED qualifiers and lower/upper -1.0/1.0 as IEEE
floats, as the Khronos Data Format specification gives for SFLOAT formats);
the key/value data (``KTXorientation`` "rd": rows top first, as glTF's v and
the bake's texel rows; ``KTXwriter``); then the texels, row by row, each R,
G, B, A as little-endian binary16, the level 8-byte aligned.
"""

from __future__ import annotations

import struct

import numpy as np

IDENTIFIER = b"\xabKTX 20\xbb\r\n\x1a\n"
VK_FORMAT_R16G16B16A16_SFLOAT = 97
#: The largest finite binary16 value: a lightmap beyond it cannot be written as RGBA16F.
HALF_MAX = 65504.0

_HEADER = struct.Struct("<9I")  # vkFormat .. supercompressionScheme
_INDEX = struct.Struct("<4I2Q")  # dfd offset, length; kvd offset, length; sgd offset, length
_LEVEL = struct.Struct("<3Q")  # byteOffset, byteLength, uncompressedByteLength
_KHR_DF_SAMPLE_FLOAT_SIGNED = 0x80 | 0x40


def _dfd() -> bytes:
    """The Data Format Descriptor of RGBA16F: its total size, then one basic descriptor block of 4 samples."""
    samples = b"".join(
        struct.pack(
            "<HBBI2I",
            16 * i,  # bitOffset
            15,  # bitLength - 1
            _KHR_DF_SAMPLE_FLOAT_SIGNED | channel,  # channelType: qualifiers | channel id
            0,  # samplePosition0..3
            0xBF800000,  # sampleLower: -1.0f
            0x3F800000,  # sampleUpper: 1.0f
        )
        for i, channel in enumerate((0, 1, 2, 15))  # R, G, B, A (KHR_DF_CHANNEL_RGBSDA_ALPHA = 15)
    )
    block_size = 24 + len(samples)
    block = struct.pack(
        "<IIBBBB4B8B",
        0,  # vendorId 0 (Khronos) | descriptorType 0 (basic) << 17
        2 | block_size << 16,  # versionNumber 2 (KDF 1.3) | descriptorBlockSize
        1,  # colorModel: KHR_DF_MODEL_RGBSDA
        1,  # colorPrimaries: KHR_DF_PRIMARIES_BT709
        1,  # transferFunction: KHR_DF_TRANSFER_LINEAR
        0,  # flags: straight alpha
        0,
        0,
        0,
        0,  # texelBlockDimension0..3 (each the dimension - 1)
        8,
        0,
        0,
        0,
        0,
        0,
        0,
        0,  # bytesPlane0..7
    )
    return struct.pack("<I", 4 + len(block) + len(samples)) + block + samples


def _kvd(writer: str) -> bytes:
    """Key/value data, sorted by key, each entry padded to 4 bytes."""
    out = b""
    for key, value in sorted({"KTXorientation": "rd", "KTXwriter": writer}.items()):
        kv = key.encode() + b"\0" + value.encode() + b"\0"
        out += struct.pack("<I", len(kv)) + kv + b"\0" * (-len(kv) % 4)
    return out


def ktx2_rgba16f(rgba: np.ndarray, writer: str = "prtkit") -> bytes:
    """(H, W, 4) values -> the bytes of a KTX 2.0 file of one RGBA16F level (rows top first); ValueError for
    values a half float cannot hold (non-finite, or beyond +-65504).

    Examples
    --------
    The file starts with the KTX 2.0 identifier; values a half float cannot hold are refused.

    >>> data = ktx2_rgba16f(np.zeros((2, 3, 4)))
    >>> data[:12] == bytes([0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A])
    True
    >>> ktx2_rgba16f(np.full((1, 1, 4), 1e5))
    Traceback (most recent call last):
    ...
    ValueError: values beyond the half-float range +-65504 (largest 100000)
    """
    a = np.asarray(rgba, np.float32)
    if a.ndim != 3 or a.shape[2] != 4 or a.shape[0] < 1 or a.shape[1] < 1:
        raise ValueError(f"expected (H, W, 4) texels, got {a.shape}")
    if not np.all(np.isfinite(a)) or np.abs(a).max() > HALF_MAX:
        raise ValueError(f"values beyond the half-float range +-{HALF_MAX:g} (largest {np.abs(a).max():.6g})")
    h, w = a.shape[:2]
    texels = np.ascontiguousarray(a.astype("<f2")).tobytes()
    dfd, kvd = _dfd(), _kvd(writer)
    dfd_at = len(IDENTIFIER) + _HEADER.size + _INDEX.size + _LEVEL.size
    kvd_at = dfd_at + len(dfd)
    end = kvd_at + len(kvd)
    level_at = end + (-end % 8)  # lcm(texel block size 8, 4)
    head = _HEADER.pack(VK_FORMAT_R16G16B16A16_SFLOAT, 2, w, h, 0, 0, 1, 1, 0)
    index = _INDEX.pack(dfd_at, len(dfd), kvd_at, len(kvd), 0, 0)
    level = _LEVEL.pack(level_at, len(texels), len(texels))
    out = IDENTIFIER + head + index + level + dfd + kvd
    return out + b"\0" * (level_at - len(out)) + texels
