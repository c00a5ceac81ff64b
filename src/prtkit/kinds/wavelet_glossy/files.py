"""The glossy wavelet bake's .npz (docs/format-bake.md, "Glossy wavelet bakes"; docs/wavelet.md).

Members: ``format`` ("prtkit-wavelet-glossy-bake"), ``version``, ``basis`` ("wavelet_glossy"), ``positions``,
``normals``, ``faces``, ``mode``, ``meta`` (JSON: ``material``, ...), ``cube_size``, ``bits``, ``brdf_terms``
K, ``diffuse_row`` (0 | 1), ``diffuse`` (3,) and ``specular`` (3,) float64, the factored BRDF -- ``brdf_view``
and ``brdf_light`` (K, M, M) float32, ``brdf_sigma`` (P,) float64 -- and the transfer by coefficient as the
diffuse wavelet bake's, with V R rows of one channel: ``wavelet_indptr`` (6 N^2 + 1,), ``wavelet_rows``,
``wavelet_values``, ``wavelet_step`` (V R,).  A compressed bake (``prtkit compress``) holds no wavelet entries
and adds ``compression`` ("cpca"), ``cpca_sets`` R and, per row set r, ``k{r}_cpca_*`` members as an SH
CPCA bake's ``cpca_*`` (:mod:`.files_cpca`).  Every header is checked against the mesh, K, M and the cube size
before its data is read (:class:`prtkit.io.npz.NpzReader`), then the whole bake is validated.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ...errors import InputError
from ...io.atomic import atomic_path
from ...io.npz import NpzReader, deterministic_npz
from ...transfer.separable_brdf import MAX_BRDF_TERMS, MAX_RESOLUTION, SeparableBRDF
from ...wavelet import BITS, SparseTransfer, check_cube_size, value_dtype
from ..common.members import read_mesh, read_meta, require
from .files_cpca import compressed_members, read_compressed
from .model import (
    BASIS_WAVELET_GLOSSY,
    WAVELET_GLOSSY_FORMAT,
    WAVELET_GLOSSY_VERSION,
    WaveletGlossyBake,
    validate_wavelet_glossy,
)


def save_wavelet_glossy_npz(path, bake: WaveletGlossyBake) -> None:
    """Write a glossy wavelet bake as .npz, atomically and deterministically."""
    if Path(path).suffix.lower() != ".npz":
        raise InputError(path, "a glossy wavelet bake is written as .npz")
    validate_wavelet_glossy(bake, path)
    t, b = bake.transfer, bake.brdf
    meta = {**bake.meta, "basis": BASIS_WAVELET_GLOSSY, "cube_size": t.size, "bits": t.bits}
    arrays = {
        "format": np.array(WAVELET_GLOSSY_FORMAT),
        "version": np.array(WAVELET_GLOSSY_VERSION),
        "basis": np.array(BASIS_WAVELET_GLOSSY),
        "positions": bake.positions.astype(np.float32),
        "normals": bake.normals.astype(np.float32),
        "faces": bake.faces.astype(np.uint32),
        "mode": np.array(bake.mode),
        "meta": np.array(json.dumps(meta, sort_keys=True)),
        "cube_size": np.array(t.size),
        "bits": np.array(t.bits),
        "brdf_terms": np.array(b.terms),
        "diffuse_row": np.array(int(bool(bake.diffuse_row))),
        "diffuse": np.asarray(bake.diffuse, np.float64),
        "specular": np.asarray(bake.specular, np.float64),
        "brdf_view": b.view_table.astype(np.float32),
        "brdf_light": b.light_table.astype(np.float32),
        "brdf_sigma": b.sigma.astype(np.float64),
        "wavelet_indptr": t.indptr.astype(np.int64),
        "wavelet_rows": t.rows.astype(np.int32),
        "wavelet_values": t.values.astype(value_dtype(t.bits)),
        "wavelet_step": t.step.astype(np.float32),
    }
    if bake.compressed is not None:
        arrays.update(compressed_members(bake.compressed))
    data = deterministic_npz(arrays)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


_REQUIRED = (
    "positions", "normals", "faces", "mode", "cube_size", "bits", "brdf_terms", "diffuse_row", "diffuse",
    "specular", "brdf_view", "brdf_light", "brdf_sigma", "wavelet_indptr", "wavelet_rows", "wavelet_values",
    "wavelet_step",
)  # fmt: skip


def load_wavelet_glossy_npz(path) -> WaveletGlossyBake:
    """Read a glossy wavelet .npz bake; one-line InputError naming the file when it is not a valid one."""
    p = Path(path)
    with NpzReader(p) as z:
        require(z, p, _REQUIRED, "glossy wavelet bake")
        basis = z.read_scalar("basis", "U", "a text") if "basis" in z else None
        if basis != BASIS_WAVELET_GLOSSY:
            raise InputError(p, f"basis {basis!r} is not a glossy wavelet bake")
        mode = z.read_scalar("mode", "U", "a text")
        n, bits = z.read_scalar("cube_size", "iu", "an integer"), z.read_scalar("bits", "iu", "an integer")
        k, d0 = z.read_scalar("brdf_terms", "iu", "an integer"), z.read_scalar("diffuse_row", "iu", "an integer")
        try:
            n = check_cube_size(n)
        except ValueError as exc:
            raise InputError(p, str(exc)) from None
        if bits not in BITS or not 1 <= k <= MAX_BRDF_TERMS or d0 not in (0, 1):
            raise InputError(p, f"bits {bits} (one of {BITS}), brdf_terms {k} (1..{MAX_BRDF_TERMS}), diffuse_row {d0}")
        meta = read_meta(z, p)
        positions, normals, faces, v = read_mesh(z, p)
        shape, _ = z.header("brdf_view")
        m = shape[1] if len(shape) == 3 else -1
        if not 4 <= m <= MAX_RESOLUTION:
            raise InputError(p, f"'brdf_view' has shape {shape}, expected ({k}, M, M) with M in 4..{MAX_RESOLUTION}")
        _expect(z, p, "brdf_view", (k, m, m), "f")
        _expect(z, p, "brdf_light", (k, m, m), "f")
        s_shape, _ = z.header("brdf_sigma")
        if len(s_shape) != 1 or not k <= s_shape[0] <= m * m:
            raise InputError(p, f"'brdf_sigma' has shape {s_shape}, expected ({k}..{m * m},)")
        _expect(z, p, "brdf_sigma", s_shape, "f")
        for name in ("diffuse", "specular"):
            _expect(z, p, name, (3,), "f")
        rows_total, cells = v * (k + d0), 6 * n * n
        _expect(z, p, "wavelet_indptr", (cells + 1,), "iu")
        indptr = z.read("wavelet_indptr").astype(np.int64)
        if indptr[0] != 0 or np.any(np.diff(indptr) < 0) or int(indptr[-1]) > rows_total * cells:
            raise InputError(p, "wavelet_indptr must start at 0, never decrease and hold at most V R 6 N^2 entries")
        nnz = int(indptr[-1])
        _expect(z, p, "wavelet_rows", (nnz,), "iu")
        _expect(z, p, "wavelet_values", (nnz,), value_dtype(bits).kind, value_dtype(bits))
        _expect(z, p, "wavelet_step", (rows_total,), "f")
        rows, values, step = z.read("wavelet_rows"), z.read("wavelet_values"), z.read("wavelet_step")
        if rows.size and (int(rows.min()) < 0 or int(rows.max()) >= rows_total):
            raise InputError(p, f"wavelet_rows: a row index lies outside 0..{rows_total - 1}")
        view, light, sigma = z.read("brdf_view"), z.read("brdf_light"), z.read("brdf_sigma")
        diffuse, specular = z.read("diffuse"), z.read("specular")
        compressed = read_compressed(z, p, k + d0, v, cells) if "compression" in z else None
    try:
        t = SparseTransfer(n, rows_total, 1, int(bits), indptr, rows.astype(np.int32), values, step.astype(np.float32))
        brdf = SeparableBRDF(view.astype(np.float32), light.astype(np.float32), sigma.astype(np.float64))
    except ValueError as exc:
        raise InputError(p, f"glossy wavelet bake: {exc}") from None
    meta = {**meta, "basis": BASIS_WAVELET_GLOSSY, "cube_size": n, "bits": int(bits)}
    bake = WaveletGlossyBake(
        positions.astype(np.float64), normals.astype(np.float64), faces.astype(np.int64), t, brdf,
        tuple(float(x) for x in diffuse), tuple(float(x) for x in specular), bool(d0), mode, meta, compressed,
    )  # fmt: skip
    return validate_wavelet_glossy(bake, p)


def _expect(z: NpzReader, p: Path, name: str, shape: tuple, kinds: str, dtype=None) -> None:
    """Refuse member ``name`` unless its header says ``shape`` (and ``dtype``), before it is read."""
    got, dt = z.header(name)
    if tuple(got) != tuple(shape) or dt.kind not in kinds or (dtype is not None and dt != dtype):
        raise InputError(p, f"{name!r} has shape {got} of {dt}, expected {tuple(shape)} of {dtype or 'numbers'}")
