"""The wavelet shadow fields' cache ``<scene>.wfields.npz`` and each field's stored look-up error.

One file beside the scene (as ``<scene>.fields.npz`` holds the SH fields): per field J the members
``key_J`` (SHA-256 of the mesh and the options), ``center_J``, ``bound_J``, ``radii_J``, ``indices_J``
(S, T, P, K) int32, ``values_J`` (S, T, P, K) float32, ``size_J`` (the cube size N) and ``error_J``, and the
cache's ``version``.  ``prtkit info SCENE.wfields.npz`` describes it (the ``fields`` kind).

The look-up error (:func:`wavelet_field_error`) is measured as :mod:`.field_error` does for SH fields: a
probe field of the same mesh, untruncated, at points between the field's samples
(:func:`~prtkit.kinds.dynamic.field_error.probe_options`), against the field's look-up there; both turned
into the object's frame by the same resampling, so it measures the interpolation and the top-K cut, as the
relative rms over texels weighted by their solid angle.

Example
-------
>>> import tempfile, trimesh
>>> from prtkit.transfer.wavelet_field import WaveletFieldOptions, bake_wavelet_field
>>> ball, opt = trimesh.creation.icosphere(0, radius=0.5), WaveletFieldOptions(2, 8, shells=2, n_theta=3, n_phi=4)
>>> f = bake_wavelet_field(ball.vertices, ball.faces, opt)
>>> with tempfile.TemporaryDirectory() as d:
...     _ = (Path(d) / "s.wfields.npz").write_bytes(wavelet_fields_npz({"k": f}, {"k": 0.5}))
...     back = load_wavelet_fields_cache(Path(d) / "s.wfields.npz")
>>> list(back), bool(np.array_equal(back["k"][0].values, f.values)), back["k"][1]
(['k'], True, 0.5)
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from pathlib import Path

import numpy as np

from ... import wavelet
from ...errors import InputError
from ...geometry.mesh import Mesh
from ...io.npz import deterministic_npz
from ...transfer.shadow_field import FieldOptions, sample_points
from ...transfer.wavelet_field import WaveletFieldOptions, WaveletOcclusionField, bake_wavelet_field, sample_frames
from .field_error import ERROR_DIGITS, probe_options
from .fields import cache_members, common_members, field_cache, float_member, member_pattern

WAVELET_FIELDS_CACHE_VERSION = 1
SUFFIX = ".wfields.npz"
#: The wavelet source fields' cache (:mod:`.wavelet_sources`), in this layout: one entry per colour channel.
SOURCES_SUFFIX = ".wsources.npz"
#: This cache's own tables per field J, beside the members every field cache holds (fields.COMMON_MEMBERS).
TABLES = ("indices", "values", "size")
#: The members of field J (the cache's only other member is ``version``).
MEMBER = member_pattern(TABLES)


def wavelet_fields_cache_path(path) -> Path:
    """``<scene>.wfields.npz`` beside the scene.

    >>> wavelet_fields_cache_path("/data/room.glb").as_posix()
    '/data/room.wfields.npz'
    """
    p = Path(path)
    return p.with_name(p.stem + SUFFIX)


def wavelet_field_key(mesh: Mesh, options: WaveletFieldOptions) -> str:
    """SHA-256 of the cache version, the options and the mesh's vertices (float64) and faces (int64).

    >>> tri = Mesh(np.eye(3), np.array([[0, 1, 2]]), np.eye(3))
    >>> a, b = wavelet_field_key(tri, WaveletFieldOptions(8, 64)), wavelet_field_key(tri, WaveletFieldOptions(8, 32))
    >>> a == b, len(a)
    (False, 64)
    """
    h = hashlib.sha256(repr((WAVELET_FIELDS_CACHE_VERSION, sorted(options.fields().items()))).encode())
    h.update(np.ascontiguousarray(mesh.positions, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype="<i8").tobytes())
    return h.hexdigest()


def wavelet_fields_npz(fields: dict[str, WaveletOcclusionField], errors: dict[str, float] | None = None) -> bytes:
    """Deterministic .npz bytes of ``fields`` by key (sorted), with each error where ``errors`` has it."""
    data = cache_members(WAVELET_FIELDS_CACHE_VERSION, fields, errors)
    for j, (_, f) in enumerate(sorted(fields.items())):
        data[f"indices_{j}"] = np.asarray(f.indices, dtype=np.int32)
        data[f"values_{j}"] = np.asarray(f.values, dtype=np.float32)
        data[f"size_{j}"] = np.array(f.size, dtype=np.int64)
    return deterministic_npz(data)


class OtherVersion(InputError):
    """A wavelet-field cache another prtkit wrote (no ``version`` member, or another one)."""


def load_wavelet_fields_cache(p: Path, options: WaveletFieldOptions | None = None) -> dict:
    """(field, error or None) by key of cache ``p``: every field, or those of ``options``' grid, cube size and
    terms only.  Each member checked: InputError naming ``p`` for a link, members prtkit never writes, bad
    shapes or types, indices outside 0..6 N^2 - 1, NaN; :class:`OtherVersion` for another version."""
    p = Path(p)
    out: dict[str, tuple[WaveletOcclusionField, float | None]] = {}
    what = "wavelet shadow-field cache"
    with field_cache(p, WAVELET_FIELDS_CACHE_VERSION, OtherVersion, what, MEMBER, TABLES) as (z, fields):
        for j, (key, have) in fields.items():
            size = z.read_scalar(f"size_{j}", "iu", "an integer")
            try:
                n = wavelet.check_cube_size(int(size))
            except ValueError:
                raise InputError(p, f"'size_{j}' is {size}, not a cube size (a power of two)") from None
            grid, idt = z.header(f"indices_{j}")
            vgrid, vdt = z.header(f"values_{j}")
            if len(grid) != 4 or min(grid) < 1 or idt != np.dtype("<i4") or vgrid != grid or vdt.kind != "f":
                raise InputError(p, f"'indices_{j}', 'values_{j}' must be int32 and floats of one shape (S, T, P, K)")
            if options is not None and (grid, n) != (
                (options.shells, options.n_theta, options.n_phi, options.terms),
                options.cube_size,
            ):
                continue  # another grid (its key differs too): not ours to read
            idx = z.read(f"indices_{j}")
            if idx.min() < 0 or idx.max() >= 6 * n * n:
                raise InputError(p, f"'indices_{j}' must lie in 0..{6 * n * n - 1}")
            radii, bound, center, error = common_members(z, p, j, grid[0], have)
            values = float_member(z, p, f"values_{j}", grid).astype(np.float32, copy=False)
            out[key] = (WaveletOcclusionField(center, bound, radii, idx, values, n), error)
    return out


def probe_wavelet_options(options: WaveletFieldOptions) -> WaveletFieldOptions:
    """The probe's options: shells and directions between the field's (as the SH fields' probe), untruncated.

    >>> p = probe_wavelet_options(WaveletFieldOptions(8, 64))
    >>> p.shells, p.n_theta, p.n_phi, p.terms
    (11, 6, 7, 384)
    """
    sh = FieldOptions(
        shells=options.shells, inner=options.inner, outer=options.outer, n_theta=options.n_theta, n_phi=options.n_phi
    )
    q = probe_options(sh)
    n = options.cube_size
    return dataclasses.replace(
        options, terms=6 * n * n, shells=q.shells, inner=q.inner, outer=q.outer, n_theta=q.n_theta, n_phi=q.n_phi
    )


def wavelet_field_error(
    positions, faces, field: WaveletOcclusionField, options: WaveletFieldOptions, threads: int | None = None
) -> float:
    """Relative rms (solid-angle weighted) of ``field``'s look-up against an untruncated probe between its
    samples (module docstring); 0.0 when the probe sees nothing; :data:`ERROR_DIGITS` significant digits."""
    # Imported here: the look-up pulls in scipy, and ``prtkit info`` / the kind registry read this module.
    from ...relight.wavelet_field import posed_cubes, resample_cubes

    opt = probe_wavelet_options(options)
    probe = bake_wavelet_field(positions, faces, opt, threads=threads)
    pts = sample_points(probe.center, probe.radii, opt.n_theta, opt.n_phi).reshape(-1, 3)
    frames = np.broadcast_to(sample_frames(opt.n_theta, opt.n_phi), (opt.shells, opt.n_theta, opt.n_phi, 3, 3))
    n = options.cube_size
    exact_local = wavelet.wavelet_to_cube(probe.dense().reshape(len(pts), -1), n).reshape(len(pts), -1)
    exact = resample_cubes(exact_local, frames.reshape(-1, 3, 3), n)
    got = posed_cubes(field, pts, np.eye(3), np.zeros(3))
    w = wavelet.texel_solid_angles(n).reshape(-1)
    den = float(np.sum(exact * exact * w))
    if den == 0.0:
        return 0.0
    return float(f"{math.sqrt(float(np.sum((got - exact) ** 2 * w)) / den):.{ERROR_DIGITS}g}")


__all__ = [
    "MEMBER",
    "OtherVersion",
    "SUFFIX",
    "TABLES",
    "WAVELET_FIELDS_CACHE_VERSION",
    "load_wavelet_fields_cache",
    "probe_wavelet_options",
    "wavelet_field_error",
    "wavelet_field_key",
    "wavelet_fields_cache_path",
    "wavelet_fields_npz",
]
