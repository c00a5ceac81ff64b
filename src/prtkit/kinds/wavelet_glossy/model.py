"""The glossy wavelet bake: a mesh, its separable-BRDF wavelet transfer rows and the factored BRDF (Liu et al.
2004; docs/wavelet.md, "Glossy wavelet bakes")."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...compress.cpca import CompressedTransfer, validate_compressed
from ...errors import InputError
from ...transfer.separable_brdf import SeparableBRDF
from ...wavelet import SparseTransfer
from ..common.mesh import check_mesh_members
from ..wavelet.model import check_sparse

WAVELET_GLOSSY_FORMAT = "prtkit-wavelet-glossy-bake"
WAVELET_GLOSSY_VERSION = 1
BASIS_WAVELET_GLOSSY = "wavelet_glossy"


@dataclass
class WaveletGlossyBake:
    """positions (V, 3), normals (V, 3), faces (F, 3); ``transfer`` V R rows of one channel (row v R + r, r = 0
    the exact diffuse row when ``diffuse_row``, then the K BRDF terms); ``brdf`` the factored BRDF its rows were
    baked with; ``diffuse`` / ``specular`` the material's D and S (3 linear values each); ``meta`` as for
    wavelet bakes plus ``material`` (the lobe).  ``compressed``: after ``prtkit compress``, one CPCA set per
    row r of a vertex (R in all, :mod:`prtkit.compress.wavelet_cpca`; Liu et al. 2004), each (1, 6 N^2) per
    vertex; ``transfer`` then holds no entries (it keeps the cube size, bits and row count)."""

    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    transfer: SparseTransfer
    brdf: SeparableBRDF
    diffuse: tuple
    specular: tuple
    diffuse_row: bool
    mode: str
    meta: dict = field(default_factory=dict)
    compressed: tuple[CompressedTransfer, ...] | None = None
    stats: dict = field(default_factory=dict, repr=False, compare=False)

    basis = BASIS_WAVELET_GLOSSY

    @property
    def n_vertices(self) -> int:
        return int(self.positions.shape[0])

    @property
    def cube_size(self) -> int:
        return int(self.transfer.size)

    @property
    def bits(self) -> int:
        return int(self.transfer.bits)

    @property
    def brdf_terms(self) -> int:
        return self.brdf.terms

    @property
    def rows_per_vertex(self) -> int:
        return self.brdf.terms + int(bool(self.diffuse_row))


def validate_wavelet_glossy(bake: WaveletGlossyBake, path="bake") -> WaveletGlossyBake:
    """Check the mesh, the rows against it and the BRDF, the colours and ``meta``; InputError naming ``path``."""
    v = check_mesh_members(bake.positions, bake.normals, bake.faces, path)
    if not isinstance(bake.meta, dict):
        raise InputError(path, f"metadata must be a dict (a JSON object), got a {type(bake.meta).__name__}")
    if not isinstance(bake.mode, str) or not bake.mode:
        raise InputError(path, f"mode must be a name, got {bake.mode!r}")
    t = bake.transfer
    if not isinstance(t, SparseTransfer) or not isinstance(bake.brdf, SeparableBRDF):
        raise InputError(path, "a glossy wavelet bake needs a SparseTransfer and a SeparableBRDF")
    if t.channels != 1 or t.n_vertices != v * bake.rows_per_vertex:
        raise InputError(
            path, f"wavelet transfer has {t.n_vertices} rows of {t.channels} channel(s), expected {v} x "
            f"{bake.rows_per_vertex} of 1",
        )  # fmt: skip
    for name in ("diffuse", "specular"):
        c = np.asarray(getattr(bake, name), dtype=float)
        if c.shape != (3,) or not np.all(np.isfinite(c)) or np.any(c < 0):
            raise InputError(path, f"{name}: expected 3 finite values >= 0, got {getattr(bake, name)!r}")
    check_sparse(t, path)
    if bake.compressed is not None:
        cts, m = tuple(bake.compressed), 6 * t.size * t.size
        if len(cts) != bake.rows_per_vertex:
            raise InputError(path, f"{len(cts)} compressed row sets, expected {bake.rows_per_vertex} (one per row)")
        for r, ct in enumerate(cts):
            if not isinstance(ct, CompressedTransfer) or tuple(ct.shape) != (1, m) or ct.n_vertices != v:
                raise InputError(path, f"compressed row set {r}: expected {v} vertices of (1, {m}) coefficients")
            validate_compressed(ct, path)
    return bake


def wavelet_glossy_summary(bake: WaveletGlossyBake) -> dict:
    """What ``prtkit info`` reports of a glossy wavelet bake."""
    t = bake.transfer
    v = max(1, bake.n_vertices)
    out = {
        "basis": BASIS_WAVELET_GLOSSY,
        "cube_size": t.size,
        "coefficients": t.n_coefficients,
        "bits": t.bits,
        "mode": bake.mode,
        "brdf_terms": bake.brdf_terms,
        "brdf_resolution": bake.brdf.resolution,
        "brdf_frobenius_error": round(bake.brdf.frobenius_error(), 6),
        "rows_per_vertex": bake.rows_per_vertex,
        "nonzero": t.nnz,
        "nonzero_fraction": round(t.nonzero_fraction, 6),
        "transfer_bytes": t.nbytes,
        "bytes_per_vertex": round(t.nbytes / v, 1),
    }
    if bake.compressed is not None:
        cts = bake.compressed
        stored = sum(ct.nbytes() for ct in cts)
        out.update(
            compression="cpca", clusters=max(ct.n_clusters for ct in cts), components=cts[0].n_components,
            cpca_bits=cts[0].bits, transfer_bytes=stored, bytes_per_vertex=round(stored / v, 1),
        )  # fmt: skip
    return out
