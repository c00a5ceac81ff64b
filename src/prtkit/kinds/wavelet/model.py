"""The wavelet bake: a mesh with sparse Haar-wavelet transfer (Ng, Ramamoorthi & Hanrahan 2003).

A separate type from :class:`prtkit.kinds.sh.Bake` on purpose: an SH bake's
``transfer`` (V, C, order**2) and ``order`` have no meaning for a wavelet
bake, and every SH consumer (compress, view, the SH renderer) reads them.
:func:`prtkit.kinds.registry.load_bake` therefore returns SH bakes only and refuses
a wavelet file in one line; :func:`prtkit.kinds.registry.load_any_bake` returns
either, and the commands that handle both (info, relight, render) dispatch
on the type.  ``meta["basis"]`` is ``"wavelet"`` (absent means ``"sh"``),
``meta["cube_size"]`` and ``meta["bits"]`` repeat the transfer's
(docs/format-bake.md, docs/wavelet.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...errors import InputError
from ...wavelet import SparseTransfer
from ..common.mesh import check_mesh_members
from ..common.meta import BASIS_SH, BASIS_WAVELET  # noqa: F401  (re-exported)

WAVELET_FORMAT = "prtkit-wavelet-bake"
WAVELET_VERSION = 1


@dataclass
class WaveletBake:
    """A baked mesh with wavelet transfer.

    positions (V, 3), normals (V, 3), faces (F, 3) int; ``transfer`` the
    quantised sparse transfer of ``mode`` stored by coefficient
    (:class:`prtkit.wavelet.SparseTransfer`); ``meta`` as for SH bakes plus
    ``basis``, ``cube_size`` and ``bits``.

    Examples
    --------
    >>> from prtkit.geometry import finish_mesh
    >>> from prtkit.kinds.wavelet.build import BakeOptions, bake_wavelet_mesh
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> b = bake_wavelet_mesh(quad, BakeOptions(mode="unshadowed"), cube_size=8)
    >>> b.n_vertices, b.channels, b.cube_size, b.bits, b.basis
    (4, 1, 8, 8, 'wavelet')
    """

    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    transfer: SparseTransfer
    mode: str
    meta: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict, repr=False, compare=False)

    basis = BASIS_WAVELET

    @property
    def channels(self) -> int:
        """Colour channels C of the transfer (1 or 3).

        Examples
        --------
        >>> from prtkit.wavelet import sparse_from_dense
        >>> t = sparse_from_dense(np.ones((3, 3, 24)), 8)  # 3 vertices, RGB, cube size 2
        >>> WaveletBake(np.eye(3), np.eye(3), np.array([[0, 1, 2]]), t, "unshadowed").channels
        3
        """
        return int(self.transfer.channels)

    @property
    def n_vertices(self) -> int:
        """Vertices V of the mesh.

        Examples
        --------
        >>> from prtkit.wavelet import sparse_from_dense
        >>> t = sparse_from_dense(np.ones((3, 1, 24)), 8)
        >>> WaveletBake(np.eye(3), np.eye(3), np.array([[0, 1, 2]]), t, "unshadowed").n_vertices
        3
        """
        return int(self.positions.shape[0])

    @property
    def cube_size(self) -> int:
        """Cube size N of the transfer's basis (6 N^2 Haar coefficients).

        Examples
        --------
        >>> from prtkit.wavelet import sparse_from_dense
        >>> t = sparse_from_dense(np.ones((3, 1, 6 * 4 * 4)), 8)
        >>> WaveletBake(np.eye(3), np.eye(3), np.array([[0, 1, 2]]), t, "unshadowed").cube_size
        4
        """
        return int(self.transfer.size)

    @property
    def bits(self) -> int:
        """Bits of each quantised transfer value (6, 7, 8, 16, or 32 for float32).

        Examples
        --------
        >>> from prtkit.wavelet import sparse_from_dense
        >>> t = sparse_from_dense(np.ones((3, 1, 24)), 16)
        >>> WaveletBake(np.eye(3), np.eye(3), np.array([[0, 1, 2]]), t, "unshadowed").bits
        16
        """
        return int(self.transfer.bits)


def validate_wavelet(bake: WaveletBake, path="bake") -> WaveletBake:
    """Check the mesh, the sparse arrays against it and ``meta``; raise InputError naming ``path``.

    Examples
    --------
    >>> from prtkit.geometry import finish_mesh
    >>> from prtkit.kinds.wavelet.build import BakeOptions, bake_wavelet_mesh
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> b = bake_wavelet_mesh(quad, BakeOptions(mode="unshadowed"), cube_size=8)
    >>> validate_wavelet(b) is b
    True
    >>> b.mode = ""
    >>> validate_wavelet(b, "w.npz")
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: w.npz: mode must be a name, got ''
    """
    v = check_mesh_members(bake.positions, bake.normals, bake.faces, path)
    if not isinstance(bake.meta, dict):
        raise InputError(path, f"metadata must be a dict (a JSON object), got a {type(bake.meta).__name__}")
    if not isinstance(bake.mode, str) or not bake.mode:
        raise InputError(path, f"mode must be a name, got {bake.mode!r}")
    t = bake.transfer
    if not isinstance(t, SparseTransfer):
        raise InputError(path, f"wavelet transfer must be a SparseTransfer, got {type(t).__name__}")
    if t.n_vertices != v:
        raise InputError(path, f"wavelet transfer has {t.n_vertices} vertices, the mesh {v}")
    check_sparse(t, path)
    return bake


def check_sparse(t: SparseTransfer, path) -> None:
    """Entries of a SparseTransfer fit it: rows in range, ascending in each column, values and steps finite.

    Examples
    --------
    >>> from dataclasses import replace
    >>> from prtkit.wavelet import sparse_from_dense
    >>> t = sparse_from_dense(np.ones((2, 1, 24)), 8)
    >>> check_sparse(t, "w.npz") is None
    True
    >>> check_sparse(replace(t, rows=t.rows + 5), "w.npz")
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: w.npz: wavelet_rows: a row index lies outside 0..1
    """
    n_rows = t.n_vertices * t.channels
    if t.rows.size:
        if int(t.rows.min()) < 0 or int(t.rows.max()) >= n_rows:
            raise InputError(path, f"wavelet_rows: a row index lies outside 0..{n_rows - 1}")
        # Within each coefficient the rows ascend strictly (no duplicate entries).
        d = np.diff(t.rows.astype(np.int64))
        starts = np.zeros(t.rows.size, bool)
        starts[t.indptr[:-1][np.diff(t.indptr) > 0]] = True
        if np.any((d <= 0) & ~starts[1:]):
            raise InputError(path, "wavelet_rows: rows must ascend strictly within each coefficient")
    if not np.all(np.isfinite(t.step)) or np.any(t.step < 0):
        raise InputError(path, "wavelet_step: quantisation steps must be finite and >= 0")
    if t.values.dtype.kind == "f" and not np.all(np.isfinite(t.values)):
        raise InputError(path, "wavelet_values contain NaN or Inf")
    if t.bits <= 16:
        qmax = 2 ** (t.bits - 1) - 1
        if t.values.size and int(np.abs(t.values.astype(np.int64)).max()) > qmax:
            raise InputError(path, f"wavelet_values: a value exceeds the {t.bits}-bit range +-{qmax}")


def wavelet_summary(bake: WaveletBake) -> dict:
    """What ``prtkit info`` reports of a wavelet bake's transfer.

    Examples
    --------
    >>> from prtkit.geometry import finish_mesh
    >>> from prtkit.kinds.wavelet.build import BakeOptions, bake_wavelet_mesh
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> s = wavelet_summary(bake_wavelet_mesh(quad, BakeOptions(mode="unshadowed"), cube_size=8))
    >>> s["basis"], s["coefficients"] == 6 * 8 * 8, s["mode"]
    ('wavelet', True, 'unshadowed')
    """
    t = bake.transfer
    dense = t.n_vertices * t.channels * t.n_coefficients * 4
    return {
        "basis": BASIS_WAVELET,
        "cube_size": t.size,
        "coefficients": t.n_coefficients,
        "bits": t.bits,
        "channels": t.channels,
        "mode": bake.mode,
        "nonzero": t.nnz,
        "nonzero_fraction": round(t.nonzero_fraction, 6),
        "transfer_bytes": t.nbytes,
        "dense_float32_bytes": dense,
        "ratio_to_dense": round(dense / max(1, t.nbytes), 2),
    }
