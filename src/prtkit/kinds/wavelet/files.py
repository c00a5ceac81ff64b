"""The wavelet bake's .npz file (docs/format-bake.md, "Wavelet bakes"), and a vertex-colour .glb of one.

Members: ``format`` ("prtkit-wavelet-bake"), ``version``, ``basis``
("wavelet"), ``positions``, ``normals``, ``faces``, ``mode``, ``meta``
(JSON), ``cube_size``, ``bits``, ``channels``, and the transfer by
coefficient: ``wavelet_indptr`` (6 N^2 + 1,) int64, ``wavelet_rows``
(nnz,) int32, ``wavelet_values`` (nnz,) int8 | int16 | float32,
``wavelet_step`` (V C,) float32.  Read through
:class:`prtkit.io.npz.NpzReader`: every header is checked against the mesh
and the cube size before its data is read, then the entries are validated
(:func:`prtkit.kinds.wavelet.model.check_sparse`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ...errors import InputError
from ...io.atomic import atomic_path
from ...io.glb_builder import GlbBuilder
from ...io.npz import NpzReader, deterministic_npz
from ...wavelet import BITS, SparseTransfer, check_cube_size, value_dtype
from ..common.members import SH_ONLY, read_mesh, read_meta, refuse_foreign, require
from ..common.meta import BASIS_WAVELET, FORMAT
from .model import WAVELET_FORMAT, WAVELET_VERSION, WaveletBake, validate_wavelet


def save_wavelet_npz(path, bake: WaveletBake) -> None:
    """Write a wavelet bake as .npz, atomically and deterministically.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from prtkit.geometry import finish_mesh
    >>> from prtkit.kinds.wavelet.build import BakeOptions, bake_wavelet_mesh
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> b = bake_wavelet_mesh(quad, BakeOptions(mode="unshadowed"), cube_size=8)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_wavelet_npz(Path(d) / "a.npz", b)
    ...     save_wavelet_npz(Path(d) / "b.npz", b)
    ...     (Path(d) / "a.npz").read_bytes() == (Path(d) / "b.npz").read_bytes()
    True
    """
    validate_wavelet(bake, path)
    t = bake.transfer
    meta = {**bake.meta, "basis": BASIS_WAVELET, "cube_size": t.size, "bits": t.bits}
    arrays = {
        "format": np.array(WAVELET_FORMAT),
        "version": np.array(WAVELET_VERSION),
        "basis": np.array(BASIS_WAVELET),
        "positions": bake.positions.astype(np.float32),
        "normals": bake.normals.astype(np.float32),
        "faces": bake.faces.astype(np.uint32),
        "mode": np.array(bake.mode),
        "meta": np.array(json.dumps(meta, sort_keys=True)),
        "cube_size": np.array(t.size),
        "bits": np.array(t.bits),
        "channels": np.array(t.channels),
        "wavelet_indptr": t.indptr.astype(np.int64),
        "wavelet_rows": t.rows.astype(np.int32),
        "wavelet_values": t.values.astype(value_dtype(t.bits)),
        "wavelet_step": t.step.astype(np.float32),
    }
    data = deterministic_npz(arrays)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


_REQUIRED = ("positions", "normals", "faces", "mode", "cube_size", "bits", "channels") + tuple(
    f"wavelet_{k}" for k in ("indptr", "rows", "values", "step")
)


def load_wavelet_npz(path) -> WaveletBake:
    """Read a wavelet .npz bake; one-line InputError naming the file when it is not a valid one.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from prtkit.geometry import finish_mesh
    >>> from prtkit.kinds.wavelet.build import BakeOptions, bake_wavelet_mesh
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> b = bake_wavelet_mesh(quad, BakeOptions(mode="unshadowed"), cube_size=8)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_wavelet_npz(Path(d) / "w.npz", b)
    ...     back = load_wavelet_npz(Path(d) / "w.npz")
    >>> np.array_equal(back.transfer.values, b.transfer.values), back.cube_size, back.mode
    (True, 8, 'unshadowed')
    """
    p = Path(path)
    with NpzReader(p) as z:
        require(z, p, _REQUIRED, "wavelet bake")
        refuse_foreign(z, p, SH_ONLY, "SH bake")
        basis = z.read_scalar("basis", "U", "a text") if "basis" in z else BASIS_WAVELET
        if basis != BASIS_WAVELET:
            raise InputError(p, f"basis {basis!r} is not a wavelet bake")
        mode = z.read_scalar("mode", "U", "a text")
        n = z.read_scalar("cube_size", "iu", "an integer")
        bits = z.read_scalar("bits", "iu", "an integer")
        channels = z.read_scalar("channels", "iu", "an integer")
        try:
            n = check_cube_size(n)
        except ValueError as exc:
            raise InputError(p, str(exc)) from None
        if bits not in BITS or channels not in (1, 3):
            raise InputError(p, f"bits {bits} (one of {', '.join(map(str, BITS))}), channels {channels} (1 or 3)")
        meta = read_meta(z, p)
        positions, normals, faces, v = read_mesh(z, p)
        m = 6 * n * n
        _expect(z, p, "wavelet_indptr", (m + 1,), "iu")
        indptr = z.read("wavelet_indptr").astype(np.int64)
        if indptr[0] != 0 or np.any(np.diff(indptr) < 0):
            raise InputError(p, "wavelet_indptr must start at 0 and never decrease")
        nnz = int(indptr[-1])
        if nnz > v * channels * m:
            raise InputError(p, f"wavelet_indptr claims {nnz:,} entries, more than V C 6 N^2 = {v * channels * m:,}")
        _expect(z, p, "wavelet_rows", (nnz,), "iu")
        _expect(z, p, "wavelet_values", (nnz,), value_dtype(bits).kind, value_dtype(bits))
        _expect(z, p, "wavelet_step", (v * channels,), "f")
        rows = z.read("wavelet_rows")
        if rows.size and (int(rows.min()) < 0 or int(rows.max()) >= v * channels):
            raise InputError(p, f"wavelet_rows: a row index lies outside 0..{v * channels - 1}")
        values = z.read("wavelet_values")
        step = z.read("wavelet_step")
    try:
        t = SparseTransfer(
            n, v, int(channels), int(bits), indptr, rows.astype(np.int32), values, step.astype(np.float32)
        )
    except ValueError as exc:
        raise InputError(p, f"wavelet transfer: {exc}") from None
    meta = {**meta, "basis": BASIS_WAVELET, "cube_size": n, "bits": int(bits)}
    bake = WaveletBake(positions.astype(np.float64), normals.astype(np.float64), faces.astype(np.int64), t, mode, meta)
    return validate_wavelet(bake, p)


def _expect(z: NpzReader, p: Path, name: str, shape: tuple, kinds: str, dtype=None) -> None:
    """Refuse member ``name`` unless its header says ``shape`` (and ``dtype``), before it is read."""
    got, dt = z.header(name)
    if tuple(got) != shape or dt.kind not in kinds or (dtype is not None and dt != dtype):
        want = f"{dtype}" if dtype is not None else "numbers"
        raise InputError(p, f"{name!r} has shape {got} of {dt}, expected {shape} of {want}")


def save_colored_glb(path, positions, normals, faces, colors, meta: dict | None = None) -> None:
    """A plain .glb of the mesh with linear COLOR_0 (V, 3) in [0, 1] (relit vertex colours, no transfer).

    Examples
    --------
    >>> import tempfile
    >>> from prtkit.geometry import load_mesh
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_colored_glb(Path(d) / "c.glb", np.eye(3), np.eye(3), [[0, 1, 2]], np.full((3, 3), 0.5))
    ...     m = load_mesh(Path(d) / "c.glb")
    >>> m.positions.shape, m.faces.tolist()
    ((3, 3), [[0, 1, 2]])
    """
    import pygltflib as g

    builder = GlbBuilder()
    add = builder.add
    attrs = {
        "POSITION": add(np.asarray(positions, np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER, minmax=True),
        "NORMAL": add(np.asarray(normals, np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER),
        "COLOR_0": add(np.clip(colors, 0, 1).astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER),
    }
    indices = add(np.asarray(faces).astype(np.uint32).reshape(-1, 1), "SCALAR", g.UNSIGNED_INT, g.ELEMENT_ARRAY_BUFFER)
    extras = {"prtkit": {"format": f"{FORMAT}-colours", "meta": meta or {}}}
    data = builder.single_mesh(attrs, indices, extras)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
