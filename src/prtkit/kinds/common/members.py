"""The members every bake ``.npz`` shares (the mesh, the metadata), read with their shapes and kinds checked first."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ...errors import InputError
from ...io.npz import NpzReader
from ...limits import check_limit


def require(z: NpzReader, p: Path, names, kind: str) -> None:
    """One-line InputError naming ``p`` and every member of ``names`` that ``z`` lacks:
    "not a prtkit {kind}: missing a, b".

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = Path(d) / "m.npz"
    ...     np.savez(p, positions=np.zeros((3, 3)))
    ...     with NpzReader(p) as z:
    ...         try:
    ...             require(z, p, ["positions", "transfer", "order"], "SH bake")
    ...         except InputError as exc:
    ...             print(str(exc).split(": ", 1)[1])
    not a prtkit SH bake: missing transfer, order
    """
    missing = [k for k in names if k not in z]
    if missing:
        raise InputError(p, f"not a prtkit {kind}: missing {', '.join(missing)}")


def read_mesh(z: NpzReader, p: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The ``positions``, ``normals`` and ``faces`` members and V, each checked before it is read (its kind,
    ``normals``' V rows, the ``mesh_elements`` limit); InputError naming ``p`` and the member.  V is the rows
    of a 2-D ``positions``, else 0 (the caller's validation refuses such a mesh).

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = Path(d) / "m.npz"
    ...     np.savez(p, positions=np.zeros((3, 3)), normals=np.ones((3, 3)), faces=np.array([[0, 1, 2]]))
    ...     with NpzReader(p) as z:
    ...         positions, normals, faces, v = read_mesh(z, p)
    >>> v, faces.tolist(), normals.shape
    (3, [[0, 1, 2]], (3, 3))
    """
    positions = read_numeric(z, "positions", "fiu", p)
    v = positions.shape[0] if positions.ndim == 2 else 0
    check_limit("mesh_elements", v, "positions", p)
    normals = read_numeric(z, "normals", "fiu", p, rows=v)
    faces = read_numeric(z, "faces", "iu", p)
    check_limit("mesh_elements", faces.size, "face indices", p)
    return positions, normals, faces, v


def read_numeric(z: NpzReader, name: str, kinds: str, p: Path, rows: int | None = None, like=None) -> np.ndarray:
    """Member ``name``, refused unless its dtype kind is in ``kinds`` and its header fits the mesh (before reading).

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = Path(d) / "m.npz"
    ...     np.savez(p, faces=np.array([[0, 1, 2]]), normals=np.ones((3, 3)))
    ...     with NpzReader(p) as z:
    ...         faces = read_numeric(z, "faces", "iu", p).tolist()
    ...         try:
    ...             read_numeric(z, "normals", "fiu", p, rows=4)
    ...         except InputError as exc:
    ...             print(str(exc).split(": ", 1)[1])
    'normals' has shape (3, 3), expected 4 rows (one per vertex)
    >>> faces
    [[0, 1, 2]]
    """
    shape, dtype = z.header(name)
    if dtype.kind not in kinds:
        raise InputError(p, f"{name!r} has type {dtype}, expected numbers")
    if rows is not None and (not shape or shape[0] != rows):
        raise InputError(p, f"{name!r} has shape {shape}, expected {rows} rows (one per vertex)")
    if like is not None and (len(shape) != len(like) or shape[2:] != tuple(like[2:])):
        raise InputError(p, f"{name!r} has shape {shape}, expected one like the transfer's {tuple(like)}")
    return z.read(name)


def read_meta(z: NpzReader, p: Path) -> dict:
    """The ``meta`` member of an open .npz as a dict ({} when absent); InputError naming ``p`` for bad JSON.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     np.savez(Path(d) / "a.npz", meta=np.array('{"rays": 64}'), other=np.zeros(2))
    ...     with NpzReader(Path(d) / "a.npz") as z:
    ...         read_meta(z, Path("a.npz"))
    {'rays': 64}
    >>> with tempfile.TemporaryDirectory() as d:
    ...     np.savez(Path(d) / "b.npz", meta=np.array("{not json"))
    ...     with NpzReader(Path(d) / "b.npz") as z:
    ...         read_meta(z, Path("b.npz"))
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: b.npz: metadata is not valid JSON
    """
    if "meta" not in z:
        return {}
    text = z.read_scalar("meta", "U", "a JSON text")
    check_limit("json_bytes", len(text), "metadata", p)
    try:
        meta = json.loads(text)
    except json.JSONDecodeError:
        raise InputError(p, "metadata is not valid JSON") from None
    except RecursionError:
        raise InputError(p, "metadata is nested too deeply") from None
    except ValueError as exc:  # e.g. an integer of more digits than Python converts
        raise InputError(p, f"metadata is not valid JSON ({str(exc)[:80]})") from None
    if not isinstance(meta, dict):
        raise InputError(p, f"metadata must be a JSON object, got a {type(meta).__name__}")
    return meta


def npz_basis(path) -> str:
    """``"wavelet"`` or ``"sh"``: the basis an .npz bake declares (``basis`` absent means SH).

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     np.savez(Path(d) / "a.npz", transfer=np.zeros(4))
    ...     np.savez(Path(d) / "b.npz", wavelet_indptr=np.zeros(2))
    ...     np.savez(Path(d) / "c.npz", basis=np.array("sh"))
    ...     [npz_basis(Path(d) / n) for n in ("a.npz", "b.npz", "c.npz")]
    ['sh', 'wavelet', 'sh']
    """
    with NpzReader(path) as z:
        if "basis" in z:
            return str(z.read_scalar("basis", "U", "a text"))
        return "wavelet" if "wavelet_indptr" in z else "sh"


#: The members only an SH bake .npz holds, and only a wavelet bake .npz holds (``*``: any suffix).
SH_ONLY = ("transfer", "transfer_*", "order", "cpca_*")
WAVELET_ONLY = ("wavelet_*", "cube_size", "bits", "channels")


def refuse_foreign(z: NpzReader, p: Path, patterns, other: str) -> None:
    """One-line InputError when ``z`` also holds members of another kind (``patterns``, e.g. :data:`SH_ONLY`):
    a file with both would be read as whichever kind was asked first, so neither reader takes it.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = Path(d) / "m.npz"
    ...     np.savez(p, transfer=np.zeros(4), wavelet_indptr=np.zeros(2))
    ...     with NpzReader(p) as z:
    ...         refuse_foreign(z, p, SH_ONLY[2:], "SH bake")  # no order or cpca_* member: passes
    ...         try:
    ...             refuse_foreign(z, p, WAVELET_ONLY, "wavelet bake")
    ...         except InputError as exc:
    ...             print(str(exc).split(": ", 1)[1].split(":")[0])
    also holds wavelet bake members (wavelet_indptr)
    """
    from fnmatch import fnmatchcase

    found = [n for n in z.names if any(fnmatchcase(n, pat) for pat in patterns)]
    if found:
        shown = ", ".join(found[:4]) + (", ..." if len(found) > 4 else "")
        raise InputError(p, f"also holds {other} members ({shown}): one file is one bake kind, which is ambiguous here")
